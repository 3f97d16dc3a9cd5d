//! The car and road A that the paper's passive rows imply (issue 11, part 2).
//!
//! The paper names neither the vehicle ("a typical saloon car") nor road A's shape (f_c,
//! n1, n2 of eq 14). What it gives are the passive rows of Table 2: σ(ẍ1) and σ(x2 − z0) of
//! the optimised passive damper at 50 and 90 km/h on both roads, eight numbers. This
//! module finds the quarter car (m1, m2, k_s, k_t, c2, within the ranges the literature
//! gives a saloon car) and road A's break wavenumber and exponents (within eq 14's
//! 2 ≥ n1 > n2 > 1) whose optimised passive dampers give those numbers.
//!
//! The passive quarter car is linear, so each index is the spectral integral
//! ∫|H(f)|²·G(f) df of its transfer function over the road's one-sided PSD
//! ([`dbw_physics::linear::passive_variances`]): the same numbers a long time-domain run
//! gives (a test in dbw-physics holds them within 5 %), a million times faster. The
//! passive damper of each cell is optimised as Table 2 optimises it: golden section on
//! log c over [300, 8000] N s/m, on the table's index relative to the reference damper.
//! The fit minimises Σ ln(ours/paper)² over the eight numbers with bounded Nelder-Mead
//! from several starts; the time-domain check on held-out seeds is Table 2's own
//! (`damp-by-wire table2 --car calibrated`).

use dbw_physics::linear::{SpectralGrid, passive_variances_on};
use dbw_physics::params::{RoadAParams, RoadKind, RoadParams, VehicleParams};
use dbw_physics::road::{road_a_design_variance, road_a_psd, road_b_psd, speed_m_s};
use serde::Serialize;

use crate::optim::{golden_section, nelder_mead};

/// What a passive damper of a cell is optimised for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PassiveIndex {
    /// σ(ẍ1)/σ0(ẍ1) + σ(x2 − z0)/σ0(x2 − z0), σ0 of the reference damper on the same car
    /// and road (Table 2's default).
    Combined,
    /// σ(ẍ1) alone.
    Comfort,
}

/// One passive cell of Table 2: where, and the paper's two numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PassiveTarget {
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Road A (good) or B (poor).
    #[serde(serialize_with = "road_name")]
    pub road: RoadKind,
    /// The paper's σ(ẍ1) [m/s²].
    pub comfort_ms2: f64,
    /// The paper's σ(x2 − z0) [mm].
    pub road_holding_mm: f64,
}

fn road_name<S: serde::Serializer>(road: &RoadKind, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match road {
        RoadKind::A => "good",
        RoadKind::B => "poor",
        _ => "other",
    })
}

/// The searched range of each fitted quantity: the literature's ranges for a saloon car
/// (shared/docs/paper-notes.md) and eq 14's constraints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bounds {
    /// m1 [kg].
    pub sprung_mass_kg: (f64, f64),
    /// m2 [kg].
    pub unsprung_mass_kg: (f64, f64),
    /// k_s [N/m].
    pub suspension_stiffness_n_per_m: (f64, f64),
    /// k_t [N/m].
    pub tyre_stiffness_n_per_m: (f64, f64),
    /// c2 [N s/m].
    pub tyre_damping_n_s_per_m: (f64, f64),
    /// Road A's break wavenumber n0 [cycles/m]: f_c = v·n0.
    pub break_wavenumber_cycles_per_m: (f64, f64),
    /// Road A's n1 (n2 lies in (1, n1)).
    pub exponent_below_break: (f64, f64),
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            sprung_mass_kg: (250.0, 350.0),
            unsprung_mass_kg: (30.0, 50.0),
            suspension_stiffness_n_per_m: (15_000.0, 25_000.0),
            tyre_stiffness_n_per_m: (150_000.0, 250_000.0),
            // A rolling passenger tyre's equivalent viscous damping: of the order of a few
            // hundred N s/m at most (it falls with speed).
            tyre_damping_n_s_per_m: (0.0, 500.0),
            // Wavelengths from 100 m to 0.5 m: at 50-90 km/h, f_c from 0.14 to 50 Hz.
            break_wavenumber_cycles_per_m: (0.01, 2.0),
            exponent_below_break: (1.02, 2.0),
        }
    }
}

/// The quadrature grid of a road's PSD: road A over its harmonics' band, road B over
/// 10⁻³-500 Hz, 1500 log-spaced nodes (within 0.1 % of 200 000, a test holds).
pub fn road_grid(road: &RoadParams) -> SpectralGrid {
    const POINTS: usize = 1500;
    let v = speed_m_s(road.speed_kmh);
    match road.profile {
        RoadKind::A => SpectralGrid::new(
            |f| road_a_psd(&road.road_a, v, f),
            v * road.road_a.min_wavenumber_cycles_per_m,
            v * road.road_a.max_wavenumber_cycles_per_m,
            POINTS,
        ),
        _ => SpectralGrid::new(|f| road_b_psd(&road.road_b, v, f), 1e-3, 500.0, POINTS),
    }
}

/// The spectral indices of the passive car with damping c on the road of `grid`:
/// (σ(ẍ1) [m/s²], σ(x2 − z0) [mm]).
pub fn spectral_passive_indices(
    vehicle: &VehicleParams,
    grid: &SpectralGrid,
    c: f64,
) -> (f64, f64) {
    let (acc, tyre, _) = passive_variances_on(vehicle, c, grid);
    (acc.sqrt(), 1e3 * tyre.sqrt())
}

/// The passive damper of a cell optimised as Table 2 does (golden section on ln c over
/// [300, 8000] N s/m), and its indices: (c [N s/m], σ(ẍ1) [m/s²], σ(x2 − z0) [mm]).
pub fn optimal_passive(
    vehicle: &VehicleParams,
    road: &RoadParams,
    reference_damping_n_s_per_m: f64,
    index: PassiveIndex,
) -> (f64, f64, f64) {
    let grid = road_grid(road);
    let (c0, h0) = spectral_passive_indices(vehicle, &grid, reference_damping_n_s_per_m);
    let cost = |u: f64| {
        let (c, h) = spectral_passive_indices(vehicle, &grid, u.exp());
        match index {
            PassiveIndex::Combined => c / c0 + h / h0,
            PassiveIndex::Comfort => c,
        }
    };
    let (u, _) = golden_section(cost, 300f64.ln(), 8000f64.ln(), 24);
    let c = u.exp();
    let (comfort, holding) = spectral_passive_indices(vehicle, &grid, c);
    (c, comfort, holding)
}

/// One cell of the fit.
#[derive(Debug, Clone, Serialize)]
pub struct CellFit {
    /// The cell.
    pub target: PassiveTarget,
    /// The optimised passive damper [N s/m].
    pub damping_n_s_per_m: f64,
    /// Its spectral σ(ẍ1) [m/s²].
    pub comfort_ms2: f64,
    /// Its spectral σ(x2 − z0) [mm].
    pub road_holding_mm: f64,
    /// ours/paper − 1 of σ(ẍ1).
    pub comfort_error: f64,
    /// ours/paper − 1 of σ(x2 − z0).
    pub road_holding_error: f64,
}

/// The calibrated car and road A, with the fit's residual per cell.
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    /// The fitted quarter car (the base's other fields kept).
    pub vehicle: VehicleParams,
    /// The fitted road A (C and the harmonic grid kept).
    pub road_a: RoadAParams,
    /// Road A's r.m.s. over its band with the fitted shape [m]: the base road's (the
    /// paper's 0.012 m), through the band's lowest wavenumber.
    pub road_a_rms_m: f64,
    /// Road A's break frequency f_c = v·n0 at each target speed: (km/h, Hz).
    pub road_a_break_hz: Vec<(f64, f64)>,
    /// Per cell: the optimised damper and the residual.
    pub cells: Vec<CellFit>,
    /// Σ ln(ours/paper)² at the optimum.
    pub cost: f64,
    /// The same at the base car and road A.
    pub base_cost: f64,
    /// The search's bounds.
    pub bounds: Bounds,
    /// Objective evaluations made.
    pub evaluations: u32,
}

/// The fitted quantities in search coordinates: logs of m1, m2, k_s, k_t and n0; c2; n1;
/// and n2's place between 1 and n1.
const DIMENSIONS: usize = 8;

fn decode(
    u: &[f64],
    base_vehicle: &VehicleParams,
    base_road: &RoadAParams,
) -> (VehicleParams, RoadAParams) {
    let mut v = base_vehicle.clone();
    v.sprung_mass_kg = u[0].exp();
    v.unsprung_mass_kg = u[1].exp();
    v.suspension_stiffness_n_per_m = u[2].exp();
    v.tyre_stiffness_n_per_m = u[3].exp();
    v.tyre_damping_n_s_per_m = u[4];
    let mut r = base_road.clone();
    r.break_wavenumber_cycles_per_m = u[5].exp();
    r.exponent_below_break = u[6];
    // n2 strictly between 1 and n1.
    r.exponent_above_break = 1.0 + (u[6] - 1.0) * u[7].clamp(0.01, 0.99);
    (v, r)
}

fn encode(v: &VehicleParams, r: &RoadAParams) -> [f64; DIMENSIONS] {
    let n1 = r.exponent_below_break;
    [
        v.sprung_mass_kg.ln(),
        v.unsprung_mass_kg.ln(),
        v.suspension_stiffness_n_per_m.ln(),
        v.tyre_stiffness_n_per_m.ln(),
        v.tyre_damping_n_s_per_m,
        r.break_wavenumber_cycles_per_m.ln(),
        n1,
        ((r.exponent_above_break - 1.0) / (n1 - 1.0).max(1e-9)).clamp(0.01, 0.99),
    ]
}

fn search_bounds(b: &Bounds) -> [(f64, f64); DIMENSIONS] {
    let ln = |(lo, hi): (f64, f64)| (lo.ln(), hi.ln());
    [
        ln(b.sprung_mass_kg),
        ln(b.unsprung_mass_kg),
        ln(b.suspension_stiffness_n_per_m),
        ln(b.tyre_stiffness_n_per_m),
        b.tyre_damping_n_s_per_m,
        ln(b.break_wavenumber_cycles_per_m),
        b.exponent_below_break,
        (0.01, 0.99),
    ]
}

/// The lowest wavenumber of road A's band [cycles/m] at which its r.m.s. is `rms_m`,
/// between a tenth of the harmonic spacing and the break (bisection on its logarithm; the
/// nearer end when the r.m.s. cannot be reached).
pub fn lowest_wavenumber_for_rms(road_a: &RoadAParams, rms_m: f64) -> f64 {
    let rms_at = |n_min: f64| {
        let mut r = road_a.clone();
        r.min_wavenumber_cycles_per_m = n_min;
        road_a_design_variance(&r).sqrt()
    };
    let (mut lo, mut hi) = (
        (0.1 * road_a.wavenumber_step_cycles_per_m).ln(),
        road_a.break_wavenumber_cycles_per_m.ln(),
    );
    // The r.m.s. falls as the band's lower end rises.
    if rms_at(lo.exp()) <= rms_m {
        return lo.exp();
    }
    if rms_at(hi.exp()) >= rms_m {
        return hi.exp();
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rms_at(mid.exp()) > rms_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// The cells' fits for a car and road A.
pub fn cell_fits(
    vehicle: &VehicleParams,
    road_a: &RoadAParams,
    base_road: &RoadParams,
    reference_damping_n_s_per_m: f64,
    targets: &[PassiveTarget],
) -> Vec<CellFit> {
    targets
        .iter()
        .map(|t| {
            let mut road = base_road.clone();
            road.profile = t.road;
            road.speed_kmh = t.speed_kmh;
            road.road_a = road_a.clone();
            let (c, comfort, holding) = optimal_passive(
                vehicle,
                &road,
                reference_damping_n_s_per_m,
                PassiveIndex::Combined,
            );
            CellFit {
                target: *t,
                damping_n_s_per_m: c,
                comfort_ms2: comfort,
                road_holding_mm: holding,
                comfort_error: comfort / t.comfort_ms2 - 1.0,
                road_holding_error: holding / t.road_holding_mm - 1.0,
            }
        })
        .collect()
}

fn cost_of(cells: &[CellFit]) -> f64 {
    cells
        .iter()
        .map(|c| (1.0 + c.comfort_error).ln().powi(2) + (1.0 + c.road_holding_error).ln().powi(2))
        .sum()
}

/// Fits the car and road A to the passive `targets`, from the base car and road (their
/// other fields are kept) and a grid of starts across the bounds.
pub fn calibrate(
    base_vehicle: &VehicleParams,
    base_road: &RoadParams,
    reference_damping_n_s_per_m: f64,
    targets: &[PassiveTarget],
    bounds: &Bounds,
) -> Calibration {
    let sb = search_bounds(bounds);
    let mut evaluations = 0u32;
    let mut objective = |u: &[f64]| {
        evaluations += 1;
        let (v, r) = decode(u, base_vehicle, &base_road.road_a);
        cost_of(&cell_fits(
            &v,
            &r,
            base_road,
            reference_damping_n_s_per_m,
            targets,
        ))
    };
    let base_u = encode(base_vehicle, &base_road.road_a);
    let base_cost = objective(&base_u);
    // Starts: the base, and the corners' midpoints of a coarse design (each quantity at a
    // quarter or three quarters of its range, alternating), so that the search does not
    // hinge on the typical car.
    let mut starts: Vec<Vec<f64>> = vec![
        base_u
            .iter()
            .zip(&sb)
            .map(|(x, (lo, hi))| x.clamp(*lo, *hi))
            .collect(),
    ];
    for pattern in 0..4u32 {
        starts.push(
            sb.iter()
                .enumerate()
                .map(|(i, (lo, hi))| {
                    let frac = if (pattern >> (i % 2)) & 1 == (i as u32 / 2) % 2 {
                        0.25
                    } else {
                        0.75
                    };
                    lo + frac * (hi - lo)
                })
                .collect(),
        );
    }
    let mut best: (Vec<f64>, f64) = (starts[0].clone(), f64::INFINITY);
    for start in &starts {
        // Two rounds: a restart at the first round's optimum escapes a collapsed simplex.
        let (u, f) = nelder_mead(&mut objective, start, 0.3, &sb, 300);
        let (u, f2) = nelder_mead(&mut objective, &u, 0.1, &sb, 200);
        let f = f.min(f2);
        if f < best.1 {
            best = (u, f);
        }
    }
    let (vehicle, mut road_a) = decode(&best.0, base_vehicle, &base_road.road_a);
    // The paper's r.m.s. of road A (0.012 m, as the base road is made) is kept by moving
    // the band's lowest wavenumber: wavelengths of hundreds of metres, which the car
    // follows without deflecting its suspension or its tyre.
    let base_rms = road_a_design_variance(&base_road.road_a).sqrt();
    road_a.min_wavenumber_cycles_per_m = lowest_wavenumber_for_rms(&road_a, base_rms);
    let cells = cell_fits(
        &vehicle,
        &road_a,
        base_road,
        reference_damping_n_s_per_m,
        targets,
    );
    let mut speeds: Vec<f64> = targets.iter().map(|t| t.speed_kmh).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    Calibration {
        road_a_rms_m: road_a_design_variance(&road_a).sqrt(),
        road_a_break_hz: speeds
            .iter()
            .map(|s| (*s, speed_m_s(*s) * road_a.break_wavenumber_cycles_per_m))
            .collect(),
        cost: cost_of(&cells),
        base_cost,
        cells,
        vehicle,
        road_a,
        bounds: *bounds,
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbw_physics::runner::Scenario;

    fn project() -> Scenario {
        Scenario::load(&dbw_physics::params::default_param_files(), &[]).expect("params/")
    }

    #[test]
    fn the_coarse_spectral_integral_is_the_fine_one() {
        // 1500 log-spaced nodes against the 200 000 of dbw-physics' time-domain check.
        let sc = project();
        for profile in [RoadKind::A, RoadKind::B] {
            let mut road = sc.road.clone();
            road.profile = profile;
            let (c, h) = spectral_passive_indices(&sc.vehicle, &road_grid(&road), 1500.0);
            let v = speed_m_s(road.speed_kmh);
            let (lo, hi) = match profile {
                RoadKind::A => (
                    v * road.road_a.min_wavenumber_cycles_per_m,
                    v * road.road_a.max_wavenumber_cycles_per_m,
                ),
                _ => (1e-3, 500.0),
            };
            let psd = |f: f64| match profile {
                RoadKind::A => road_a_psd(&road.road_a, v, f),
                _ => road_b_psd(&road.road_b, v, f),
            };
            let (acc, tyre, _) =
                dbw_physics::linear::passive_variances(&sc.vehicle, 1500.0, psd, lo, hi, 200_000);
            assert!(
                (c / acc.sqrt() - 1.0).abs() < 1e-3,
                "{profile:?}: {c} against {}",
                acc.sqrt()
            );
            assert!((h / (1e3 * tyre.sqrt()) - 1.0).abs() < 1e-3, "{profile:?}");
        }
    }

    #[test]
    fn the_fit_recovers_a_car_and_road_that_made_the_targets() {
        // Targets made by a known car and road A inside the bounds: the fit must give
        // them back to well within the 10 % the issue asks of the paper's numbers.
        let sc = project();
        let mut truth = sc.vehicle.clone();
        truth.sprung_mass_kg = 290.0;
        truth.unsprung_mass_kg = 42.0;
        truth.suspension_stiffness_n_per_m = 21_000.0;
        truth.tyre_stiffness_n_per_m = 180_000.0;
        truth.tyre_damping_n_s_per_m = 400.0;
        let mut road_a = sc.road.road_a.clone();
        road_a.break_wavenumber_cycles_per_m = 0.25;
        road_a.exponent_below_break = 1.9;
        road_a.exponent_above_break = 1.5;
        let places = [
            (50.0, RoadKind::B),
            (90.0, RoadKind::B),
            (50.0, RoadKind::A),
            (90.0, RoadKind::A),
        ];
        let made: Vec<PassiveTarget> = places
            .iter()
            .map(|&(speed_kmh, road)| PassiveTarget {
                speed_kmh,
                road,
                comfort_ms2: 1.0,
                road_holding_mm: 1.0,
            })
            .collect();
        let targets: Vec<PassiveTarget> = cell_fits(&truth, &road_a, &sc.road, 1500.0, &made)
            .iter()
            .map(|c| PassiveTarget {
                comfort_ms2: c.comfort_ms2,
                road_holding_mm: c.road_holding_mm,
                ..c.target
            })
            .collect();
        let fit = calibrate(&sc.vehicle, &sc.road, 1500.0, &targets, &Bounds::default());
        for c in &fit.cells {
            assert!(
                c.comfort_error.abs() < 0.02 && c.road_holding_error.abs() < 0.02,
                "{c:?}"
            );
        }
        assert!(fit.cost < 1e-3 && fit.cost < fit.base_cost, "{fit:?}");
    }
}
