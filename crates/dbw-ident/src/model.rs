//! What the optimiser and the metrics know of a model: a parametrised map from a test's
//! measured inputs (displacement, velocity, the known current or tension) to a force trace,
//! with parameter names and bounds.
//!
//! A model with one more effect (a series spring, a coil lag, a current-dependent shape
//! parameter, a Stribeck term) is one more implementation of [`ForceModel`]: more
//! parameters, another `simulate`. The optional separable structure ([`ForceModel::basis`])
//! only speeds the search up; a model without it is searched over all its parameters.

use dbw_physics::damper::DamperModel;
use dbw_physics::effects::{DamperEffects, EffectInfo, EffectSetting};
use dbw_physics::params::BoucWenParams;
use dbw_physics::stroke::StrokeSample;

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

impl Basis {
    /// The basis of `model`'s force over a run's samples: at each, the physics' own split
    /// of the force into its linear coefficients' multipliers and the rest
    /// ([`DamperModel::linear_terms`]), at stroke `x`, `v`, `a`, the run's Bouc-Wen `z` and
    /// drive output `drive`. None where the force is not linear in them.
    pub fn of_model(
        model: &DamperModel,
        x: &[f64],
        v: &[f64],
        a: &[f64],
        z: &[f64],
        drive: &[f64],
    ) -> Option<Basis> {
        let n = x
            .len()
            .min(v.len())
            .min(a.len())
            .min(z.len())
            .min(drive.len());
        let mut columns: Vec<Vec<f64>> = Vec::new();
        let mut rest = Vec::with_capacity(n);
        for k in 0..n {
            let t = model.linear_terms(x[k], v[k], a[k], z[k], drive[k])?;
            if columns.is_empty() {
                columns = vec![Vec::with_capacity(n); t.columns().len()];
            }
            for (c, value) in columns.iter_mut().zip(t.columns()) {
                c.push(*value);
            }
            rest.push(t.rest);
        }
        Some(Basis { columns, rest })
    }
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

pub use dbw_physics::stroke::{MAX_STEP_STIFFNESS, MAX_SUBSTEPS};

/// The samples `0..end` of `test` as the physics crate's stroke samples, with the drive
/// input `drive_at(k)` at each.
pub fn stroke_samples(
    test: &Test,
    end: usize,
    drive_at: impl Fn(usize) -> f64,
) -> Vec<StrokeSample> {
    let end = end.min(test.len());
    (0..end)
        .map(|k| StrokeSample {
            time_s: test.time_s[k],
            displacement_m: test.displacement_m[k],
            velocity_m_s: test.velocity_m_s[k],
            drive: drive_at(k),
        })
        .collect()
}

/// The parameter specs of the effects `effects` (their catalogue fit ranges), named
/// `effects.<effect>.<parameter>`.
pub fn effect_param_specs(effects: &[&'static EffectInfo]) -> Vec<ParamSpec> {
    effects
        .iter()
        .flat_map(|e| {
            e.parameters.iter().map(move |p| {
                ParamSpec::new(
                    &format!("effects.{}.{}", e.name, p.name),
                    p.unit,
                    p.fit_lo,
                    p.fit_hi,
                    if p.log_scale {
                        Scale::Log
                    } else {
                        Scale::Linear
                    },
                )
            })
        })
        .collect()
}

/// The damper effects of `effects` with their values from `values` (in the order of
/// [`effect_param_specs`]).
pub fn damper_effects_of(effects: &[&'static EffectInfo], values: &[f64]) -> DamperEffects {
    let mut fx = DamperEffects::default();
    let mut at = 0;
    for e in effects {
        let n = e.parameters.len();
        let setting = EffectSetting {
            info: e,
            values: values[at..at + n].to_vec(),
        };
        setting.apply_to_damper(&mut fx);
        at += n;
    }
    fx
}

/// The parameter-file entries of `effects` at `values`.
pub fn effect_file_keys(effects: &[&'static EffectInfo], values: &[f64]) -> Vec<FileKey> {
    let mut out = Vec::new();
    let mut at = 0;
    for e in effects {
        if e.parameters.is_empty() {
            out.push(FileKey {
                key: format!("effects.{}.enabled", e.name),
                value: f64::NAN,
                comment: format!("{} ({}): {}.", e.name, e.block, e.definition),
            });
        }
        for p in e.parameters {
            out.push(FileKey {
                key: format!("effects.{}.{}", e.name, p.name),
                value: values[at],
                comment: format!("{} ({}) [{}]: {}.", e.name, e.block, p.unit, p.doc),
            });
            at += 1;
        }
    }
    out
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
