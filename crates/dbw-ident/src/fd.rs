//! The paper's FD model (eq 3-4), F = α·z with the Bouc-Wen law of
//! [`dbw_physics::bouc_wen::BoucWen`], on the banded rotary friction damper of the ARTS data.
//!
//! There the band tension T plays the role of the paper's actuator pressure P_A. The
//! simulator's α(P_A) = μ·N_pads·A_pad·P_A is proportional; here α = gain·T + offset. The
//! offset (friction with a slack band) is fitted only when the training tests span two or
//! more tensions: at a single tension α is one number and gain and offset cannot be told
//! apart, so the offset is fixed at 0 and α is taken proportional to T, as in the paper.
//! As for the MRD, A = β + γ ties the scale of z (|z| ≤ 1, α the sliding force in N).

use dbw_physics::bouc_wen::BoucWen;

use crate::data::{Family, N_PER_LBF, Test};
use crate::model::{
    Basis, FileKey, ForceModel, MAX_STEP_STIFFNESS, ParamSpec, Scale, integrate_z, tied_bouc_wen,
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

/// The FD of eq 3-4 with α = gain·T + offset.
#[derive(Debug, Clone)]
pub struct FdIdent {
    params: Vec<ParamSpec>,
    max_step: f64,
}

impl FdIdent {
    /// The model; `free_offset` lets the offset vary, otherwise it is fixed at 0.
    pub fn new(free_offset: bool) -> Self {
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
            max_step: MAX_STEP_STIFFNESS,
        }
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

    fn z_trace(&self, p: &[f64], test: &Test, end: usize) -> Vec<f64> {
        let shape = tied_bouc_wen(p[A], p[BETA_FRACTION], p[N]);
        let bw = BoucWen::new(&shape);
        integrate_z(&bw, &shape, test, end, self.max_step)
    }

    fn alpha_n(p: &[f64], tension_n: f64) -> f64 {
        p[GAIN] * tension_n + p[OFFSET]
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
        test.family == Family::Fd && test.tension_n().is_some()
    }

    fn simulate(&self, p: &[f64], test: &Test, end: usize) -> Vec<f64> {
        let alpha = Self::alpha_n(p, test.tension_n().unwrap_or(0.0));
        self.z_trace(p, test, end)
            .into_iter()
            .map(|z| alpha * z)
            .collect()
    }

    fn linear_params(&self) -> Vec<usize> {
        vec![GAIN, OFFSET]
    }

    fn basis(&self, p: &[f64], test: &Test, end: usize) -> Option<Basis> {
        let t = test.tension_n()?;
        let z = self.z_trace(p, test, end);
        let n = z.len();
        Some(Basis {
            columns: vec![z.iter().map(|zk| t * zk).collect(), z],
            rest: vec![0.0; n],
        })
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
        vec![
            key(
                "a_per_m",
                p[A],
                "A [1/m] = beta + gamma, so |z| <= 1; 1/A is the pre-sliding stroke.",
            ),
            key("beta_per_m", beta, "beta [1/m]."),
            key("gamma_per_m", p[A] - beta, "gamma [1/m]."),
            key("n", p[N], "n [-]."),
        ]
    }
}
