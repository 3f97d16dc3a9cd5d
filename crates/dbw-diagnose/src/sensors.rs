//! Which sensors a record comes from, read from the record itself, and what that leaves the
//! diagnosis: the blocks it cannot replay, and why.

use dbw_physics::effects::Block;
use dbw_physics::params::DamperKind;
use dbw_physics::sensor_set::{PRODUCTION_UNMEASURED_DAMPER, PRODUCTION_UNMEASURED_STATE};
use serde::Serialize;

use crate::series::Series;

/// A block the record does not let the diagnosis replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotReplayed {
    /// The block.
    pub block: Block,
    /// The channels it needs that the record does not hold.
    pub missing: Vec<&'static str>,
}

/// The record's sensors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorSummary {
    /// `full` (every channel the graph publishes), `production` (the production car's
    /// contract: docs/diagnosis.md) or `partial` (some other subset).
    pub set: &'static str,
    /// The channels the record does not hold (absent, or NaN throughout).
    pub unmeasured: Vec<&'static str>,
    /// The blocks that need one of them, with those they need.
    pub not_replayed: Vec<NotReplayed>,
}

fn absent(v: &[f64]) -> bool {
    v.iter().all(|x| !x.is_finite())
}

/// The sensors of `s`.
pub fn summary(s: &Series) -> SensorSummary {
    let drive_output: (&'static str, &[f64]) = match s.kind {
        Some(DamperKind::Fd) => ("damper_state.actuator_pressure_pa", &s.pressure),
        _ => ("damper_state.current_a", &s.current),
    };
    let channels: Vec<(&'static str, &[f64])> = vec![
        ("road_profile", &s.z0),
        ("car_state.sprung_displacement_m", &s.x1),
        ("car_state.sprung_velocity_m_s", &s.v1),
        ("car_state.unsprung_displacement_m", &s.x2),
        ("car_state.unsprung_velocity_m_s", &s.v2),
        ("car_state.sprung_acceleration_m_s2", &s.a1),
        ("car_state.unsprung_acceleration_m_s2", &s.a2),
        ("car_state.suspension_deflection_m", &s.deflection),
        ("car_state.suspension_velocity_m_s", &s.deflection_rate),
        ("car_state.tyre_deflection_m", &s.tyre),
        ("damper_state.force_n", &s.force),
        drive_output,
    ];
    let mut unmeasured: Vec<&'static str> = channels
        .iter()
        .filter(|(_, v)| absent(v))
        .map(|(n, _)| *n)
        .collect();
    if s.command_kind.iter().all(Option::is_none) {
        unmeasured.push("damper_command");
    }
    let production: Vec<String> = std::iter::once("road_profile".to_string())
        .chain(
            PRODUCTION_UNMEASURED_STATE
                .iter()
                .map(|f| format!("car_state.{f}")),
        )
        .chain(
            PRODUCTION_UNMEASURED_DAMPER
                .iter()
                .filter(|f| **f == "force_n")
                .map(|f| format!("damper_state.{f}")),
        )
        .collect();
    let set = if unmeasured.is_empty() {
        "full"
    } else if unmeasured.len() == production.len()
        && production.iter().all(|p| unmeasured.contains(&p.as_str()))
    {
        "production"
    } else {
        "partial"
    };
    // What each block's replay reads (diagnose's replays).
    let needs: [(Block, Vec<&'static str>); 4] = [
        (
            Block::Controller,
            vec![
                "car_state.sprung_velocity_m_s",
                "car_state.suspension_velocity_m_s",
                "damper_command",
            ],
        ),
        (Block::Drive, vec!["damper_command", drive_output.0]),
        (
            Block::Damper,
            vec!["car_state.suspension_deflection_m", "damper_state.force_n"],
        ),
        (
            Block::Plant,
            vec![
                "road_profile",
                "car_state.sprung_velocity_m_s",
                "car_state.unsprung_velocity_m_s",
                "car_state.suspension_deflection_m",
                "car_state.tyre_deflection_m",
                "car_state.sprung_acceleration_m_s2",
                "car_state.unsprung_acceleration_m_s2",
                "damper_state.force_n",
            ],
        ),
    ];
    let not_replayed = needs
        .into_iter()
        .filter_map(|(block, need)| {
            let missing: Vec<&'static str> = need
                .into_iter()
                .filter(|n| unmeasured.contains(n))
                .collect();
            (!missing.is_empty()).then_some(NotReplayed { block, missing })
        })
        .collect();
    SensorSummary {
        set,
        unmeasured,
        not_replayed,
    }
}
