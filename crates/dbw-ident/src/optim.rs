//! The optimisers, on the unit cube [0, 1]^D of a model's free parameters: differential
//! evolution (the global search, seeded), Levenberg-Marquardt with a finite-difference
//! Jacobian (the local refinement), and a box-constrained quadratic program for the
//! parameters a model is linear in. Beside them, for costs that are a whole simulation each
//! (Table 2's cells): golden-section search on one variable and a bounded Nelder-Mead on
//! a few.

use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;

/// Maps `f` over `items` on up to `threads` threads, keeping the order (so that results
/// do not depend on the thread count).
pub fn par_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let threads = threads.max(1).min(items.len().max(1));
    if threads == 1 {
        return items.iter().map(&f).collect();
    }
    let chunk = items.len().div_ceil(threads);
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|part| {
                let f = &f;
                s.spawn(move || part.iter().map(f).collect::<Vec<R>>())
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| match h.join() {
                Ok(v) => v,
                Err(panic) => std::panic::resume_unwind(panic),
            })
            .collect()
    })
}

/// Settings of the differential evolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeConfig {
    /// Population size.
    pub population: usize,
    /// Most generations.
    pub generations: usize,
    /// Crossover probability CR.
    pub crossover: f64,
    /// The differential weight F is drawn per generation from [lo, hi) ("dither").
    pub weight: (f64, f64),
    /// Seed of the ChaCha20 generator.
    pub seed: u64,
    /// Threads evaluating a generation.
    pub threads: usize,
    /// Stop when the population's costs agree to this fraction of the best.
    pub tolerance: f64,
}

/// What the differential evolution found.
#[derive(Debug, Clone, PartialEq)]
pub struct DeResult {
    /// The best point (unit coordinates).
    pub best: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// Cost evaluations.
    pub evaluations: usize,
    /// Generations run.
    pub generations: usize,
}

/// DE/rand/1/bin over [0, 1]^dim minimising `cost` (non-finite costs count as +∞).
pub fn differential_evolution(
    dim: usize,
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
    cfg: &DeConfig,
) -> DeResult {
    let safe = |u: &Vec<f64>| {
        let c = cost(u);
        if c.is_finite() { c } else { f64::INFINITY }
    };
    let mut rng = ChaCha20Rng::seed_from_u64(cfg.seed);
    let np = cfg.population.max(4);
    if dim == 0 {
        let c = safe(&Vec::new());
        return DeResult {
            best: Vec::new(),
            cost: c,
            evaluations: 1,
            generations: 0,
        };
    }
    let mut pop: Vec<Vec<f64>> = (0..np)
        .map(|_| (0..dim).map(|_| rng.random::<f64>()).collect())
        .collect();
    let mut costs = par_map(&pop, cfg.threads, safe);
    let mut evaluations = np;
    let mut generations = 0;
    for _ in 0..cfg.generations {
        generations += 1;
        let f = cfg.weight.0 + (cfg.weight.1 - cfg.weight.0) * rng.random::<f64>();
        // All random draws happen here, in order, before the parallel evaluation.
        let trials: Vec<Vec<f64>> = (0..np)
            .map(|i| {
                let mut pick = || loop {
                    let r = (rng.random::<f64>() * np as f64) as usize % np;
                    if r != i {
                        return r;
                    }
                };
                let r1 = pick();
                let (mut r2, mut r3) = (pick(), pick());
                while r2 == r1 {
                    r2 = pick();
                }
                while r3 == r1 || r3 == r2 {
                    r3 = pick();
                }
                let jrand = (rng.random::<f64>() * dim as f64) as usize % dim;
                (0..dim)
                    .map(|j| {
                        let cross = rng.random::<f64>() < cfg.crossover || j == jrand;
                        if !cross {
                            return pop[i][j];
                        }
                        let m = pop[r1][j] + f * (pop[r2][j] - pop[r3][j]);
                        // Out of the box: halfway between the parent and the bound it
                        // crossed, which keeps the population's spread near the edges.
                        if m < 0.0 {
                            0.5 * pop[i][j]
                        } else if m > 1.0 {
                            0.5 * (pop[i][j] + 1.0)
                        } else {
                            m
                        }
                    })
                    .collect()
            })
            .collect();
        let trial_costs = par_map(&trials, cfg.threads, safe);
        evaluations += np;
        for (i, (trial, c)) in trials.into_iter().zip(trial_costs).enumerate() {
            if c <= costs[i] {
                pop[i] = trial;
                costs[i] = c;
            }
        }
        let (lo, hi) = costs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| {
                (a.min(c), b.max(c))
            });
        if hi.is_finite() && hi - lo <= cfg.tolerance * lo.abs().max(1e-300) {
            break;
        }
    }
    let best = (0..np)
        .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
        .unwrap_or(0);
    DeResult {
        best: pop[best].clone(),
        cost: costs[best],
        evaluations,
        generations,
    }
}

/// Settings of the Levenberg-Marquardt refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmConfig {
    /// Most iterations (Jacobian evaluations).
    pub max_iterations: usize,
    /// Finite-difference step in unit coordinates.
    pub step: f64,
    /// Threads evaluating the Jacobian's columns.
    pub threads: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub tolerance: f64,
}

/// What the refinement found.
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult {
    /// The point (unit coordinates).
    pub u: Vec<f64>,
    /// Its cost Σ r².
    pub cost: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
}

/// The forward-difference Jacobian of `residuals` at `u` in unit coordinates (backward at
/// the upper bound), as columns.
pub fn jacobian(
    u: &[f64],
    r0: &[f64],
    residuals: &(dyn Fn(&[f64]) -> Vec<f64> + Sync),
    step: f64,
    threads: usize,
) -> Vec<Vec<f64>> {
    let dims: Vec<usize> = (0..u.len()).collect();
    par_map(&dims, threads, |&j| {
        let mut w = u.to_vec();
        let h = if u[j] + step <= 1.0 { step } else { -step };
        w[j] += h;
        let r = residuals(&w);
        r.iter().zip(r0).map(|(a, b)| (a - b) / h).collect()
    })
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

/// Minimises Σ r(u)² over [0, 1]^D from `u0` by Levenberg-Marquardt, the steps clipped to
/// the box.
pub fn levenberg_marquardt(
    u0: &[f64],
    residuals: &(dyn Fn(&[f64]) -> Vec<f64> + Sync),
    cfg: &LmConfig,
) -> LmResult {
    let d = u0.len();
    let mut u = u0.to_vec();
    let mut r = residuals(&u);
    let mut cost = sum_sq(&r);
    let mut evaluations = 1;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    if d == 0 {
        return LmResult {
            u,
            cost,
            iterations,
            evaluations,
        };
    }
    'outer: while iterations < cfg.max_iterations {
        iterations += 1;
        let jac = jacobian(&u, &r, residuals, cfg.step, cfg.threads);
        evaluations += d;
        let mut jtj = DMatrix::<f64>::zeros(d, d);
        let mut jtr = DVector::<f64>::zeros(d);
        for a in 0..d {
            for b in a..d {
                let s: f64 = jac[a].iter().zip(&jac[b]).map(|(x, y)| x * y).sum();
                jtj[(a, b)] = s;
                jtj[(b, a)] = s;
            }
            jtr[a] = jac[a].iter().zip(&r).map(|(x, y)| x * y).sum();
        }
        // Try damped steps until one lowers the cost.
        loop {
            let mut m = jtj.clone();
            for a in 0..d {
                m[(a, a)] += lambda * jtj[(a, a)].max(1e-12);
            }
            let Some(delta) = m.clone().cholesky().map(|c| c.solve(&(-&jtr))) else {
                lambda *= 10.0;
                if lambda > 1e12 {
                    break 'outer;
                }
                continue;
            };
            let trial: Vec<f64> = (0..d).map(|a| (u[a] + delta[a]).clamp(0.0, 1.0)).collect();
            let rt = residuals(&trial);
            evaluations += 1;
            let ct = sum_sq(&rt);
            if ct.is_finite() && ct < cost {
                let gain = (cost - ct) / cost.max(1e-300);
                u = trial;
                r = rt;
                cost = ct;
                lambda = (lambda / 3.0).max(1e-9);
                if gain < cfg.tolerance {
                    break 'outer;
                }
                break;
            }
            lambda *= 4.0;
            if lambda > 1e12 {
                break 'outer;
            }
        }
    }
    LmResult {
        u,
        cost,
        iterations,
        evaluations,
    }
}

/// Minimises ½θᵀGθ − hᵀθ over lo ≤ θ ≤ hi (a primal active-set method; `lo == hi` fixes a
/// component). G must be symmetric positive semi-definite; a tiny ridge keeps a singular
/// free block solvable.
pub fn box_qp(g: &DMatrix<f64>, h: &DVector<f64>, lo: &[f64], hi: &[f64]) -> DVector<f64> {
    let m = h.len();
    // Jacobi scaling: the columns of eq 1 differ by orders of magnitude (z ~ 1, x ~ 1e-2).
    let scale: Vec<f64> = (0..m)
        .map(|j| {
            let d = g[(j, j)];
            if d > 0.0 { 1.0 / d.sqrt() } else { 1.0 }
        })
        .collect();
    let gs = DMatrix::from_fn(m, m, |a, b| g[(a, b)] * scale[a] * scale[b]);
    let hs = DVector::from_fn(m, |a, _| h[a] * scale[a]);
    let los: Vec<f64> = (0..m).map(|j| lo[j] / scale[j]).collect();
    let his: Vec<f64> = (0..m).map(|j| hi[j] / scale[j]).collect();
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        Free,
        Lo,
        Hi,
    }
    let mut state: Vec<State> = (0..m)
        .map(|j| {
            if lo[j] == hi[j] {
                State::Lo
            } else {
                State::Free
            }
        })
        .collect();
    let fixed: Vec<bool> = (0..m).map(|j| lo[j] == hi[j]).collect();
    let mut x: Vec<f64> = (0..m).map(|j| 0.0f64.clamp(los[j], his[j])).collect();
    for _ in 0..(10 * m + 10) {
        let free: Vec<usize> = (0..m).filter(|&j| state[j] == State::Free).collect();
        for j in 0..m {
            match state[j] {
                State::Lo => x[j] = los[j],
                State::Hi => x[j] = his[j],
                State::Free => {}
            }
        }
        let sol: Vec<f64> = if free.is_empty() {
            Vec::new()
        } else {
            let k = free.len();
            let mut a = DMatrix::<f64>::zeros(k, k);
            let mut b = DVector::<f64>::zeros(k);
            for (p, &i) in free.iter().enumerate() {
                b[p] = hs[i];
                for j in 0..m {
                    if state[j] != State::Free {
                        b[p] -= gs[(i, j)] * x[j];
                    }
                }
                for (q, &j) in free.iter().enumerate() {
                    a[(p, q)] = gs[(i, j)];
                }
                a[(p, p)] += 1e-12;
            }
            match a.clone().cholesky() {
                Some(c) => c.solve(&b).iter().copied().collect(),
                None => a
                    .lu()
                    .solve(&b)
                    .map(|s| s.iter().copied().collect())
                    .unwrap_or_else(|| free.iter().map(|&i| x[i]).collect()),
            }
        };
        // Step from the feasible x towards the free solution, stopping at the first bound.
        let mut alpha: f64 = 1.0;
        let mut blocking = None;
        for (p, &i) in free.iter().enumerate() {
            let (xi, si) = (x[i], sol[p]);
            if si < los[i] && si < xi {
                let a = (los[i] - xi) / (si - xi);
                if a < alpha {
                    alpha = a;
                    blocking = Some((i, State::Lo));
                }
            } else if si > his[i] && si > xi {
                let a = (his[i] - xi) / (si - xi);
                if a < alpha {
                    alpha = a;
                    blocking = Some((i, State::Hi));
                }
            }
        }
        for (p, &i) in free.iter().enumerate() {
            x[i] += alpha.max(0.0) * (sol[p] - x[i]);
        }
        if let Some((i, s)) = blocking {
            state[i] = s;
            continue;
        }
        // At the free optimum: release the bound with the most negative multiplier.
        let grad: Vec<f64> = (0..m)
            .map(|i| (0..m).map(|j| gs[(i, j)] * x[j]).sum::<f64>() - hs[i])
            .collect();
        let mut release = None;
        let mut worst = 1e-12;
        for j in 0..m {
            if fixed[j] {
                continue;
            }
            let v = match state[j] {
                State::Lo => -grad[j],
                State::Hi => grad[j],
                State::Free => 0.0,
            };
            if v > worst {
                worst = v;
                release = Some(j);
            }
        }
        match release {
            Some(j) => state[j] = State::Free,
            None => break,
        }
    }
    DVector::from_fn(m, |j, _| (x[j] * scale[j]).clamp(lo[j], hi[j]))
}

/// Golden-section search of a unimodal cost on [a, b] for `iterations` steps (each shrinks
/// the bracket by the golden ratio); returns the better of the two last interior points and
/// its cost.
pub fn golden_section(
    mut f: impl FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    iterations: u32,
) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iterations {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    if fc < fd { (c, fc) } else { (d, fd) }
}

/// Nelder-Mead from `start` with initial step `step` along each axis, every point clamped
/// into `bounds` (lower, upper per coordinate), for `iterations` steps; returns the best
/// vertex and its cost.
pub fn nelder_mead(
    mut f: impl FnMut(&[f64]) -> f64,
    start: &[f64],
    step: f64,
    bounds: &[(f64, f64)],
    iterations: u32,
) -> (Vec<f64>, f64) {
    let clamp = |x: Vec<f64>| -> Vec<f64> {
        x.iter()
            .zip(bounds)
            .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
            .collect()
    };
    let n = start.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((start.to_vec(), f(start)));
    for i in 0..n {
        let mut x = start.to_vec();
        x[i] += step;
        let x = clamp(x);
        let fx = f(&x);
        simplex.push((x, fx));
    }
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let worst = simplex[n].clone();
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|(x, _)| x[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            clamp(
                centroid
                    .iter()
                    .zip(&worst.0)
                    .map(|(c, w)| c + t * (c - w))
                    .collect(),
            )
        };
        let reflected = along(1.0);
        let fr = f(&reflected);
        if fr < simplex[0].1 {
            let expanded = along(2.0);
            let fe = f(&expanded);
            simplex[n] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (reflected, fr);
        } else {
            let contracted = along(-0.5);
            let fc = f(&contracted);
            if fc < worst.1 {
                simplex[n] = (contracted, fc);
            } else {
                let best = simplex[0].0.clone();
                for s in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> =
                        s.0.iter()
                            .zip(&best)
                            .map(|(v, b)| b + 0.5 * (v - b))
                            .collect();
                    let fx = f(&x);
                    *s = (x, fx);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex.swap_remove(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_section_finds_a_parabola_minimum() {
        let (x, f) = golden_section(|x| (x - 1.3).powi(2) + 2.0, -5.0, 5.0, 40);
        assert!((x - 1.3).abs() < 1e-6 && (f - 2.0).abs() < 1e-10);
    }

    #[test]
    fn nelder_mead_finds_a_bowl_minimum_inside_bounds() {
        let (x, f) = nelder_mead(
            |u| (u[0] - 0.4).powi(2) + 3.0 * (u[1] + 0.2).powi(2),
            &[1.5, 1.0],
            0.5,
            &[(-2.0, 2.0), (-2.0, 2.0)],
            200,
        );
        assert!(
            (x[0] - 0.4).abs() < 1e-3 && (x[1] + 0.2).abs() < 1e-3,
            "{x:?} {f}"
        );
        // A minimum outside the box ends on its edge.
        let (x, _) = nelder_mead(
            |u| (u[0] - 9.0).powi(2) + u[1].powi(2),
            &[0.0, 0.5],
            0.5,
            &[(-2.0, 2.0), (-2.0, 2.0)],
            200,
        );
        assert!((x[0] - 2.0).abs() < 1e-6, "{x:?}");
    }

    #[test]
    fn de_finds_the_minimum_of_a_shifted_bowl_and_repeats_itself() {
        let cost = |u: &[f64]| (u[0] - 0.3).powi(2) + 10.0 * (u[1] - 0.8).powi(2);
        let cfg = DeConfig {
            population: 20,
            generations: 200,
            crossover: 0.9,
            weight: (0.5, 1.0),
            seed: 7,
            threads: 2,
            tolerance: 1e-12,
        };
        let a = differential_evolution(2, &cost, &cfg);
        let b = differential_evolution(2, &cost, &DeConfig { threads: 1, ..cfg });
        assert!(
            (a.best[0] - 0.3).abs() < 1e-3 && (a.best[1] - 0.8).abs() < 1e-3,
            "{:?}",
            a.best
        );
        assert_eq!(a.best, b.best, "the thread count changed the result");
    }

    #[test]
    fn lm_solves_a_nonlinear_fit() {
        // r_k = u0·exp(−3·u1·t_k) − y_k with y from u = (0.6, 0.4).
        let t: Vec<f64> = (0..50).map(|k| k as f64 / 49.0).collect();
        let y: Vec<f64> = t.iter().map(|t| 0.6 * (-1.2 * t).exp()).collect();
        let res = |u: &[f64]| -> Vec<f64> {
            t.iter()
                .zip(&y)
                .map(|(t, y)| u[0] * (-3.0 * u[1] * t).exp() - y)
                .collect()
        };
        let out = levenberg_marquardt(
            &[0.2, 0.9],
            &res,
            &LmConfig {
                max_iterations: 100,
                step: 1e-7,
                threads: 1,
                tolerance: 1e-15,
            },
        );
        assert!(
            (out.u[0] - 0.6).abs() < 1e-5 && (out.u[1] - 0.4).abs() < 1e-5,
            "{:?}",
            out.u
        );
    }

    #[test]
    fn box_qp_matches_the_unconstrained_solution_inside_and_clips_at_a_bound() {
        let g = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let target = DVector::from_vec(vec![1.0, -2.0]);
        let h = &g * &target;
        let inside = box_qp(&g, &h, &[-10.0, -10.0], &[10.0, 10.0]);
        assert!((inside[0] - 1.0).abs() < 1e-9 && (inside[1] + 2.0).abs() < 1e-9);
        // With θ1 ≥ 0 the optimum has θ1 = 0 and θ0 = h0/G00 = (2 − 1)/2 = 0.5.
        let clipped = box_qp(&g, &h, &[-10.0, 0.0], &[10.0, 10.0]);
        assert!(clipped[1].abs() < 1e-12, "{clipped:?}");
        assert!((clipped[0] - 0.5).abs() < 1e-9, "{clipped:?}");
    }
}
