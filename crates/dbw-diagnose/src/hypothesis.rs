//! A hypothesis: the model of `params/` with some effects of the library switched on at
//! given sizes, and the block replays it predicts.

use dbw_physics::damper::DamperModel;
use dbw_physics::effects::{Block, EffectInfo, EffectSetting};
use dbw_physics::params::VehicleParams;
use dbw_physics::runner::Scenario;

use crate::replay::{self, BlockReplay, StrokeFrom};
use crate::series::Series;

/// The model with effects.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// The scenario, its `effects` sections filled in.
    pub scenario: Scenario,
    /// The effects added to the nominal model, with their sizes.
    pub effects: Vec<EffectSetting>,
}

impl Hypothesis {
    /// The nominal model: the scenario as loaded (its own effects, if its files set any,
    /// are part of it).
    pub fn nominal(scenario: &Scenario) -> Hypothesis {
        Hypothesis {
            scenario: scenario.clone(),
            effects: Vec::new(),
        }
    }

    /// This hypothesis with `setting` added (or replacing the same effect's size).
    pub fn with(&self, setting: EffectSetting) -> Hypothesis {
        let mut h = self.clone();
        h.effects.retain(|e| e.info.name != setting.info.name);
        h.effects.push(setting);
        h.rebuild(&self.base_scenario());
        h
    }

    /// The scenario without the added effects.
    fn base_scenario(&self) -> Scenario {
        let mut sc = self.scenario.clone();
        for e in &self.effects {
            clear(&mut sc, e.info);
        }
        sc
    }

    fn rebuild(&mut self, base: &Scenario) {
        let mut sc = base.clone();
        for e in &self.effects {
            if !e.apply_to_damper(&mut sc.damper.effects) {
                e.apply_to_plant(&mut sc.vehicle.effects);
            }
        }
        self.scenario = sc;
    }

    /// The damper model (None for a combination of effects the model cannot build).
    pub fn damper_model(&self) -> Option<DamperModel> {
        DamperModel::try_new(&self.scenario.damper).ok()
    }

    /// The damper's RK4 sub-steps per exchange step.
    pub fn damper_substeps(&self) -> u32 {
        self.scenario.damper.integration_substeps
    }

    /// The vehicle with its plant and sensor effects.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.scenario.vehicle
    }

    /// The sensor delay [s] (0 without one).
    pub fn state_delay_s(&self) -> f64 {
        self.scenario
            .vehicle
            .effects
            .state_delay
            .as_ref()
            .map_or(0.0, |e| e.delay_s)
    }

    /// The replays of `blocks` on `series` (advanced by the sensor delay first), as far as
    /// the end of `range` (the plant's one-step predictions over `range` only).
    pub fn replay(
        &self,
        series: &Series,
        blocks: &[Block],
        from: StrokeFrom,
        range: &std::ops::Range<usize>,
    ) -> Vec<BlockReplay> {
        let until = range.end;
        let delay = self.state_delay_s();
        let shifted;
        let s = if delay > 0.0 {
            shifted = series.with_state_advanced(delay);
            &shifted
        } else {
            series
        };
        let model = self.damper_model();
        let mut out = Vec::new();
        for b in blocks {
            let r = match (b, &model) {
                (Block::Controller, _) => replay::controller(s, &self.scenario.controller, until),
                (Block::Drive, Some(m)) => {
                    replay::drive(series, m, self.damper_substeps(), from, until)
                }
                (Block::Damper, Some(m)) => {
                    replay::damper(s, m, self.damper_substeps(), from, until)
                }
                (Block::Plant, _) => replay::plant(s, self.vehicle(), range.start, until),
                _ => None,
            };
            out.extend(r);
        }
        out
    }
}

/// Switches the effect `info` off in `sc`.
fn clear(sc: &mut Scenario, info: &EffectInfo) {
    let d = &mut sc.damper.effects;
    let v = &mut sc.vehicle.effects;
    match info.name {
        "command_delay" => d.command_delay = None,
        "coil_lag" => d.coil_lag = None,
        "coil_slew_limit" => d.coil_slew_limit = None,
        "nonlinear_hydraulics" => d.nonlinear_hydraulics = None,
        "magnetic_saturation" => d.magnetic_saturation = None,
        "mount_compliance" => d.mount_compliance = None,
        "seal_friction" => d.seal_friction = None,
        "asymmetric_damping" => d.asymmetric_damping = None,
        "thermal_fade" => d.thermal_fade = None,
        "yield_saturation" => d.yield_saturation = None,
        "bouc_wen_current" => d.bouc_wen_current = None,
        "stribeck" => d.stribeck = None,
        "presliding_stiffness" => d.presliding_stiffness = None,
        "payload" => v.payload = None,
        "bump_stop" => v.bump_stop = None,
        "tyre_lift_off" => v.tyre_lift_off = None,
        "tyre_damping" => v.tyre_damping = None,
        "accel_lowpass" => v.accel_lowpass = None,
        "accel_bias" => v.accel_bias = None,
        "state_delay" => v.state_delay = None,
        _ => {}
    }
}

/// The blocks whose replays an effect changes: its own, and for a sensor delay the two
/// that read the car state's stroke and state (the damper and the plant).
pub fn footprint(info: &EffectInfo) -> Vec<Block> {
    match (info.block, info.name) {
        (Block::Sensors, "state_delay") => vec![Block::Damper, Block::Plant],
        (Block::Sensors, _) => vec![Block::Plant],
        (b, _) => vec![b],
    }
}
