//! The verdict's status, the same for a car and a bench, and the measure of the gap it is
//! judged on.

use serde::{Deserialize, Serialize};

/// What a diagnosis concludes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Nothing departs from the record by more than its noise floor.
    None,
    /// The kept effects bring every departing block (or validation test) to its floor.
    Explained,
    /// Effects are kept that remove a clear, consistent share of the gap with physical
    /// parameters, but a gap above the floor remains: the verdict says how much and where.
    Partial,
    /// Nothing of the library removes the gap by a clear margin.
    Unexplained,
}

impl Status {
    /// The name reports and JSON use.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::None => "none",
            Status::Explained => "explained",
            Status::Partial => "partial",
            Status::Unexplained => "unexplained",
        }
    }

    /// Whether the verdict names effects (explained or partial).
    pub fn names_effects(self) -> bool {
        matches!(self, Status::Explained | Status::Partial)
    }

    /// The status of a diagnosis that found a gap (`significant`), kept effects (`kept`),
    /// and left some part above its floor (`remains`).
    pub fn of(significant: bool, kept: bool, remains: bool) -> Status {
        match (significant, kept, remains) {
            (false, _, _) => Status::None,
            (true, false, _) => Status::Unexplained,
            (true, true, false) => Status::Explained,
            (true, true, true) => Status::Partial,
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The gap above the noise of one part (a validation test, a block on a held-out segment):
/// its excess χ² − 1 over the floor, none when at or below it.
pub fn excess(chi2: f64) -> f64 {
    if chi2.is_finite() {
        (chi2 - 1.0).max(0.0)
    } else {
        f64::INFINITY
    }
}

/// The gap above the floor of tests given as (NRMSE, floor NRMSE): Σ NRMSE² − floor²
/// where positive, a diverged test (non-finite NRMSE) counting 1e6. The one definition
/// behind `remaining_fraction` and the sparse term's `holdout_removed_fraction`.
pub fn gap_above_floor(tests: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    tests
        .into_iter()
        .map(|(n, f)| {
            if n.is_finite() {
                (n * n - f * f).max(0.0)
            } else {
                1e6
            }
        })
        .sum()
}

/// The share of the gap `before` that `after` leaves (0 when there was no gap).
pub fn remaining_share(before: f64, after: f64) -> f64 {
    if before > 0.0 && before.is_finite() {
        (after / before).clamp(0.0, f64::MAX)
    } else {
        0.0
    }
}

/// A kept effect's fitted parameters as the verdict reports them, bench and car alike: the
/// values, their standard errors (None where unknown, as on a bound) and their 95 %
/// intervals (value ± 1.96 SE), each by parameter name in the library's units. `se[j]`
/// belongs to parameter j; a missing entry counts as unknown.
pub fn parameter_maps(
    info: &dbw_physics::effects::EffectInfo,
    values: &[f64],
    se: &[Option<f64>],
) -> [serde_json::Map<String, serde_json::Value>; 3] {
    let se_of = |j: usize| se.get(j).copied().flatten();
    let named = |f: &dyn Fn(usize, f64) -> serde_json::Value| {
        info.parameters
            .iter()
            .zip(values)
            .enumerate()
            .map(|(j, (p, v))| (p.name.to_string(), f(j, *v)))
            .collect()
    };
    [
        named(&|_, v| serde_json::json!(v)),
        named(&|j, _| serde_json::json!(se_of(j))),
        named(&|j, v| match se_of(j) {
            Some(e) => serde_json::json!([v - 1.96 * e, v + 1.96 * e]),
            None => serde_json::Value::Null,
        }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_follows_the_gap_the_kept_effects_and_what_remains() {
        assert_eq!(Status::of(false, false, false), Status::None);
        assert_eq!(Status::of(false, true, true), Status::None);
        assert_eq!(Status::of(true, false, true), Status::Unexplained);
        assert_eq!(Status::of(true, true, false), Status::Explained);
        assert_eq!(Status::of(true, true, true), Status::Partial);
        assert!(Status::Partial.names_effects() && !Status::Unexplained.names_effects());
        assert_eq!(
            serde_json::to_string(&Status::Partial).expect("serialises"),
            "\"partial\""
        );
    }

    #[test]
    fn the_excess_is_above_the_floor_only() {
        assert_eq!(excess(0.8), 0.0);
        assert_eq!(excess(3.0), 2.0);
        assert_eq!(remaining_share(4.0, 1.0), 0.25);
        assert_eq!(remaining_share(0.0, 1.0), 0.0);
    }
}
