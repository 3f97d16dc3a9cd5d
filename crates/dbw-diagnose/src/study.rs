//! Many recordings as one study: each bag's diagnosis (as `diagnose --json` prints it)
//! reduced to a joint view. Which effect holds on every bag, whether its size is one value
//! for all (within the bags' intervals), that value, which effects drift with a bag's
//! metadata (kilometres, days, temperature), and what remains per bag.
//!
//! The reduction reads only the per-bag results ([`BagResult`], the files a cluster's array
//! tasks write), never the bags, so that a study reduced in process and one reduced from a
//! directory of results are the same, byte for byte: timing fields (`wall_s`) are dropped
//! from the per-bag diagnoses for that reason.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A bag's drift is named when its slope lies this many standard errors from zero.
pub const DRIFT_Z: f64 = 3.0;
/// The consistency test's level: one value for all bags is rejected when the spread's χ²
/// exceeds its quantile at 1 − this.
pub const CONSISTENCY_ALPHA: f64 = 0.05;
/// z of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// One bag's result: what an array task writes, and what the reduction reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagResult {
    /// Its place in the study's list (the order of the study's tables).
    pub index: usize,
    /// Its name in the study (unique).
    pub name: String,
    /// Its path as given.
    pub path: String,
    /// Its metadata (`--meta`, the list file's `key=value` fields).
    #[serde(default)]
    pub meta: BTreeMap<String, String>,
    /// Its diagnosis, as `diagnose --json` prints it (absent when it failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<Value>,
    /// Why it could not be diagnosed (absent when it was).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A parameter's value and 95 % interval on one bag.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerBag {
    /// The bag.
    pub name: String,
    /// Each parameter's value, in the library's units.
    pub parameters: BTreeMap<String, f64>,
    /// Each parameter's 95 % interval (null where the fit gave no standard error).
    pub interval_95: BTreeMap<String, Option<[f64; 2]>>,
}

/// One effect across the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointEffect {
    /// The effect.
    pub effect: String,
    /// Its block.
    pub block: String,
    /// The bags on which it was kept.
    pub bags: Vec<String>,
    /// Whether it was kept on every bag that was diagnosed.
    pub on_every_bag: bool,
    /// Whether one value of each parameter fits every bag within its interval (χ² of the
    /// spread about the inverse-variance mean below its 95 % quantile); null when fewer
    /// than two bags give an interval.
    pub consistent: Option<bool>,
    /// χ² of the spread, summed over the parameters.
    pub chi2: f64,
    /// Its degrees of freedom.
    pub dof: usize,
    /// The shared value where consistent: the inverse-variance combination of the per-bag
    /// fits (the joint maximum of their Gaussian likelihoods).
    pub joint_parameters: Option<BTreeMap<String, f64>>,
    /// Its 95 % interval.
    pub joint_interval_95: Option<BTreeMap<String, [f64; 2]>>,
    /// Each bag's own.
    pub per_bag: Vec<PerBag>,
}

/// A parameter that moves with a bag's metadata.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Drift {
    /// The effect.
    pub effect: String,
    /// Its parameter.
    pub parameter: String,
    /// The metadata key it is regressed on.
    pub against: String,
    /// The weighted least-squares slope [parameter unit per metadata unit].
    pub slope: f64,
    /// Its standard error (inflated by the fit's reduced χ² where above 1).
    pub slope_standard_error: f64,
    /// Whether |slope| exceeds [`DRIFT_Z`] standard errors.
    pub drifts: bool,
    /// The bags it was regressed over.
    pub bags: usize,
}

/// What remains on one bag.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Remaining {
    /// The bag.
    pub name: String,
    /// Its verdict.
    pub status: String,
    /// The share of its held-out gap its kept effects leave.
    pub remaining_fraction: f64,
    /// The effects kept on it.
    pub effects: Vec<String>,
}

/// A bag that could not be diagnosed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failed {
    /// The bag.
    pub name: String,
    /// Its path.
    pub path: String,
    /// Why.
    pub error: String,
}

/// The study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Study {
    /// Each diagnosed bag: `name`, `meta` and its `diagnosis` (without timings).
    pub bags: Vec<Value>,
    /// The joint view, one entry per effect kept on any bag.
    pub effects: Vec<JointEffect>,
    /// Each kept parameter against each numeric metadata key given on three bags or more.
    pub drift: Vec<Drift>,
    /// Per bag, what remains.
    pub remaining: Vec<Remaining>,
    /// The bags that could not be read or diagnosed.
    pub failed: Vec<Failed>,
}

/// `v` without its `wall_s` fields, at any depth.
pub fn without_timings(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| k.as_str() != "wall_s")
                .map(|(k, x)| (k.clone(), without_timings(x)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_timings).collect()),
        other => other.clone(),
    }
}

/// The χ² quantile at probability `p` for `k` degrees of freedom (Wilson-Hilferty: within
/// 3 % of the exact value at k = 1 and closer above).
pub fn chi2_quantile(p: f64, k: usize) -> f64 {
    if k == 0 {
        return 0.0;
    }
    let z = normal_quantile(p);
    let k = k as f64;
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + z * c.sqrt()).powi(3)
}

/// The standard normal quantile (Acklam's rational approximation, relative error below
/// 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p_low = 0.02425;
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let tail = |q: f64| {
        let q = (-2.0 * q.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < p_low {
        tail(p)
    } else if p > 1.0 - p_low {
        -tail(1.0 - p)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// A kept effect as one bag's diagnosis gives it.
struct Kept {
    effect: String,
    block: String,
    parameters: BTreeMap<String, f64>,
    interval_95: BTreeMap<String, Option<[f64; 2]>>,
}

fn kept_of(diagnosis: &Value) -> Vec<Kept> {
    let Some(effects) = diagnosis["verdict"]["effects"].as_array() else {
        return Vec::new();
    };
    effects
        .iter()
        .filter_map(|e| {
            let effect = e["effect"].as_str()?.to_string();
            let block = e["block"].as_str().unwrap_or("").to_string();
            let parameters: BTreeMap<String, f64> = e["parameters"]
                .as_object()?
                .iter()
                .filter_map(|(k, v)| Some((k.clone(), v.as_f64()?)))
                .collect();
            let interval_95 = parameters
                .keys()
                .map(|k| {
                    let iv = e["interval_95"][k]
                        .as_array()
                        .and_then(|a| Some([a.first()?.as_f64()?, a.get(1)?.as_f64()?]));
                    (k.clone(), iv.filter(|[lo, hi]| hi > lo))
                })
                .collect();
            Some(Kept {
                effect,
                block,
                parameters,
                interval_95,
            })
        })
        .collect()
}

/// A standard error from a 95 % interval.
fn se_of(iv: [f64; 2]) -> f64 {
    (iv[1] - iv[0]) / (2.0 * Z95)
}

/// Weighted least squares of y on (1, x) with weights w: slope, its standard error and
/// the reduced χ² (None when x does not vary).
fn weighted_slope(points: &[(f64, f64, f64)]) -> Option<(f64, f64, f64)> {
    let (sw, sx, sy) = points.iter().fold((0.0, 0.0, 0.0), |(a, b, c), (x, y, w)| {
        (a + w, b + w * x, c + w * y)
    });
    if sw <= 0.0 {
        return None;
    }
    let (mx, my) = (sx / sw, sy / sw);
    let sxx: f64 = points.iter().map(|(x, _, w)| w * (x - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = points.iter().map(|(x, y, w)| w * (x - mx) * (y - my)).sum();
    let slope = sxy / sxx;
    let chi2: f64 = points
        .iter()
        .map(|(x, y, w)| w * (y - my - slope * (x - mx)).powi(2))
        .sum();
    let dof = points.len().saturating_sub(2).max(1) as f64;
    let reduced = chi2 / dof;
    Some((slope, (reduced.max(1.0) / sxx).sqrt(), reduced))
}

/// The study of `results` (in any order; the study lists them by [`BagResult::index`]).
pub fn reduce(results: &[BagResult]) -> Study {
    let mut results: Vec<&BagResult> = results.iter().collect();
    results.sort_by_key(|r| r.index);
    let mut bags = Vec::new();
    let mut failed = Vec::new();
    let mut remaining = Vec::new();
    let mut per_bag_kept: Vec<(&BagResult, Vec<Kept>)> = Vec::new();
    for r in &results {
        match (&r.diagnosis, &r.error) {
            (Some(d), None) => {
                bags.push(serde_json::json!({
                    "name": r.name,
                    "path": r.path,
                    "meta": r.meta,
                    "diagnosis": without_timings(d),
                }));
                let kept = kept_of(d);
                remaining.push(Remaining {
                    name: r.name.clone(),
                    status: d["verdict"]["status"].as_str().unwrap_or("").to_string(),
                    remaining_fraction: d["verdict"]["remaining_fraction"]
                        .as_f64()
                        .unwrap_or(f64::NAN),
                    effects: kept.iter().map(|k| k.effect.clone()).collect(),
                });
                per_bag_kept.push((r, kept));
            }
            _ => failed.push(Failed {
                name: r.name.clone(),
                path: r.path.clone(),
                error: r
                    .error
                    .clone()
                    .unwrap_or_else(|| "no diagnosis in its result".into()),
            }),
        }
    }
    let diagnosed = per_bag_kept.len();
    // Effects in the order they first appear.
    let mut names: Vec<(String, String)> = Vec::new();
    for (_, kept) in &per_bag_kept {
        for k in kept {
            if !names.iter().any(|(n, _)| *n == k.effect) {
                names.push((k.effect.clone(), k.block.clone()));
            }
        }
    }
    let mut effects = Vec::new();
    let mut drift = Vec::new();
    for (name, block) in names {
        let on: Vec<(&BagResult, &Kept)> = per_bag_kept
            .iter()
            .filter_map(|(r, kept)| kept.iter().find(|k| k.effect == name).map(|k| (*r, k)))
            .collect();
        let parameter_names: Vec<String> = on
            .first()
            .map(|(_, k)| k.parameters.keys().cloned().collect())
            .unwrap_or_default();
        let (mut chi2, mut dof, mut testable) = (0.0, 0usize, false);
        let mut joint = BTreeMap::new();
        let mut joint_iv = BTreeMap::new();
        for p in &parameter_names {
            let pts: Vec<(f64, f64)> = on
                .iter()
                .filter_map(|(_, k)| {
                    let v = *k.parameters.get(p)?;
                    let se = se_of((*k.interval_95.get(p)?)?);
                    (se > 0.0 && v.is_finite()).then_some((v, 1.0 / (se * se)))
                })
                .collect();
            if pts.len() >= 2 {
                testable = true;
            }
            let sw: f64 = pts.iter().map(|(_, w)| w).sum();
            if sw > 0.0 {
                let mean = pts.iter().map(|(v, w)| v * w).sum::<f64>() / sw;
                chi2 += pts.iter().map(|(v, w)| w * (v - mean).powi(2)).sum::<f64>();
                dof += pts.len() - 1;
                let se = sw.recip().sqrt();
                joint.insert(p.clone(), mean);
                joint_iv.insert(p.clone(), [mean - Z95 * se, mean + Z95 * se]);
            }
            // Drift against each numeric metadata key the bags share.
            let mut keys: Vec<&String> = on.iter().flat_map(|(r, _)| r.meta.keys()).collect();
            keys.sort();
            keys.dedup();
            for key in keys {
                let pts: Vec<(f64, f64, f64)> = on
                    .iter()
                    .filter_map(|(r, k)| {
                        let x: f64 = r.meta.get(key)?.trim().parse().ok()?;
                        let v = *k.parameters.get(p)?;
                        let se = se_of((*k.interval_95.get(p)?)?);
                        (x.is_finite() && se > 0.0).then_some((x, v, 1.0 / (se * se)))
                    })
                    .collect();
                if pts.len() < 3 {
                    continue;
                }
                if let Some((slope, se, _)) = weighted_slope(&pts) {
                    drift.push(Drift {
                        effect: name.clone(),
                        parameter: p.clone(),
                        against: key.clone(),
                        slope,
                        slope_standard_error: se,
                        drifts: slope.abs() > DRIFT_Z * se,
                        bags: pts.len(),
                    });
                }
            }
        }
        let consistent =
            testable.then(|| chi2 <= chi2_quantile(1.0 - CONSISTENCY_ALPHA, dof.max(1)));
        // An effect that drifts is not one value for all, whatever the χ² says.
        let drifting = drift.iter().any(|d| d.effect == name && d.drifts);
        let consistent = consistent.map(|c| c && !drifting);
        let shared = consistent == Some(true) || (on.len() == 1 && !joint.is_empty());
        effects.push(JointEffect {
            effect: name.clone(),
            block,
            bags: on.iter().map(|(r, _)| r.name.clone()).collect(),
            on_every_bag: on.len() == diagnosed,
            consistent,
            chi2,
            dof,
            joint_parameters: shared.then(|| joint.clone()),
            joint_interval_95: shared.then(|| joint_iv.clone()),
            per_bag: on
                .iter()
                .map(|(r, k)| PerBag {
                    name: r.name.clone(),
                    parameters: k.parameters.clone(),
                    interval_95: k.interval_95.clone(),
                })
                .collect(),
        });
    }
    Study {
        bags,
        effects,
        drift,
        remaining,
        failed,
    }
}

/// The study as a table, for people.
pub fn text(study: &Study) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "study of {} bags ({} diagnosed, {} failed)",
        study.bags.len() + study.failed.len(),
        study.bags.len(),
        study.failed.len()
    );
    let w = study
        .remaining
        .iter()
        .map(|r| r.name.len())
        .max()
        .unwrap_or(3)
        .max(3);
    let _ = writeln!(
        s,
        "\n{:<w$}  {:<12} {:>9}  effects",
        "bag", "verdict", "remains"
    );
    for r in &study.remaining {
        let _ = writeln!(
            s,
            "{:<w$}  {:<12} {:>8.0}%  {}",
            r.name,
            r.status,
            100.0 * r.remaining_fraction,
            if r.effects.is_empty() {
                "-".to_string()
            } else {
                r.effects.join(", ")
            }
        );
    }
    for e in &study.effects {
        let _ = writeln!(
            s,
            "\n{} ({}): kept on {} of {} bags{}; {}",
            e.effect,
            e.block,
            e.bags.len(),
            study.bags.len(),
            if e.on_every_bag { " (every bag)" } else { "" },
            match e.consistent {
                Some(true) => format!("one value fits all (chi2 {:.1} on {} dof)", e.chi2, e.dof),
                Some(false) => format!(
                    "not one value for all (chi2 {:.1} on {} dof)",
                    e.chi2, e.dof
                ),
                None => "too few intervals to test one value for all".to_string(),
            }
        );
        if let (Some(j), Some(iv)) = (&e.joint_parameters, &e.joint_interval_95) {
            for (k, v) in j {
                if let Some([lo, hi]) = iv.get(k) {
                    let _ = writeln!(s, "  joint {k} = {v:.6e} [{lo:.6e}, {hi:.6e}]");
                }
            }
        }
        for b in &e.per_bag {
            let vals = b
                .parameters
                .iter()
                .map(|(k, v)| match b.interval_95.get(k).copied().flatten() {
                    Some([lo, hi]) => format!("{k} = {v:.6e} [{lo:.6e}, {hi:.6e}]"),
                    None => format!("{k} = {v:.6e}"),
                })
                .collect::<Vec<_>>()
                .join(", ");
            let _ = writeln!(s, "  {:<w$}  {vals}", b.name);
        }
    }
    for d in study.drift.iter().filter(|d| d.drifts) {
        let _ = writeln!(
            s,
            "\ndrift: {}.{} moves with {}: slope {:.4e} ± {:.4e} per unit over {} bags",
            d.effect, d.parameter, d.against, d.slope, d.slope_standard_error, d.bags
        );
    }
    for f in &study.failed {
        let _ = writeln!(s, "\nfailed: {} ({}): {}", f.name, f.path, f.error);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(
        index: usize,
        name: &str,
        meta: &[(&str, &str)],
        kept: &[(&str, f64, f64)],
    ) -> BagResult {
        let effects: Vec<Value> = kept
            .iter()
            .map(|(effect, v, se)| {
                serde_json::json!({
                    "effect": effect,
                    "block": "damper",
                    "parameters": {"size": v},
                    "interval_95": {"size": [v - Z95 * se, v + Z95 * se]},
                })
            })
            .collect();
        BagResult {
            index,
            name: name.into(),
            path: format!("/bags/{name}"),
            meta: meta
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            diagnosis: Some(serde_json::json!({
                "verdict": {"status": "explained", "remaining_fraction": 0.0, "effects": effects},
                "wall_s": 1.0,
            })),
            error: None,
        }
    }

    #[test]
    fn quantiles_match_their_tables() {
        assert!((normal_quantile(0.975) - 1.959_964).abs() < 1e-5);
        assert!((normal_quantile(0.05) + 1.644_854).abs() < 1e-5);
        // χ²(0.95): 3.841 (k = 1), 18.307 (k = 10), 124.342 (k = 100).
        assert!((chi2_quantile(0.95, 1) / 3.841 - 1.0).abs() < 0.03);
        assert!((chi2_quantile(0.95, 10) / 18.307 - 1.0).abs() < 0.005);
        assert!((chi2_quantile(0.95, 100) / 124.342 - 1.0).abs() < 0.001);
    }

    /// Six bags with one value each within its error: consistent, the joint value the
    /// inverse-variance mean with its interval 1/√n as wide; a seventh far off breaks it.
    #[test]
    fn one_value_for_all_is_found_and_a_bag_far_off_breaks_it() {
        let values = [10.1, 9.9, 10.0, 10.2, 9.8, 10.0];
        let mut results: Vec<BagResult> = values
            .iter()
            .enumerate()
            .map(|(i, v)| result(i, &format!("b{i}"), &[], &[("seal_friction", *v, 0.2)]))
            .collect();
        let s = reduce(&results);
        let e = &s.effects[0];
        assert_eq!(e.bags.len(), 6);
        assert!(e.on_every_bag);
        assert_eq!(e.consistent, Some(true), "{e:?}");
        let joint = e.joint_parameters.as_ref().expect("shared")["size"];
        assert!((joint - 10.0).abs() < 1e-9, "{joint}");
        let [lo, hi] = e.joint_interval_95.as_ref().expect("interval")["size"];
        assert!(((hi - lo) / (2.0 * Z95) - 0.2 / 6f64.sqrt()).abs() < 1e-9);
        assert!(s.bags[0]["diagnosis"].get("wall_s").is_none());
        results.push(result(6, "off", &[], &[("seal_friction", 13.0, 0.2)]));
        let s = reduce(&results);
        assert_eq!(s.effects[0].consistent, Some(false));
        assert!(s.effects[0].joint_parameters.is_none());
    }

    /// A size that grows with the kilometres is a drift and not one value; a second
    /// effect on one bag only is listed on that bag.
    #[test]
    fn a_growing_size_is_a_drift() {
        let mut results: Vec<BagResult> = (0..5)
            .map(|i| {
                let km = 1000.0 * i as f64;
                result(
                    i,
                    &format!("day{i}"),
                    &[("km", &km.to_string())],
                    &[("thermal_fade", 100.0 + 0.01 * km, 1.0)],
                )
            })
            .collect();
        results[2] = {
            let mut r = result(
                2,
                "day2",
                &[("km", "2000")],
                &[("thermal_fade", 120.0, 1.0), ("payload", 40.0, 2.0)],
            );
            r.index = 2;
            r
        };
        results.push(BagResult {
            index: 9,
            name: "broken".into(),
            path: "/bags/broken".into(),
            meta: BTreeMap::new(),
            diagnosis: None,
            error: Some("no /car_state".into()),
        });
        let s = reduce(&results);
        let d = s
            .drift
            .iter()
            .find(|d| d.effect == "thermal_fade" && d.against == "km")
            .expect("a drift entry");
        assert!(d.drifts && (d.slope - 0.01).abs() < 1e-6, "{d:?}");
        let fade = s
            .effects
            .iter()
            .find(|e| e.effect == "thermal_fade")
            .expect("fade");
        assert_eq!(fade.consistent, Some(false));
        let payload = s
            .effects
            .iter()
            .find(|e| e.effect == "payload")
            .expect("payload");
        assert_eq!(payload.bags, ["day2"]);
        assert!(!payload.on_every_bag);
        assert_eq!(s.failed.len(), 1);
        assert_eq!(s.failed[0].name, "broken");
        assert_eq!(s.bags.len(), 5);
        assert!(text(&s).contains("drift: thermal_fade.size moves with km"));
    }
}
