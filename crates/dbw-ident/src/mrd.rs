//! The paper's MRD model (eq 1-2) as the simulator runs it: the physics crate's
//! [`DamperModel`] with [`MrdModel`]'s current dependence α(i) = α0 + α1·i,
//! c0(i) = c00 + c01·i, k0(i) = k00 + k01·i and one Bouc-Wen shape for all currents, fitted
//! jointly over every training test; optionally with effects of the library
//! ([`dbw_physics::effects`]), whose parameters are fitted with the nominal ones.
//!
//! Bench tests at a constant coil current have the coil's lag settled before the first
//! sample, so the current is imposed as measured; a test whose current varies and is the
//! command runs the coil (and the drive's effects) from it.
//!
//! The Bouc-Wen gain α and the scale of z are redundant (z → s·z, α → α/s, A → s·A,
//! β, γ → β/s^n, γ/s^n give the same force), so the fit ties A = β + γ: |z| ≤ 1 and α is
//! the yield force in N, as in `params/damper.yaml`. The shape is searched as A, the
//! fraction β/A and n; β = (β/A)·A and γ = A − β are reported and written.

use dbw_physics::damper::{DamperLaw, DamperModel, MrdModel};
use dbw_physics::effects::{DamperEffects, EffectInfo};
use dbw_physics::params::{BoucWenParams, MrdParams};
use dbw_physics::stroke::{DriveInput, MAX_STEP_STIFFNESS, run_on_samples};

use crate::data::{Family, Test};
use crate::model::{
    Basis, FileKey, ForceModel, ParamSpec, Scale, damper_effects_of, effect_file_keys,
    effect_param_specs, stroke_samples, tied_bouc_wen,
};

/// Index of α0 [N].
pub const ALPHA0: usize = 0;
/// Index of α1 [N/A].
pub const ALPHA1: usize = 1;
/// Index of c00 [N s/m].
pub const C00: usize = 2;
/// Index of c01 [N s/(m A)].
pub const C01: usize = 3;
/// Index of k00 [N/m].
pub const K00: usize = 4;
/// Index of k01 [N/(m A)].
pub const K01: usize = 5;
/// Index of f0 [N].
pub const F0: usize = 6;
/// Index of A [1/m].
pub const A: usize = 7;
/// Index of β/A [-].
pub const BETA_FRACTION: usize = 8;
/// Index of n [-].
pub const N: usize = 9;
/// The number of nominal parameters; the effects' follow.
pub const NOMINAL: usize = 10;

/// The MRD of eq 1-2 with linear current dependence, and optional effects.
#[derive(Debug, Clone)]
pub struct MrdIdent {
    params: Vec<ParamSpec>,
    template: MrdParams,
    effects: Vec<&'static EffectInfo>,
    max_step: f64,
}

impl MrdIdent {
    /// The nominal model with the project's bounds; `template` gives what the bench does
    /// not fit (the coil's time constant and limits, the supply voltage: the project's
    /// `params/damper.yaml`). The bounds keep every value inside what `MrdParams`'s checks
    /// accept (α, c ≥ 0, k00 ≥ 0, −γ < β ≤ γ, 1 ≤ n), so that any fit can be written as a
    /// parameter file.
    pub fn new(template: &MrdParams) -> Self {
        let params = vec![
            ParamSpec::new("hysteretic_force_n_at_0a", "N", 0.0, 5000.0, Scale::Linear),
            ParamSpec::new(
                "hysteretic_force_n_per_a",
                "N/A",
                0.0,
                10000.0,
                Scale::Linear,
            ),
            ParamSpec::new(
                "viscous_damping_n_s_per_m_at_0a",
                "N s/m",
                0.0,
                50000.0,
                Scale::Linear,
            ),
            ParamSpec::new(
                "viscous_damping_n_s_per_m_per_a",
                "N s/(m A)",
                0.0,
                100000.0,
                Scale::Linear,
            ),
            ParamSpec::new(
                "stiffness_n_per_m_at_0a",
                "N/m",
                0.0,
                100000.0,
                Scale::Linear,
            ),
            ParamSpec::new(
                "stiffness_n_per_m_per_a",
                "N/(m A)",
                -100000.0,
                100000.0,
                Scale::Linear,
            ),
            ParamSpec::new("gas_force_n", "N", -1000.0, 1000.0, Scale::Linear),
            // Pre-yield strokes from 0.05 mm to 10 mm.
            ParamSpec::new("bouc_wen.a_per_m", "1/m", 100.0, 20000.0, Scale::Log),
            // β ≤ γ (dissipative, bounded) is β/A ≤ 0.5 when A = β + γ. Lower, the
            // unloading branch stiffens (γ − β = A·(1 − 2β/A)): at −1 it is three times A.
            // The fit ends on −1, but widening the bound to −4 lowered the training cost by
            // 0.3 % only (0.17855 to 0.17805) and left n unidentified (1.6 ± 1.0), so −1
            // keeps the shape identifiable.
            ParamSpec::new("bouc_wen.beta_fraction", "-", -1.0, 0.5, Scale::Linear),
            ParamSpec::new("bouc_wen.n", "-", 1.0, 4.0, Scale::Linear),
        ];
        MrdIdent {
            params,
            template: template.clone(),
            effects: Vec::new(),
            max_step: MAX_STEP_STIFFNESS,
        }
    }

    /// The same model with `effects` added; their parameters follow the nominal ones in
    /// every parameter vector, with the catalogue's fit ranges.
    pub fn with_effects(mut self, effects: &[&'static EffectInfo]) -> Self {
        self.params.truncate(NOMINAL);
        self.params.extend(effect_param_specs(effects));
        self.effects = effects.to_vec();
        if effects.iter().any(|e| e.name == "mount_compliance") {
            // A bush in series needs a viscous part to carry its force at every current.
            self.params[C00].lo = 1.0;
        }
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

    /// The Bouc-Wen shape of `p` (A = β + γ).
    pub fn bouc_wen_params(p: &[f64]) -> BoucWenParams {
        tied_bouc_wen(p[A], p[BETA_FRACTION], p[N])
    }

    /// The simulator's parameter struct for `p` (the template's coil and supply).
    pub fn mrd_params(&self, p: &[f64]) -> MrdParams {
        MrdParams {
            hysteretic_force_n_at_0a: p[ALPHA0],
            hysteretic_force_n_per_a: p[ALPHA1],
            viscous_damping_n_s_per_m_at_0a: p[C00],
            viscous_damping_n_s_per_m_per_a: p[C01],
            stiffness_n_per_m_at_0a: p[K00],
            stiffness_n_per_m_per_a: p[K01],
            gas_force_n: p[F0],
            bouc_wen: Self::bouc_wen_params(p),
            ..self.template.clone()
        }
    }

    /// The effects of `p`.
    pub fn damper_effects(&self, p: &[f64]) -> DamperEffects {
        damper_effects_of(&self.effects, &p[NOMINAL.min(p.len())..])
    }

    /// The physics crate's damper model for `p`, or None for a combination of effects it
    /// refuses.
    pub fn damper_model(&self, p: &[f64]) -> Option<DamperModel> {
        let fx = self.damper_effects(p);
        let law = DamperLaw::Mrd(MrdModel::with_effects(&self.mrd_params(p), &fx));
        DamperModel::from_law(law, &fx).ok()
    }

    /// The test's drive: its time-varying current and whether it is the command, or its
    /// constant (settled) current.
    fn run(
        &self,
        p: &[f64],
        test: &Test,
        end: usize,
    ) -> Option<Vec<dbw_physics::stroke::SampleOutput>> {
        let model = self.damper_model(p)?;
        let (input, samples) = match test.current_trace() {
            Some((trace, commanded)) => (
                if commanded {
                    DriveInput::Commanded
                } else {
                    DriveInput::Measured
                },
                stroke_samples(test, end, |k| trace[k]),
            ),
            None => {
                let i = test.current_a()?;
                (DriveInput::Measured, stroke_samples(test, end, |_| i))
            }
        };
        Some(run_on_samples(&model, &samples, input, self.max_step, None))
    }
}

impl ForceModel for MrdIdent {
    fn name(&self) -> &str {
        "mrd"
    }

    fn params(&self) -> &[ParamSpec] {
        &self.params
    }

    fn accepts(&self, test: &Test) -> bool {
        test.family == Family::Mrd && (test.current_a().is_some() || test.current_trace().is_some())
    }

    fn simulate(&self, p: &[f64], test: &Test, end: usize) -> Vec<f64> {
        match self.run(p, test, end) {
            Some(out) => out.iter().map(|o| o.force_n).collect(),
            None => vec![f64::NAN; end.min(test.len())],
        }
    }

    fn linear_params(&self) -> Vec<usize> {
        if self.effects.iter().all(|e| e.separable) {
            vec![ALPHA0, ALPHA1, C00, C01, K00, K01, F0]
        } else {
            Vec::new()
        }
    }

    fn basis(&self, p: &[f64], test: &Test, end: usize) -> Option<Basis> {
        if self.linear_params().is_empty() {
            return None;
        }
        // Eq 1 term by term, as the physics splits it, on the z and current the damper
        // ran with: z depends on the shape and the stroke only, the current on the drive,
        // neither on α ... f0.
        let out = self.run(p, test, end)?;
        let n = out.len();
        let z: Vec<f64> = out.iter().map(|o| o.z).collect();
        let acceleration: Vec<f64> = out.iter().map(|o| o.acceleration_m_s2).collect();
        let current: Vec<f64> = out.iter().map(|o| o.current_a).collect();
        Basis::of_model(
            &self.damper_model(p)?,
            &test.displacement_m[..n],
            &test.velocity_m_s[..n],
            &acceleration,
            &z,
            &current,
        )
    }

    fn derived(&self, p: &[f64]) -> Vec<(String, String, f64)> {
        let bw = Self::bouc_wen_params(p);
        vec![
            ("bouc_wen.beta_per_m".into(), "1/m".into(), bw.beta_per_m),
            ("bouc_wen.gamma_per_m".into(), "1/m".into(), bw.gamma_per_m),
            ("pre_yield_stroke_mm".into(), "mm".into(), 1e3 / bw.a_per_m),
        ]
    }

    fn file_keys(&self, p: &[f64]) -> Vec<FileKey> {
        let bw = Self::bouc_wen_params(p);
        let key = |key: &str, value: f64, comment: &str| FileKey {
            key: format!("mrd.{key}"),
            value,
            comment: comment.into(),
        };
        let mut keys = vec![
            key(
                "hysteretic_force_n_at_0a",
                p[ALPHA0],
                "alpha0 [N]: yield force at 0 A (|z| <= 1).",
            ),
            key(
                "hysteretic_force_n_per_a",
                p[ALPHA1],
                "alpha1 [N/A]: its growth with current.",
            ),
            key(
                "viscous_damping_n_s_per_m_at_0a",
                p[C00],
                "c00 [N s/m]: post-yield viscous slope at 0 A.",
            ),
            key(
                "viscous_damping_n_s_per_m_per_a",
                p[C01],
                "c01 [N s/(m A)]: its growth with current.",
            ),
            key("stiffness_n_per_m_at_0a", p[K00], "k00 [N/m]."),
            key("stiffness_n_per_m_per_a", p[K01], "k01 [N/(m A)]."),
            key(
                "bouc_wen.a_per_m",
                bw.a_per_m,
                "A [1/m] = beta + gamma, so |z| <= 1; 1/A is the pre-yield stroke.",
            ),
            key("bouc_wen.beta_per_m", bw.beta_per_m, "beta [1/m]."),
            key("bouc_wen.gamma_per_m", bw.gamma_per_m, "gamma [1/m]."),
            key("bouc_wen.n", bw.n, "n [-]."),
        ];
        keys.extend(effect_file_keys(&self.effects, &p[NOMINAL..]));
        keys
    }
}
