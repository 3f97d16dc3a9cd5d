//! The paper's FD model (eq 3-4), F = α·z with the Bouc-Wen law, as the simulator runs it
//! (the physics crate's [`FdModel`] in a [`DamperModel`]), on the banded rotary friction
//! damper of the ARTS data; optionally with effects of the library.
//!
//! There the band tension T plays the role of the paper's actuator pressure P_A. The
//! simulator's α(P_A) = μ·N_pads·A_pad·P_A is proportional; here α = gain·T + offset
//! ([`FdModel::with_linear_alpha`]), T imposed as measured. The offset (friction with a
//! slack band) is fitted only when the training tests span two or more tensions: at a
//! single tension α is one number and gain and offset cannot be told apart, so the offset
//! is fixed at 0 and α is taken proportional to T, as in the paper. As for the MRD,
//! A = β + γ ties the scale of z (|z| ≤ 1, α the sliding force in N).

use dbw_physics::damper::{DamperLaw, DamperModel, FdModel};
use dbw_physics::effects::{DamperEffects, EffectInfo};
use dbw_physics::params::FdParams;
use dbw_physics::stroke::{DriveInput, MAX_STEP_STIFFNESS, run_on_samples};

use crate::data::{Family, N_PER_LBF, Test};
use crate::model::{
    Basis, FileKey, ForceModel, ParamSpec, Scale, damper_effects_of, effect_file_keys,
    effect_param_specs, stroke_samples, tied_bouc_wen,
};

/// Index of the gain [N of sliding force per N of band tension].
pub const GAIN: usize = 0;
/// Index of the offset [N].
pub const OFFSET: usize = 1;
/// Index of A [1/m].
pub const A: usize = 2;
/// Index of β/A [-].
pub const BETA_FRACTION: usize = 3;
/// Index of n [-].
pub const N: usize = 4;
/// The number of nominal parameters; the effects' follow.
pub const NOMINAL: usize = 5;

/// The FD of eq 3-4 with α = gain·T + offset, and optional effects.
#[derive(Debug, Clone)]
pub struct FdIdent {
    params: Vec<ParamSpec>,
    template: FdParams,
    effects: Vec<&'static EffectInfo>,
    reference_drive: f64,
    max_step: f64,
}

impl FdIdent {
    /// The model; `free_offset` lets the offset vary, otherwise it is fixed at 0.
    /// `template` gives what the bench does not fit (the valve and hydraulics, used only by
    /// a test whose pressure is the command); `reference_drive` is the drive level the
    /// pressure-dependent effects refer to (P_ref of `presliding_stiffness`: on a bench,
    /// the largest training tension or pressure).
    pub fn new(free_offset: bool, template: &FdParams, reference_drive: f64) -> Self {
        let offset_hi = if free_offset { 50000.0 } else { 0.0 };
        let params = vec![
            ParamSpec::new("gain", "N/N", 0.0, 1000.0, Scale::Linear),
            ParamSpec::new("offset_n", "N", 0.0, offset_hi, Scale::Linear),
            // Pre-sliding strokes from 0.05 mm to 100 mm (the band damper has backlash).
            ParamSpec::new("bouc_wen.a_per_m", "1/m", 10.0, 20000.0, Scale::Log),
            ParamSpec::new("bouc_wen.beta_fraction", "-", -1.0, 0.5, Scale::Linear),
            ParamSpec::new("bouc_wen.n", "-", 1.0, 4.0, Scale::Linear),
        ];
        FdIdent {
            params,
            template: template.clone(),
            effects: Vec::new(),
            reference_drive: reference_drive.max(1e-9),
            max_step: MAX_STEP_STIFFNESS,
        }
    }

    /// The same model with `effects` added after the nominal parameters.
    pub fn with_effects(mut self, effects: &[&'static EffectInfo]) -> Self {
        self.params.truncate(NOMINAL);
        self.params.extend(effect_param_specs(effects));
        self.effects = effects.to_vec();
        self
    }

    /// The effects in the model.
    pub fn effects(&self) -> &[&'static EffectInfo] {
        &self.effects
    }

    /// The same model integrated with another sub-step bound (for convergence checks).
    pub fn with_max_step(mut self, max_step: f64) -> Self {
        self.max_step = max_step;
        self
    }

    /// Whether the offset is fitted.
    pub fn free_offset(&self) -> bool {
        !self.params[OFFSET].is_fixed()
    }

    /// The effects of `p`.
    pub fn damper_effects(&self, p: &[f64]) -> DamperEffects {
        damper_effects_of(&self.effects, &p[NOMINAL.min(p.len())..])
    }

    /// The physics crate's damper model for `p`, or None for a combination it refuses.
    pub fn damper_model(&self, p: &[f64]) -> Option<DamperModel> {
        let fx = self.damper_effects(p);
        let mut fd = self.template.clone();
        fd.bouc_wen = tied_bouc_wen(p[A], p[BETA_FRACTION], p[N]);
        fd.supply.pressure_pa = self.reference_drive;
        let law = FdModel::with_effects(&fd, &fx).with_linear_alpha(p[GAIN], p[OFFSET]);
        DamperModel::from_law(DamperLaw::Fd(law), &fx).ok()
    }

    fn alpha_n(p: &[f64], tension_n: f64) -> f64 {
        p[GAIN] * tension_n + p[OFFSET]
    }

    fn run(
        &self,
        p: &[f64],
        test: &Test,
        end: usize,
    ) -> Option<Vec<dbw_physics::stroke::SampleOutput>> {
        let model = self.damper_model(p)?;
        let (input, samples) = match test.pressure_trace() {
            Some((trace, commanded)) => (
                if commanded {
                    DriveInput::Commanded
                } else {
                    DriveInput::Measured
                },
                stroke_samples(test, end, |k| trace[k]),
            ),
            None => {
                let t = test.tension_n()?;
                (DriveInput::Measured, stroke_samples(test, end, |_| t))
            }
        };
        Some(run_on_samples(&model, &samples, input, self.max_step, None))
    }
}

impl ForceModel for FdIdent {
    fn name(&self) -> &str {
        "fd"
    }

    fn params(&self) -> &[ParamSpec] {
        &self.params
    }

    fn accepts(&self, test: &Test) -> bool {
        test.family == Family::Fd && (test.tension_n().is_some() || test.pressure_trace().is_some())
    }

    fn simulate(&self, p: &[f64], test: &Test, end: usize) -> Vec<f64> {
        match self.run(p, test, end) {
            Some(out) => out.iter().map(|o| o.force_n).collect(),
            None => vec![f64::NAN; end.min(test.len())],
        }
    }

    fn linear_params(&self) -> Vec<usize> {
        // With α = gain·T + offset the force is linear in both as long as z does not
        // depend on α: true of a pressure-dependent shape (it depends on T), a Stribeck
        // factor (on the velocity) and seal friction (added apart); not of a bush or fade.
        if self.effects.iter().all(|e| e.separable) {
            vec![GAIN, OFFSET]
        } else {
            Vec::new()
        }
    }

    fn basis(&self, p: &[f64], test: &Test, end: usize) -> Option<Basis> {
        if self.linear_params().is_empty() {
            return None;
        }
        let out = self.run(p, test, end)?;
        let n = out.len();
        // The drive level at each sample: the test's constant one, or its trace as the run
        // imposed (or, commanded, reached) it.
        let level: Vec<f64> = match test.pressure_trace() {
            Some(_) => out.iter().map(|o| o.actuator_pressure_pa).collect(),
            None => vec![test.tension_n()?; n],
        };
        let z: Vec<f64> = out.iter().map(|o| o.z).collect();
        let acceleration: Vec<f64> = out.iter().map(|o| o.acceleration_m_s2).collect();
        Basis::of_model(
            &self.damper_model(p)?,
            &test.displacement_m[..n],
            &test.velocity_m_s[..n],
            &acceleration,
            &z,
            &level,
        )
    }

    fn derived(&self, p: &[f64]) -> Vec<(String, String, f64)> {
        let beta = p[BETA_FRACTION] * p[A];
        vec![
            ("bouc_wen.beta_per_m".into(), "1/m".into(), beta),
            ("bouc_wen.gamma_per_m".into(), "1/m".into(), p[A] - beta),
            ("pre_sliding_stroke_mm".into(), "mm".into(), 1e3 / p[A]),
            (
                "sliding_force_n_at_30lb".into(),
                "N".into(),
                Self::alpha_n(p, 30.0 * N_PER_LBF),
            ),
        ]
    }

    fn file_keys(&self, p: &[f64]) -> Vec<FileKey> {
        // Only the shape of the frictional memory carries over to the simulator's FD: its
        // α comes from μ, the pads and the hydraulics, which the band damper does not have.
        let beta = p[BETA_FRACTION] * p[A];
        let key = |key: &str, value: f64, comment: &str| FileKey {
            key: format!("fd.bouc_wen.{key}"),
            value,
            comment: comment.into(),
        };
        let mut keys = vec![
            key(
                "a_per_m",
                p[A],
                "A [1/m] = beta + gamma, so |z| <= 1; 1/A is the pre-sliding stroke.",
            ),
            key("beta_per_m", beta, "beta [1/m]."),
            key("gamma_per_m", p[A] - beta, "gamma [1/m]."),
            key("n", p[N], "n [-]."),
        ];
        keys.extend(effect_file_keys(&self.effects, &p[NOMINAL..]));
        keys
    }
}
