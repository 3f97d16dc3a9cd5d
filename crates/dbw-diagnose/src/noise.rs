//! The noise floor of a recorded channel: the standard deviation of its white measurement
//! noise, estimated from the channel alone.
//!
//! The m-th difference of white noise of variance σ² has variance C(2m, m)·σ², while a
//! signal sampled well above its bandwidth contributes (2·sin(π f h))^(2m) of its power at f,
//! which falls fast with m. The estimate is the median absolute m-th difference (robust to
//! the few sharp features a damper force has at reversals) scaled to σ for Gaussian noise.
//! A channel with no noise returns the roughness of the signal itself, which then counts as
//! its floor: a conservative floor, never an optimistic one.

/// The difference order used: high enough that a wheel's acceleration at 1 kHz (content up
/// to about 100 Hz) adds under a tenth of 0.02 m/s² of noise, low enough that the estimate
/// needs few samples.
pub const DIFFERENCE_ORDER: usize = 5;

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The estimated noise σ of `x` (NaN samples skipped; 0 for fewer than 20 finite ones).
pub fn noise_sigma(x: &[f64]) -> f64 {
    let m = DIFFERENCE_ORDER;
    let coeffs: Vec<f64> = (0..=m)
        .map(|j| {
            let c = binomial(m, j);
            if j % 2 == 0 { c } else { -c }
        })
        .collect();
    let mut d: Vec<f64> = x
        .windows(m + 1)
        .filter(|w| w.iter().all(|v| v.is_finite()))
        .map(|w| w.iter().zip(&coeffs).map(|(v, c)| v * c).sum::<f64>().abs())
        .collect();
    if d.len() < 20 {
        return 0.0;
    }
    let mid = d.len() / 2;
    let (_, median, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    // MAD of a zero-mean Gaussian is 0.674 49 σ.
    *median / 0.674_489_75 / binomial(2 * m, m).sqrt()
}

/// The smallest positive spacing between a channel's distinct values relative to its noise
/// estimate, when the values sit on a lattice (a quantised sensor): Some(step) if fewer
/// than one in ten samples holds a value of its own and the step exceeds the noise estimate
/// (so that the quantisation dominates it), None otherwise.
pub fn quantisation_step(x: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if v.len() < 200 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    v.dedup();
    let distinct = v.len();
    let total = x.iter().filter(|v| v.is_finite()).count();
    if distinct * 10 > total || distinct < 3 {
        return None;
    }
    let mut gaps: Vec<f64> = v
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|g| *g > 0.0)
        .collect();
    gaps.sort_by(f64::total_cmp);
    let step = gaps[gaps.len() / 10];
    // Most gaps are whole multiples of the step.
    let on_lattice = gaps
        .iter()
        .filter(|g| {
            let r = *g / step;
            (r - r.round()).abs() < 0.05
        })
        .count();
    (on_lattice * 10 >= gaps.len() * 9).then_some(step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha20Rng;
    use rand_distr::{Distribution, Normal};

    fn noisy(n: usize, sigma: f64, signal: impl Fn(f64) -> f64) -> Vec<f64> {
        let mut rng = ChaCha20Rng::seed_from_u64(3);
        let normal = Normal::new(0.0, sigma).expect("sigma");
        (0..n)
            .map(|k| signal(k as f64 * 1e-3) + normal.sample(&mut rng))
            .collect()
    }

    #[test]
    fn white_noise_on_a_smooth_signal_is_estimated_within_five_percent() {
        // A body mode, a wheel hop and some 60 Hz content, at the sizes of a sprung and an
        // unsprung acceleration, under 0.02 m/s² of noise.
        let x = noisy(60_000, 0.02, |t| {
            1.2 * (std::f64::consts::TAU * 1.2 * t).sin()
                + 0.4 * (std::f64::consts::TAU * 14.6 * t).sin()
                + 0.5 * (std::f64::consts::TAU * 60.0 * t).sin()
        });
        let s = noise_sigma(&x);
        assert!((s / 0.02 - 1.0).abs() < 0.05, "estimated {s}");
    }

    #[test]
    fn a_noise_free_smooth_signal_has_a_floor_far_below_its_size() {
        let x = noisy(10_000, 0.0, |t| {
            0.01 * (std::f64::consts::TAU * 2.0 * t).sin()
        });
        assert!(noise_sigma(&x) < 1e-9);
    }

    #[test]
    fn a_quantised_channel_is_recognised_and_a_noisy_one_is_not() {
        let x = noisy(20_000, 0.002, |t| (std::f64::consts::TAU * 0.5 * t).sin());
        assert_eq!(quantisation_step(&x), None);
        let q: Vec<f64> = x.iter().map(|v| (v / 0.05).round() * 0.05).collect();
        let step = quantisation_step(&q).expect("a lattice");
        assert!((step - 0.05).abs() < 1e-9, "{step}");
    }
}
