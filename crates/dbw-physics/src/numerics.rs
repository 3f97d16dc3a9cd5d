//! Fixed-step integration.

/// One classical fourth-order Runge-Kutta step of ẏ = f(τ, y) from τ = `t0` over `h`.
#[inline(always)]
pub fn rk4_step<const N: usize>(
    y: &[f64; N],
    t0: f64,
    h: f64,
    mut f: impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let k1 = f(t0, y);
    let y2 = axpy(y, 0.5 * h, &k1);
    let k2 = f(t0 + 0.5 * h, &y2);
    let y3 = axpy(y, 0.5 * h, &k2);
    let k3 = f(t0 + 0.5 * h, &y3);
    let y4 = axpy(y, h, &k3);
    let k4 = f(t0 + h, &y4);
    let mut out = *y;
    for i in 0..N {
        out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

#[inline(always)]
fn axpy<const N: usize>(y: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        out[i] += a * k[i];
    }
    out
}

/// sign(v) with sign(0) = 0 (`f64::signum` gives 1 at +0): no force at rest, as eq 10 and
/// the Bingham and Coulomb models need.
#[inline]
pub fn sign_or_zero(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_fourth_order_on_exponential_decay() {
        // ẏ = −y, y(0) = 1: y(1) = e^−1. Halving h divides the error by about 16.
        let solve = |n: usize| {
            let h = 1.0 / n as f64;
            let mut y = [1.0];
            for i in 0..n {
                y = rk4_step(&y, i as f64 * h, h, |_, y| [-y[0]]);
            }
            (y[0] - (-1.0f64).exp()).abs()
        };
        let ratio = solve(10) / solve(20);
        assert!((ratio - 16.0).abs() < 1.0, "error ratio {ratio}");
    }

    #[test]
    fn rk4_integrates_a_cubic_in_time_exactly() {
        // ẏ = 3τ², y(0) = 0: y(2) = 8; RK4 is exact for polynomials of degree ≤ 3 in τ.
        let y = rk4_step(&[0.0], 0.0, 2.0, |t, _| [3.0 * t * t]);
        assert!((y[0] - 8.0).abs() < 1e-12);
    }
}
