//! `table2 --capacity`: how the comfort ratio depends on the damper's force capacity
//! (issue 11, part 2), on the poor road at 50 km/h where the paper's gain is largest.
//!
//! The damper's controllable force, its range above the force at the least input, is
//! scaled by a factor s: the MRD's yield force and viscous coefficient per ampere (its
//! off-state force at 0 A is kept), the FD's pad area (its force per pascal: at no pressure
//! it gives none), and the controller's calibration of them with it, so that the
//! controller knows the damper it drives; the drive, the Bouc-Wen shape, the MRD's
//! accumulator and gas force are kept. At each s the cell is optimised as Table 2's are (the fuzzy VSC,
//! or its best constant input where that wins on the training seeds) and so is the crisp
//! VSC of eq 10 on the same damper; both are measured on the held-out seeds against the
//! table's passive cell on the same roads.
//!
//! Beside the sweep: the force the paper's figures imply (Fig 6, after the reading notes:
//! about 1 kN at 0.6 A on the 1.5 Hz identification test), and what the crisp VSC asks for
//! on this car (percentiles of |F| on the ideal force actuator at the ladder's optimum).

use crate::{OrMissing, Table2Error};

type Result<T, E = Table2Error> = std::result::Result<T, E>;
use dbw_physics::characteristics::bingham_dissipative_force_n;
use dbw_physics::idealised::{Idealisation, run_idealised_with};
use dbw_physics::params::ControlLaw;
use dbw_physics::progress::Progress;
use dbw_physics::runner::{Scenario, road_samples};
use serde::Serialize;

use crate::table::{
    Cell, CellLaw, Config, PAPER, Road, Search, System, Table2, Training, Variable, cell_scenario,
    optimise_and_measure, run_cell_on,
};

/// The capacity factors swept.
pub const SCALES: [f64; 5] = [0.5, 1.0, 2.0, 4.0, 8.0];

/// The cell swept.
const SPEED_KMH: u32 = 50;
const ROAD: Road = Road::Poor;

/// The paper's MRD force at 0.6 A on its 1.5 Hz identification test, as the reading notes
/// read Fig 6 (shared/docs/paper-notes.md: "of the order of 1 kN") [N].
pub const PAPER_MRD_FORCE_AT_0_6_A_N: f64 = 1000.0;

/// The stroke of the 1.5 Hz bench test the report's characteristics use [m]: the
/// velocity amplitude 2π·1.5·0.025 m/s at which the paper's figure is compared.
const BENCH_STROKE_M: f64 = 0.025;
const BENCH_FREQUENCY_HZ: f64 = 1.5;

/// One point of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Point {
    /// mrd or fd.
    pub damper: System,
    /// The capacity factor s.
    pub scale: f64,
    /// The damper's largest force at 0.3 m/s with the factor [N] (MRD at i_max, FD at
    /// the supply pressure).
    pub max_force_at_0_3_m_s_n: f64,
    /// The law the cell holds (fuzzy, or its best constant input).
    pub law: CellLaw,
    /// Its σ(ẍ1) over the passive cell's.
    pub comfort_ratio: f64,
    /// Its σ(x2 − z0) over the passive cell's.
    pub road_holding_ratio: f64,
    /// The crisp VSC's σ(ẍ1) over the passive cell's.
    pub crisp_vsc_comfort_ratio: f64,
    /// The crisp VSC's σ(x2 − z0) over the passive cell's.
    pub crisp_vsc_road_holding_ratio: f64,
}

/// What the crisp VSC asks of the damper on this car: |F| of the ideal force actuator.
#[derive(Debug, Clone, Serialize)]
pub struct Demand {
    /// The gain δ it runs at (rung 1's optimum of the ladder's search, here repeated).
    pub gain_delta: f64,
    /// The median of |F| over the counted steps [N].
    pub median_n: f64,
    /// The 95th percentile [N].
    pub p95_n: f64,
    /// The largest [N].
    pub max_n: f64,
}

/// The sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    /// Speed [km/h].
    pub speed_kmh: u32,
    /// The road.
    pub road: Road,
    /// The points, MRD then FD, in [`SCALES`] order.
    pub points: Vec<Point>,
    /// The paper's comfort ratio of the MRD and of the FD in this cell.
    pub paper_comfort_ratio: (f64, f64),
    /// Our MRD's peak dissipative force at 0.6 A on the 1.5 Hz, 25 mm bench stroke [N].
    pub our_mrd_force_at_0_6_a_n: f64,
    /// The capacity factor at which our MRD gives the paper's figure's force (its
    /// off-state part kept).
    pub paper_implied_mrd_scale: f64,
    /// What the crisp VSC asks for.
    pub vsc_demand: Demand,
}

/// Scales the damper's controllable force (its range above the least input's), and the
/// controller's calibration of it, by s.
pub fn scale_damper(sc: &mut Scenario, s: f64) {
    let m = &mut sc.damper.mrd;
    m.hysteretic_force_n_per_a *= s;
    m.viscous_damping_n_s_per_m_per_a *= s;
    sc.damper.fd.pad_piston_area_m2 *= s;
    let v = &mut sc.controller.vsc;
    v.mrd_force_n_per_a *= s;
    v.mrd_viscous_n_s_per_m_per_a *= s;
    v.fd_force_n_per_pa *= s;
}

fn ratio_of(table: &Table2, c: &Cell) -> Result<(f64, f64)> {
    let p = table
        .cells
        .iter()
        .find(|p| p.system == System::Passive && p.speed_kmh == c.speed_kmh && p.road == c.road)
        .or_missing("the passive cell of the swept speed and road")?;
    Ok((
        c.comfort_ms2 / p.comfort_ms2,
        c.road_holding_mm / p.road_holding_mm,
    ))
}

/// One point: the cell at capacity s, and the crisp VSC on the same damper.
fn point(args: &Config, table: &Table2, system: System, s: f64) -> Result<Point> {
    let mut base = cell_scenario(args.car, system, SPEED_KMH, ROAD)?;
    scale_damper(&mut base, s);
    let (cell, _) = run_cell_on(args, system, SPEED_KMH, ROAD, base.clone())?;
    let (comfort_ratio, road_holding_ratio) = ratio_of(table, &cell)?;
    // The crisp VSC, optimised as the ladder's rung 5.
    let training = Training::of_training_seeds(args, &base, SPEED_KMH, ROAD)?;
    let held_out = Training::held_out(args, &base, SPEED_KMH, ROAD)?;
    let mut vsc = base.clone();
    vsc.controller.law = ControlLaw::Vsc;
    let mut search = Search::new(
        format!("capacity x{s} {system:?} crisp VSC"),
        &training,
        vsc,
        vec![Variable::VscGain],
        args.index,
    )
    .with_golden_iterations(12);
    let m = optimise_and_measure(args.index, &mut search, &held_out)?;
    let passive = table
        .cells
        .iter()
        .find(|p| p.system == System::Passive && p.speed_kmh == SPEED_KMH && p.road == ROAD)
        .or_missing("the passive cell")?;
    let v = 0.3;
    let max_force = match system {
        System::Mrd => {
            bingham_dissipative_force_n(&base.damper.mrd, base.damper.mrd.max_current_a, v)
        }
        _ => dbw_physics::characteristics::coulomb_force_n(
            &base.damper.fd,
            base.damper.fd.supply.pressure_pa,
            v,
        ),
    };
    Ok(Point {
        damper: system,
        scale: s,
        max_force_at_0_3_m_s_n: max_force,
        law: cell.law,
        comfort_ratio,
        road_holding_ratio,
        crisp_vsc_comfort_ratio: m.mean(|i| i.comfort_ms2) / passive.comfort_ms2,
        crisp_vsc_road_holding_ratio: m.mean(|i| i.road_holding_mm) / passive.road_holding_mm,
    })
}

/// What the crisp VSC asks for at its optimum on the ideal force actuator.
fn vsc_demand(args: &Config) -> Result<Demand> {
    let base = cell_scenario(args.car, System::Mrd, SPEED_KMH, ROAD)?;
    let training = Training::of_training_seeds(args, &base, SPEED_KMH, ROAD)?;
    let mut vsc = base.clone();
    vsc.controller.law = ControlLaw::Vsc;
    let mut search = Search::new(
        "capacity: the crisp VSC's demand".into(),
        &training,
        vsc.clone(),
        vec![Variable::VscGain],
        args.index,
    )
    .with_runner(crate::table::Runner::Idealised(Idealisation::ForceActuator))
    .with_golden_iterations(12);
    let (u, _) = search.optimise()?;
    let gain = u.first().copied().or_missing("one variable")?.exp();
    let mut sc = vsc;
    sc.controller.vsc.gain_delta = gain;
    sc.road.seed = crate::table::HELD_OUT_FIRST_SEED;
    sc.simulation.duration_s = args.settings.duration_s;
    let road = road_samples(&sc);
    let settle = sc.simulation.settle_time_s;
    let mut forces = Vec::new();
    run_idealised_with(&sc, road, Idealisation::ForceActuator, |state, _, out| {
        if state.time_s + 1e-12 >= settle {
            forces.push(out.force_n.abs());
        }
    })?;
    forces.sort_by(f64::total_cmp);
    let at = |q: f64| {
        forces
            .get(((forces.len().saturating_sub(1)) as f64 * q).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    Ok(Demand {
        gain_delta: gain,
        median_n: at(0.5),
        p95_n: at(0.95),
        max_n: at(1.0),
    })
}

/// Runs the sweep (on `threads` workers), given the table of the same settings (its
/// passive cell is the baseline).
pub fn compute(args: &Config, table: &Table2, progress: &dyn Progress) -> Result<Sweep> {
    let jobs: Vec<(System, f64)> = [System::Mrd, System::Fd]
        .iter()
        .flat_map(|s| SCALES.iter().map(move |k| (*s, *k)))
        .collect();
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
        .max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    type Slot = std::sync::Mutex<Option<Result<Point>>>;
    let slots: Vec<Slot> = jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let demand_slot: std::sync::Mutex<Option<Result<Demand>>> = std::sync::Mutex::new(None);
    let bar = progress;
    bar.stage(
        "capacity sweep: optimising each damper size",
        jobs.len() as u64 + 1,
    );
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    if let Some(&(system, s)) = jobs.get(i) {
                        let r = point(args, table, system, s);
                        bar.advance(1);
                        if let Ok(mut slot) = slots[i].lock() {
                            *slot = Some(r);
                        }
                    } else if i == jobs.len() {
                        let r = vsc_demand(args);
                        bar.advance(1);
                        if let Ok(mut slot) = demand_slot.lock() {
                            *slot = Some(r);
                        }
                    } else {
                        break;
                    }
                }
            });
        }
    });
    let mut points = Vec::new();
    for slot in slots {
        points.push(
            slot.into_inner()
                .ok()
                .flatten()
                .or_missing("a point of the sweep was not computed")??,
        );
    }
    let vsc_demand = demand_slot
        .into_inner()
        .ok()
        .flatten()
        .or_missing("the VSC's demand was not computed")??;
    let paper = |system: System| -> Result<f64> {
        let of = |s: System| {
            PAPER
                .iter()
                .find(|p| p.0 == s && p.1 == SPEED_KMH && p.2 == ROAD)
                .map(|p| p.3)
                .or_missing("a paper cell")
        };
        Ok(of(system)? / of(System::Passive)?)
    };
    let base = cell_scenario(args.car, System::Mrd, SPEED_KMH, ROAD)?;
    let v_amp = std::f64::consts::TAU * BENCH_FREQUENCY_HZ * BENCH_STROKE_M;
    let ours = bingham_dissipative_force_n(&base.damper.mrd, 0.6, v_amp);
    let off = bingham_dissipative_force_n(&base.damper.mrd, 0.0, v_amp);
    Ok(Sweep {
        speed_kmh: SPEED_KMH,
        road: ROAD,
        points,
        paper_comfort_ratio: (paper(System::Mrd)?, paper(System::Fd)?),
        our_mrd_force_at_0_6_a_n: ours,
        paper_implied_mrd_scale: (PAPER_MRD_FORCE_AT_0_6_A_N - off) / (ours - off),
        vsc_demand,
    })
}

/// The sweep as text.
pub fn render(s: &Sweep) -> String {
    let mut out = format!(
        "Capacity sweep, {} km/h, {} road: comfort ratio (road-holding ratio) against the table's passive cell, per factor s of the damper's controllable force (above its least input's)\n{:<8} {:>14} {:>22} {:>22}\n",
        s.speed_kmh,
        s.road.name(),
        "damper",
        "s (F at 0.3 m/s)",
        "Table 2's law",
        "crisp VSC"
    );
    for p in &s.points {
        out.push_str(&format!(
            "{:<8} {:>5.1} ({:>5.0} N) {:>10.2} ({:.2}) {:<6} {:>14.2} ({:.2})\n",
            p.damper.name(),
            p.scale,
            p.max_force_at_0_3_m_s_n,
            p.comfort_ratio,
            p.road_holding_ratio,
            if p.law == CellLaw::ConstantInput {
                "const"
            } else {
                "fuzzy"
            },
            p.crisp_vsc_comfort_ratio,
            p.crisp_vsc_road_holding_ratio
        ));
    }
    out.push_str(&format!(
        "paper: MRD {:.2}, FD {:.2}\nour MRD at 0.6 A on the 1.5 Hz, 25 mm bench stroke: {:.0} N peak (dissipative part); the paper's Fig 6 about {:.0} N: s = {:.1} with the off-state force kept\nthe crisp VSC (gain {:.2}) on an ideal force actuator asks for |F| median {:.0} N, 95th percentile {:.0} N, largest {:.0} N\n",
        s.paper_comfort_ratio.0,
        s.paper_comfort_ratio.1,
        s.our_mrd_force_at_0_6_a_n,
        PAPER_MRD_FORCE_AT_0_6_A_N,
        s.paper_implied_mrd_scale,
        s.vsc_demand.gain_delta,
        s.vsc_demand.median_n,
        s.vsc_demand.p95_n,
        s.vsc_demand.max_n
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_the_capacity_scales_the_force_and_keeps_the_controller_calibrated() {
        let mut sc = cell_scenario(crate::table::Car::Typical, System::Mrd, 50, Road::Poor)
            .expect("params/");
        let range = |sc: &Scenario| {
            bingham_dissipative_force_n(&sc.damper.mrd, 1.0, 0.2)
                - bingham_dissipative_force_n(&sc.damper.mrd, 0.0, 0.2)
        };
        let (before, off) = (
            range(&sc),
            bingham_dissipative_force_n(&sc.damper.mrd, 0.0, 0.2),
        );
        let fd_before = sc.damper.fd.force_per_pa();
        scale_damper(&mut sc, 3.0);
        assert!((range(&sc) / before - 3.0).abs() < 1e-12);
        assert_eq!(bingham_dissipative_force_n(&sc.damper.mrd, 0.0, 0.2), off);
        assert!((sc.damper.fd.force_per_pa() / fd_before - 3.0).abs() < 1e-12);
        assert!(
            sc.calibration_mismatches().is_empty(),
            "{:?}",
            sc.calibration_mismatches()
        );
    }
}
