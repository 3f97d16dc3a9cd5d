//! Fitting a [`ForceModel`] to training tests: the cost, the global search, the local
//! refinement and the parameters' standard errors.
//!
//! The cost is Σ over training tests of NRMSE² on each test's fit window (after the
//! warm-up), so that every test counts alike whatever its length or force level: the 0 A
//! tests, a fifth of the 1 A forces, weigh as much as those. All currents (or tensions)
//! enter one cost: the current dependence is fitted jointly, not one set per test.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use crate::data::{Excitation, Test};
use crate::error::{IdentError, Result};
use crate::model::{Basis, ForceModel};
use crate::optim::{
    DeConfig, LmConfig, box_qp, differential_evolution, jacobian, levenberg_marquardt, par_map,
};

/// Settings of a fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitConfig {
    /// Seed of the global search; the same seed gives the same parameters.
    pub seed: u64,
    /// Population of the differential evolution (0: 8 per searched parameter, at least 20).
    pub population: usize,
    /// Most generations of the differential evolution.
    pub generations: usize,
    /// Most Levenberg-Marquardt iterations.
    pub lm_iterations: usize,
    /// Threads (the machine has 2 cores).
    pub threads: usize,
    /// Cycles of each sinusoid after its warm-up that enter the cost. The bench tests are
    /// periodic, so a few cycles hold what the rest repeat; the metrics use every cycle.
    pub fit_cycles: f64,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            seed: 1,
            population: 0,
            generations: 40,
            lm_iterations: 30,
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
                .min(2),
            fit_cycles: 2.0,
        }
    }
}

/// The samples of one training test that enter the cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// First sample (after the warm-up).
    pub from: usize,
    /// One past the last sample.
    pub end: usize,
    /// Weight of each squared residual: 1 / Σ F_measured² over the window.
    pub weight: f64,
}

impl Window {
    /// How far a model must be simulated for its smoothed force (see
    /// [`Test::as_measured`]) to be complete up to `end`: half the smoothing window past
    /// it, within the record.
    pub fn smoothed_end(&self, test: &Test) -> usize {
        (self.end + test.force_smoothing_samples / 2 + 1).min(test.len())
    }
}

/// The fit window of `test`: from the end of its warm-up, `fit_cycles` nominal cycles of a
/// sinusoid, or the rest of a record.
pub fn window(test: &Test, fit_cycles: f64) -> Option<Window> {
    let from = test.warmup_samples();
    let n = test.len();
    let end = match test.excitation {
        Excitation::Sinusoid { frequency_hz, .. } => {
            let t_end = test.time_s.get(from)? + fit_cycles / frequency_hz;
            test.time_s.partition_point(|&t| t <= t_end).min(n)
        }
        Excitation::Record => n,
    };
    if end <= from + 2 {
        return None;
    }
    let ss: f64 = test.force_n[from..end].iter().map(|f| f * f).sum();
    (ss > 0.0).then_some(Window {
        from,
        end,
        weight: 1.0 / ss,
    })
}

/// The cost of a model over training tests.
pub struct Objective<'a> {
    model: &'a dyn ForceModel,
    tests: Vec<&'a Test>,
    windows: Vec<Window>,
}

/// Fails, naming the first test `model` cannot be driven from (a test it cannot run would
/// otherwise be scored on a force of NaN).
pub fn check_accepted(model: &dyn ForceModel, tests: &[&Test]) -> Result<()> {
    match tests.iter().find(|t| !model.accepts(t)) {
        None => Ok(()),
        Some(t) => Err(IdentError::Fit(format!(
            "the {} model cannot be driven from test {} ({})",
            model.name(),
            t.name,
            t.conditions()
        ))),
    }
}

impl<'a> Objective<'a> {
    /// The objective over `tests` (each must be accepted by the model and long enough).
    pub fn new(model: &'a dyn ForceModel, tests: &[&'a Test], fit_cycles: f64) -> Result<Self> {
        check_accepted(model, tests)?;
        let mut windows = Vec::new();
        for t in tests {
            windows.push(window(t, fit_cycles).ok_or_else(|| {
                IdentError::Fit(format!("test {} has no samples after its warm-up", t.name))
            })?);
        }
        if tests.is_empty() {
            return Err(IdentError::Fit("no training test".into()));
        }
        Ok(Objective {
            model,
            tests: tests.to_vec(),
            windows,
        })
    }

    /// The fit windows, in test order.
    pub fn windows(&self) -> &[Window] {
        &self.windows
    }

    /// The weighted residuals √w·(F_model − F_measured) over every window, concatenated.
    pub fn residuals(&self, p: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        for (t, w) in self.tests.iter().zip(&self.windows) {
            let f = t.as_measured(&self.model.simulate(p, t, w.smoothed_end(t)));
            let s = w.weight.sqrt();
            out.extend((w.from..w.end).map(|k| s * (f[k] - t.force_n[k])));
        }
        out
    }

    /// Σ NRMSE² over the windows (infinite where the model cannot run).
    pub fn cost(&self, p: &[f64]) -> f64 {
        let c: f64 = self.residuals(p).iter().map(|r| r * r).sum();
        if c.is_nan() { f64::INFINITY } else { c }
    }

    /// For the model's nonlinear parameters in `p`, the best linear ones by bounded least
    /// squares (variable projection); returns the completed vector and its cost, or None
    /// for a model without a separable form.
    pub fn solve_linear(&self, p: &[f64]) -> Option<(Vec<f64>, f64)> {
        let lin: Vec<usize> = self.model.linear_params();
        if lin.is_empty() {
            return None;
        }
        let m = lin.len();
        let mut g = DMatrix::<f64>::zeros(m, m);
        let mut h = DVector::<f64>::zeros(m);
        let mut yy = 0.0;
        for (t, w) in self.tests.iter().zip(&self.windows) {
            let raw = self.model.basis(p, t, w.smoothed_end(t))?;
            let basis = Basis {
                columns: raw.columns.iter().map(|c| t.as_measured(c)).collect(),
                rest: t.as_measured(&raw.rest),
            };
            for k in w.from..w.end {
                let y = t.force_n[k] - basis.rest[k];
                yy += w.weight * y * y;
                for a in 0..m {
                    let pa = basis.columns[a][k] * w.weight;
                    h[a] += pa * y;
                    for b in a..m {
                        g[(a, b)] += pa * basis.columns[b][k];
                    }
                }
            }
        }
        for a in 0..m {
            for b in 0..a {
                g[(a, b)] = g[(b, a)];
            }
        }
        let specs = self.model.params();
        let lo: Vec<f64> = lin.iter().map(|&i| specs[i].lo).collect();
        let hi: Vec<f64> = lin.iter().map(|&i| specs[i].hi).collect();
        let theta = box_qp(&g, &h, &lo, &hi);
        let mut full = p.to_vec();
        for (a, &i) in lin.iter().enumerate() {
            full[i] = theta[a];
        }
        // Cost from the quadratic form: yy − 2hᵀθ + θᵀGθ. A model that cannot run at `p`
        // (a NaN in its basis) costs infinity: NaN.max(0.0) would make it the best.
        let cost = yy - 2.0 * h.dot(&theta) + theta.dot(&(&g * &theta));
        if !cost.is_finite() || theta.iter().any(|t| !t.is_finite()) {
            return Some((full, f64::INFINITY));
        }
        Some((full, cost.max(0.0)))
    }
}

/// A fitted parameter with its standard error.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Value.
    pub value: f64,
    /// Standard error (None when the value sits on a bound, is fixed, or the Jacobian is
    /// singular there).
    pub standard_error: Option<f64>,
    /// Whether it is fixed by its bounds or ended on a bound.
    pub note: Option<String>,
}

/// What a fit produced.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FitResult {
    /// The parameter vector, in the model's order.
    pub params: Vec<f64>,
    /// The fitted parameters with their standard errors.
    pub estimates: Vec<Estimate>,
    /// Derived quantities with propagated standard errors.
    pub derived: Vec<Estimate>,
    /// Σ NRMSE² over the training windows at the optimum.
    pub cost: f64,
    /// The same after the global search (before the refinement).
    pub global_cost: f64,
    /// Cost evaluations of the global search.
    pub global_evaluations: usize,
    /// Generations it ran.
    pub generations: usize,
    /// Levenberg-Marquardt iterations.
    pub refinement_iterations: usize,
    /// Integrated autocorrelation time of the residuals [samples], by which the
    /// residual variance is inflated in the standard errors.
    pub autocorrelation_samples: f64,
    /// Which parameters the global search ran over.
    pub searched: Vec<String>,
    /// Wall time of the fit [s].
    pub wall_s: f64,
}

/// The integrated autocorrelation time 1 + 2·Σρ_k of `r`, summed up to the first lag at
/// which ρ_k ≤ 0 (at most 5000 lags).
pub fn autocorrelation_time(r: &[f64]) -> f64 {
    let n = r.len();
    let c0: f64 = r.iter().map(|x| x * x).sum();
    if n < 4 || c0 <= 0.0 {
        return 1.0;
    }
    let mut tau = 1.0;
    for lag in 1..n.min(5000) {
        let c: f64 = r[..n - lag].iter().zip(&r[lag..]).map(|(a, b)| a * b).sum();
        let rho = c / c0;
        if rho <= 0.0 {
            break;
        }
        tau += 2.0 * rho;
    }
    tau
}

/// Fits `model` to `tests`: differential evolution over the parameters the force is
/// nonlinear in (the linear ones solved at each trial), then Levenberg-Marquardt over all
/// free parameters, then standard errors from the Jacobian at the optimum.
///
/// The standard errors are s·√(τ·diag((JᵀJ)⁻¹)) with s² the residual variance and τ the
/// residuals' integrated autocorrelation time: consecutive samples of these smoothed
/// 1 kHz records are not independent, and τ counts how many of them carry one
/// independent residual. They measure how well the data pin the parameters down within
/// this model, not the model's error.
pub fn fit(model: &dyn ForceModel, tests: &[&Test], cfg: &FitConfig) -> Result<FitResult> {
    let start = Instant::now();
    let objective = Objective::new(model, tests, cfg.fit_cycles)?;
    let specs = model.params();
    let np = specs.len();
    let free: Vec<usize> = (0..np).filter(|&i| !specs[i].is_fixed()).collect();
    let fixed_value: Vec<f64> = specs.iter().map(|s| s.lo).collect();
    let mut probe = fixed_value.clone();
    for &i in &free {
        probe[i] = specs[i].from_unit(0.5);
    }
    let separable = objective.solve_linear(&probe).is_some();
    let linear = model.linear_params();
    let searched: Vec<usize> = if separable {
        free.iter()
            .copied()
            .filter(|i| !linear.contains(i))
            .collect()
    } else {
        free.clone()
    };
    let point = |idx: &[usize], u: &[f64], base: &[f64]| -> Vec<f64> {
        let mut p = base.to_vec();
        for (a, &i) in idx.iter().enumerate() {
            p[i] = specs[i].from_unit(u[a]);
        }
        p
    };
    let global_cost_fn = |u: &[f64]| -> f64 {
        let p = point(&searched, u, &probe);
        if separable {
            objective.solve_linear(&p).map_or(f64::INFINITY, |(_, c)| c)
        } else {
            objective.cost(&p)
        }
    };
    let population = if cfg.population > 0 {
        cfg.population
    } else {
        (8 * searched.len()).max(20)
    };
    let de = differential_evolution(
        searched.len(),
        &global_cost_fn,
        &DeConfig {
            population,
            generations: cfg.generations,
            crossover: 0.9,
            weight: (0.5, 1.0),
            seed: cfg.seed,
            threads: cfg.threads,
            tolerance: 1e-6,
        },
    );
    let mut p_global = point(&searched, &de.best, &probe);
    if separable && let Some((full, _)) = objective.solve_linear(&p_global) {
        p_global = full;
    }
    let global_cost = objective.cost(&p_global);
    refine(
        model,
        &objective,
        p_global,
        global_cost,
        de.evaluations,
        de.generations,
        searched.iter().map(|&i| specs[i].name.clone()).collect(),
        cfg,
        start,
    )
}

/// Fits `model` to `tests` from `start`, a point near the optimum (a nominal fit, with the
/// extra parameters of an effect at any value): a grid over the parameters `grid` (9
/// points for one, 5 per axis for two or more, the rest held at `start`, the linear ones
/// solved at each point when the force is separable), then Levenberg-Marquardt over every
/// free parameter from the grid's best point, and standard errors as [`fit`] gives them.
pub fn fit_from(
    model: &dyn ForceModel,
    tests: &[&Test],
    start_point: &[f64],
    grid: &[usize],
    cfg: &FitConfig,
) -> Result<FitResult> {
    let start = Instant::now();
    let objective = Objective::new(model, tests, cfg.fit_cycles)?;
    let specs = model.params();
    let clamp = |p: &[f64]| -> Vec<f64> {
        p.iter()
            .zip(specs)
            .map(|(v, s)| v.clamp(s.lo.min(s.hi), s.hi.max(s.lo)))
            .collect()
    };
    let base = clamp(start_point);
    let separable = objective.solve_linear(&base).is_some();
    let score = |p: &[f64]| -> (Vec<f64>, f64) {
        if separable && let Some((full, c)) = objective.solve_linear(p) {
            return (full, c);
        }
        let c = objective.cost(p);
        (p.to_vec(), if c.is_finite() { c } else { f64::INFINITY })
    };
    let per = if grid.len() <= 1 { 9 } else { 5 };
    let mut points: Vec<Vec<f64>> = vec![base.clone()];
    for &g in grid {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..per).map(move |j| {
                    let mut q = p.clone();
                    q[g] = specs[g].from_unit(j as f64 / (per - 1) as f64);
                    q
                })
            })
            .collect();
    }
    let scored: Vec<(Vec<f64>, f64)> = par_map(&points, cfg.threads, |p| score(p));
    // A second start for the refinement of a non-separable fit: the best grid point inside
    // the searched ranges when the best lies on an edge of one (an effect's edge is often
    // its vanishing limit, where the cost is flat and a refinement cannot leave it), else
    // the second best.
    let inside = |p: &[f64]| {
        grid.iter().all(|&g| {
            let u = specs[g].to_unit(p[g]);
            u > 1e-9 && u < 1.0 - 1e-9
        })
    };
    let mut ranked: Vec<&(Vec<f64>, f64)> = scored.iter().filter(|(_, c)| c.is_finite()).collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    let second_start: Option<Vec<f64>> = match ranked.first() {
        Some((p, _)) if !grid.is_empty() => {
            if inside(p) {
                ranked.get(1).map(|(q, _)| q.clone())
            } else {
                ranked
                    .iter()
                    .find(|(q, _)| inside(q))
                    .map(|(q, _)| q.clone())
            }
        }
        _ => None,
    };
    let (mut best, mut best_cost) = scored
        .into_iter()
        .chain(std::iter::once(score(&base)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((base.clone(), f64::INFINITY));
    let mut evaluations = points.len() + 1;
    if separable {
        // Variable projection: Levenberg-Marquardt over the nonlinear parameters only, the
        // linear ones solved at each point; far fewer dimensions than the full refinement,
        // which then only polishes and gives the standard errors.
        let linear = model.linear_params();
        let nonlinear: Vec<usize> = (0..specs.len())
            .filter(|i| !specs[*i].is_fixed() && !linear.contains(i))
            .collect();
        let at = |u: &[f64]| -> Vec<f64> {
            let mut p = best.clone();
            for (a, &i) in nonlinear.iter().enumerate() {
                p[i] = specs[i].from_unit(u[a]);
            }
            objective.solve_linear(&p).map_or(p, |(full, _)| full)
        };
        let residual_fn = |u: &[f64]| objective.residuals(&at(u));
        let u0: Vec<f64> = nonlinear
            .iter()
            .map(|&i| specs[i].to_unit(best[i]))
            .collect();
        let lm = levenberg_marquardt(
            &u0,
            &residual_fn,
            &LmConfig {
                max_iterations: cfg.lm_iterations,
                step: 1e-5,
                threads: cfg.threads,
                tolerance: 1e-10,
            },
        );
        evaluations += lm.evaluations;
        if lm.cost < best_cost {
            best = at(&lm.u);
            best_cost = lm.cost;
        }
    }
    let polish = FitConfig {
        lm_iterations: if separable { 3 } else { cfg.lm_iterations },
        ..*cfg
    };
    let searched: Vec<String> = grid.iter().map(|&i| specs[i].name.clone()).collect();
    let first = refine(
        model,
        &objective,
        best,
        best_cost,
        evaluations,
        0,
        searched.clone(),
        &polish,
        start,
    )?;
    match second_start.filter(|_| !separable) {
        None => Ok(first),
        Some(p) => {
            let c = objective.cost(&p);
            let second = refine(model, &objective, p, c, 0, 0, searched, &polish, start)?;
            Ok(if second.cost < first.cost {
                second
            } else {
                first
            })
        }
    }
}

/// The refinement and the standard errors from `p_global`, a point found by a search.
#[allow(clippy::too_many_arguments)]
fn refine(
    model: &dyn ForceModel,
    objective: &Objective<'_>,
    p_global: Vec<f64>,
    global_cost: f64,
    global_evaluations: usize,
    generations: usize,
    searched: Vec<String>,
    cfg: &FitConfig,
    start: Instant,
) -> Result<FitResult> {
    let specs = model.params();
    let np = specs.len();
    let free: Vec<usize> = (0..np).filter(|&i| !specs[i].is_fixed()).collect();
    let fixed_value: Vec<f64> = specs.iter().map(|s| s.lo).collect();
    let point = |idx: &[usize], u: &[f64], base: &[f64]| -> Vec<f64> {
        let mut p = base.to_vec();
        for (a, &i) in idx.iter().enumerate() {
            p[i] = specs[i].from_unit(u[a]);
        }
        p
    };

    // The refinement over every free parameter at once, in unit coordinates.
    let u0: Vec<f64> = free
        .iter()
        .map(|&i| specs[i].to_unit(p_global[i]))
        .collect();
    let residual_fn = |u: &[f64]| objective.residuals(&point(&free, u, &fixed_value));
    let lm_cfg = LmConfig {
        max_iterations: cfg.lm_iterations,
        step: 1e-5,
        threads: cfg.threads,
        tolerance: 1e-10,
    };
    let lm = levenberg_marquardt(&u0, &residual_fn, &lm_cfg);
    let (u_best, p_best) = if lm.cost <= global_cost {
        (lm.u.clone(), point(&free, &lm.u, &fixed_value))
    } else {
        (u0.clone(), p_global.clone())
    };
    let r = residual_fn(&u_best);
    let cost: f64 = r.iter().map(|x| x * x).sum();

    // Standard errors from the Jacobian in physical units, over the parameters inside
    // their bounds.
    let mut tau_num = 0.0;
    let mut offset = 0;
    for w in objective.windows() {
        let len = w.end - w.from;
        tau_num += autocorrelation_time(&r[offset..offset + len]) * len as f64;
        offset += len;
    }
    let tau = tau_num / r.len().max(1) as f64;
    let inside: Vec<usize> = (0..free.len())
        .filter(|&a| u_best[a] > 1e-9 && u_best[a] < 1.0 - 1e-9)
        .collect();
    let jac = jacobian(&u_best, &r, &residual_fn, lm_cfg.step, cfg.threads);
    let k = inside.len();
    let mut jtj = DMatrix::<f64>::zeros(k, k);
    for (a, &ia) in inside.iter().enumerate() {
        let sa = specs[free[ia]].unit_per_value(p_best[free[ia]]);
        for (b, &ib) in inside.iter().enumerate().skip(a) {
            let sb = specs[free[ib]].unit_per_value(p_best[free[ib]]);
            let s: f64 = jac[ia]
                .iter()
                .zip(&jac[ib])
                .map(|(x, y)| x * y)
                .sum::<f64>()
                * sa
                * sb;
            jtj[(a, b)] = s;
            jtj[(b, a)] = s;
        }
    }
    let dof = (r.len() as f64 - k as f64).max(1.0);
    let s2 = cost / dof;
    let covariance = jtj.clone().try_inverse().map(|inv| inv * (s2 * tau));
    let mut se: Vec<Option<f64>> = vec![None; np];
    if let Some(c) = &covariance {
        for (a, &ia) in inside.iter().enumerate() {
            let v = c[(a, a)];
            if v.is_finite() && v >= 0.0 {
                se[free[ia]] = Some(v.sqrt());
            }
        }
    }
    let estimates: Vec<Estimate> = specs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let note = if s.is_fixed() {
                Some("fixed".to_string())
            } else if free
                .iter()
                .position(|&f| f == i)
                .is_some_and(|a| !inside.contains(&a))
            {
                Some("on a bound".to_string())
            } else {
                None
            };
            Estimate {
                name: s.name.clone(),
                unit: s.unit.clone(),
                value: p_best[i],
                standard_error: se[i],
                note,
            }
        })
        .collect();

    // Derived quantities: the delta method with central differences in the parameters.
    let base = model.derived(&p_best);
    let grads: Vec<Vec<f64>> = inside
        .iter()
        .map(|&a| {
            let i = free[a];
            let h = 1e-6 * p_best[i].abs().max(1e-6 * (specs[i].hi - specs[i].lo));
            let (mut up, mut dn) = (p_best.clone(), p_best.clone());
            up[i] += h;
            dn[i] -= h;
            let (du, dd) = (model.derived(&up), model.derived(&dn));
            du.iter()
                .zip(&dd)
                .map(|(a, b)| (a.2 - b.2) / (2.0 * h))
                .collect()
        })
        .collect();
    // A derived quantity that moves with a parameter held on a bound, or fixed by its
    // bounds, gets that said and no standard error: its uncertainty is not the data's.
    let held: Vec<usize> = (0..np)
        .filter(|&i| !inside.iter().any(|&a| free[a] == i))
        .collect();
    let held_dependence: Vec<Vec<&str>> = base
        .iter()
        .enumerate()
        .map(|(q, (_, _, value))| {
            held.iter()
                .filter(|&&i| {
                    let span = (specs[i].hi - specs[i].lo)
                        .abs()
                        .max(p_best[i].abs())
                        .max(1e-9);
                    let h = 1e-6 * span;
                    let mut moved = p_best.clone();
                    moved[i] = if p_best[i] + h <= specs[i].hi || specs[i].is_fixed() {
                        p_best[i] + h
                    } else {
                        p_best[i] - h
                    };
                    let d = model.derived(&moved)[q].2 - value;
                    d.abs() > 1e-9 * value.abs().max(1e-12)
                })
                .map(|&i| specs[i].name.as_str())
                .collect()
        })
        .collect();
    let derived = base
        .iter()
        .enumerate()
        .map(|(q, (name, unit, value))| {
            if !held_dependence[q].is_empty() {
                let what: Vec<String> = held_dependence[q]
                    .iter()
                    .map(|n| {
                        let i = specs.iter().position(|s| s.name == *n).unwrap_or(0);
                        if specs[i].is_fixed() {
                            format!("{n} (fixed)")
                        } else {
                            format!("{n} (on a bound)")
                        }
                    })
                    .collect();
                return Estimate {
                    name: name.clone(),
                    unit: unit.clone(),
                    value: *value,
                    standard_error: None,
                    note: Some(format!("fixed by the constraint on {}", what.join(", "))),
                };
            }
            let standard_error = covariance.as_ref().map(|c| {
                let mut v = 0.0;
                for a in 0..k {
                    for b in 0..k {
                        v += grads[a][q] * c[(a, b)] * grads[b][q];
                    }
                }
                v.max(0.0).sqrt()
            });
            Estimate {
                name: name.clone(),
                unit: unit.clone(),
                value: *value,
                standard_error,
                note: None,
            }
        })
        .collect();
    Ok(FitResult {
        params: p_best,
        estimates,
        derived,
        cost,
        global_cost,
        global_evaluations,
        generations,
        refinement_iterations: lm.iterations,
        autocorrelation_samples: tau,
        searched,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Simulates `model` with `p` over every test in parallel (full length).
pub fn simulate_all(
    model: &dyn ForceModel,
    p: &[f64],
    tests: &[&Test],
    threads: usize,
) -> Vec<Vec<f64>> {
    par_map(tests, threads, |t| {
        t.as_measured(&model.simulate(p, t, t.len()))
    })
}
