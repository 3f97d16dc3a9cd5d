//! What the optimiser and the metrics know of a model: a parametrised map from a test's
//! measured inputs (displacement, velocity, the known current or tension) to a force trace,
//! with parameter names and bounds.
//!
//! A model with one more effect (a series spring, a coil lag, a current-dependent shape
//! parameter, a Stribeck term) is one more implementation of [`ForceModel`]: more
//! parameters, another `simulate`. The optional separable structure ([`ForceModel::basis`])
//! only speeds the search up; a model without it is searched over all its parameters.

use dbw_physics::bouc_wen::BoucWen;
use dbw_physics::numerics::rk4_step;
use dbw_physics::params::BoucWenParams;

use crate::data::Test;

/// How the global search spreads its trials over a parameter's range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Uniformly.
    Linear,
    /// Uniformly in the logarithm (for a positive parameter spanning decades).
    Log,
}

/// One parameter: its name, unit, bounds and search scale. `lo == hi` fixes it.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// Name, as reported (and, where it is one, the parameter-file key below the damper).
    pub name: String,
    /// Unit, for reports.
    pub unit: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Search scale.
    pub scale: Scale,
}

impl ParamSpec {
    /// A parameter with the given bounds.
    pub fn new(name: &str, unit: &str, lo: f64, hi: f64, scale: Scale) -> Self {
        ParamSpec {
            name: name.into(),
            unit: unit.into(),
            lo,
            hi,
            scale,
        }
    }

    /// Whether the bounds fix the value.
    pub fn is_fixed(&self) -> bool {
        self.lo == self.hi
    }

    /// The value at `u` in [0, 1] of the range.
    pub fn from_unit(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.scale {
            Scale::Linear => self.lo + u * (self.hi - self.lo),
            Scale::Log => self.lo * (self.hi / self.lo).powf(u),
        }
    }

    /// Where `value` lies in the range, in [0, 1].
    pub fn to_unit(&self, value: f64) -> f64 {
        if self.is_fixed() {
            return 0.0;
        }
        let u = match self.scale {
            Scale::Linear => (value - self.lo) / (self.hi - self.lo),
            Scale::Log => (value / self.lo).ln() / (self.hi / self.lo).ln(),
        };
        u.clamp(0.0, 1.0)
    }

    /// d(unit coordinate)/d(value) at `value`.
    pub fn unit_per_value(&self, value: f64) -> f64 {
        match self.scale {
            Scale::Linear => 1.0 / (self.hi - self.lo),
            Scale::Log => 1.0 / (value * (self.hi / self.lo).ln()),
        }
    }
}

/// The force split into parts that are linear in some parameters:
/// F = rest + Σ_j θ_j·columns[j], θ_j the parameters of [`ForceModel::linear_params`].
#[derive(Debug, Clone, PartialEq)]
pub struct Basis {
    /// One column per linear parameter, in the order of `linear_params`, over the samples.
    pub columns: Vec<Vec<f64>>,
    /// The part of the force that depends on no linear parameter.
    pub rest: Vec<f64>,
}

/// One entry of a parameter file: a dotted key below the damper node, its value and a
/// comment.
#[derive(Debug, Clone, PartialEq)]
pub struct FileKey {
    /// Dotted key below `damper.ros__parameters` (for example `mrd.bouc_wen.n`).
    pub key: String,
    /// Value.
    pub value: f64,
    /// Comment written above it.
    pub comment: String,
}

/// A parametrised damper model that maps a test's measured inputs to a force trace.
pub trait ForceModel: Sync {
    /// A short name (`mrd`, `fd`).
    fn name(&self) -> &str;

    /// The parameters, in the order every parameter vector uses.
    fn params(&self) -> &[ParamSpec];

    /// Whether `test` carries the inputs this model needs.
    fn accepts(&self, test: &Test) -> bool;

    /// The modelled force [N] at samples `0..end` of `test` for parameters `p`, the
    /// internal state starting from rest at sample 0.
    fn simulate(&self, p: &[f64], test: &Test, end: usize) -> Vec<f64>;

    /// Indices of the parameters the force is linear in once the others are fixed (none
    /// by default). The search then runs over the others only and solves these by bounded
    /// linear least squares at each trial (separable least squares).
    fn linear_params(&self) -> Vec<usize> {
        Vec::new()
    }

    /// The separable form of `simulate` at samples `0..end` (ignoring the values of the
    /// linear parameters in `p`); `None` for a model without one.
    fn basis(&self, _p: &[f64], _test: &Test, _end: usize) -> Option<Basis> {
        None
    }

    /// Quantities derived from the parameters, reported beside them (name, unit, value).
    fn derived(&self, _p: &[f64]) -> Vec<(String, String, f64)> {
        Vec::new()
    }

    /// The parameter-file entries for `p` (only the keys the fit changes).
    fn file_keys(&self, _p: &[f64]) -> Vec<FileKey> {
        Vec::new()
    }
}

/// The largest h·|∂ż/∂z| an RK4 sub-step may take.
///
/// The Bouc-Wen law is rate-independent: dz/dx = A − |z|^n·(γ·sign(z·ẋ) + β), and its
/// linearisation in z has the rate |∂ż/∂z| = n·|z|^(n−1)·|γ·sign(z·ẋ) + β|·|ẋ|, at most
/// n·|γ·sign(z·ẋ) + β|·|ẋ| for |z| ≤ 1 (which A = β + γ guarantees from z = 0). That is
/// n·A on a loading branch (z and ẋ of one sign) and n·(γ − β) just after a reversal, which
/// for β < 0 is several times more. Each sample interval is cut into sub-steps of stroke
/// at most 0.2 / (that bound), taken with the signs at both ends of the interval (so a
/// reversal inside it counts), so that h·|λ| ≤ 0.2 and z moves by at most A·Δx ≤ 0.2 per
/// sub-step: far inside RK4's stability limit (2.78), with a local error of order
/// (h·λ)^5/120 < 3e-6 of z. A test checks that a sub-step four times finer changes a
/// trace by less than 1e-3 of its r.m.s.
pub const MAX_STEP_STIFFNESS: f64 = 0.2;

/// At most this many sub-steps per sample interval (a guard against a degenerate shape).
pub const MAX_SUBSTEPS: usize = 4000;

/// The Bouc-Wen state z at samples `0..end`, from z = 0 at sample 0, integrated with RK4
/// (the physics crate's `rk4_step` on `BoucWen::rate`) over the measured velocity,
/// linearly interpolated between samples, in sub-steps bounded by `max_step` (see
/// [`MAX_STEP_STIFFNESS`]). `shape` must be the parameters `bw` was made from.
pub fn integrate_z(
    bw: &BoucWen,
    shape: &BoucWenParams,
    test: &Test,
    end: usize,
    max_step: f64,
) -> Vec<f64> {
    let end = end.min(test.len());
    let mut z = Vec::with_capacity(end);
    if end == 0 {
        return z;
    }
    let (t, v) = (&test.time_s, &test.velocity_m_s);
    let n = shape.n;
    let (gamma, beta, a) = (shape.gamma_per_m, shape.beta_per_m, shape.a_per_m);
    let stiffness = |z: f64, v: f64| {
        let s = if z * v < 0.0 { -1.0 } else { 1.0 };
        n * (gamma * s + beta).abs()
    };
    let mut state = [0.0];
    z.push(0.0);
    for k in 0..end - 1 {
        let h = t[k + 1] - t[k];
        let (v0, v1) = (v[k], v[k + 1]);
        // The stroke of the interpolated velocity over the interval is at most this.
        let stroke = 0.5 * (v0.abs() + v1.abs()) * h;
        let bound = stiffness(state[0], v0).max(stiffness(state[0], v1)).max(a);
        let m = ((bound * stroke / max_step).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let dt = h / m as f64;
        let slope = (v1 - v0) / h;
        for j in 0..m {
            let t0 = j as f64 * dt;
            state = rk4_step(&state, t0, dt, |tau, y| [bw.rate(y[0], v0 + slope * tau)]);
        }
        z.push(state[0]);
    }
    z
}

/// The Bouc-Wen shape with its scale tied, A = β + γ (so |z| ≤ 1 and the gain α is a force
/// in N): from A [1/m], the fraction β/A and n.
pub fn tied_bouc_wen(a_per_m: f64, beta_fraction: f64, n: f64) -> BoucWenParams {
    let beta = beta_fraction * a_per_m;
    BoucWenParams {
        a_per_m,
        beta_per_m: beta,
        gamma_per_m: a_per_m - beta,
        n,
    }
}
