//! Bouc-Wen hysteresis, eq 2 of the paper (and eq 4 on the relative velocity).

use crate::params::BoucWenParams;

/// |z|^n with the common integer exponents done without `powf` (it is on the hot path).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Exponent {
    One,
    Two,
    Real(f64),
}

impl Exponent {
    #[inline(always)]
    fn pow(self, magnitude: f64) -> f64 {
        match self {
            Exponent::One => magnitude,
            Exponent::Two => magnitude * magnitude,
            Exponent::Real(n) => magnitude.powf(n),
        }
    }
}

/// The Bouc-Wen law ż = −γ|v|·z·|z|^(n−1) − β·v·|z|^n + A·v, with z dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoucWen {
    a: f64,
    beta: f64,
    gamma: f64,
    exponent: Exponent,
    n: f64,
}

impl BoucWen {
    /// The law with the given shape.
    pub fn new(p: &BoucWenParams) -> Self {
        let exponent = if p.n == 1.0 {
            Exponent::One
        } else if p.n == 2.0 {
            Exponent::Two
        } else {
            Exponent::Real(p.n)
        };
        BoucWen {
            a: p.a_per_m,
            beta: p.beta_per_m,
            gamma: p.gamma_per_m,
            exponent,
            n: p.n,
        }
    }

    /// dz/dt for the state z and the velocity v [m/s].
    #[inline(always)]
    pub fn rate(&self, z: f64, v: f64) -> f64 {
        // −γ|v|z|z|^(n−1) = −γ|v|·sign(z)·|z|^n.
        let zn = self.exponent.pow(z.abs());
        self.a * v - zn * (self.gamma * v.abs() * z.signum() + self.beta * v)
    }

    /// Φ in ż = v·Φ(z, sign v): Φ = A − |z|^n·(γ·sign(v·z) + β), the slope dz/dx.
    #[inline(always)]
    pub fn slope(&self, z: f64, v: f64) -> f64 {
        let zn = self.exponent.pow(z.abs());
        let s = if v * z < 0.0 { -1.0 } else { 1.0 };
        self.a - zn * (self.gamma * s + self.beta)
    }

    /// n·|γ·sign(z·v) + β|: the bound on |∂ż/∂z| per unit of stroke velocity at |z| ≤ 1.
    #[inline(always)]
    pub fn stroke_stiffness(&self, z: f64, v: f64) -> f64 {
        let s = if z * v < 0.0 { -1.0 } else { 1.0 };
        self.n * (self.gamma * s + self.beta).abs()
    }

    /// A [1/m].
    pub fn a_per_m(&self) -> f64 {
        self.a
    }

    /// The largest |Φ| for |z| up to [`BoucWen::bound`]: A + |γ − β|·A/(β+γ).
    pub fn max_slope(&self) -> f64 {
        self.a + (self.gamma - self.beta).abs() * self.a / (self.beta + self.gamma)
    }

    /// The bound (A/(β+γ))^(1/n) that |z| approaches on a monotonic stroke and never
    /// exceeds from z(0) = 0.
    pub fn bound(&self) -> f64 {
        (self.a / (self.beta + self.gamma)).powf(1.0 / self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(a: f64, beta: f64, gamma: f64, n: f64) -> BoucWen {
        BoucWen::new(&BoucWenParams {
            a_per_m: a,
            beta_per_m: beta,
            gamma_per_m: gamma,
            n,
        })
    }

    #[test]
    fn n_equal_one_has_a_closed_form_on_a_monotonic_stroke() {
        // For n = 1 and v > 0, z ≥ 0: dz/dx = A − (β+γ)z, so z(x) = z_max(1 − e^{−(β+γ)x}).
        let bw = law(2000.0, 1000.0, 1000.0, 1.0);
        let v = 0.1;
        let h = 1e-5;
        let mut z = 0.0;
        let mut t = 0.0;
        while t < 0.02 {
            z = crate::numerics::rk4_step(&[z], t, h, |_, y| [bw.rate(y[0], v)])[0];
            t += h;
        }
        let x = v * t;
        let exact = bw.bound() * (1.0 - (-(2000.0) * x).exp());
        assert!((z - exact).abs() < 1e-9, "z {z} exact {exact}");
    }

    #[test]
    fn bound_matches_the_formula() {
        let bw = law(500.0, 100.0, 400.0, 2.0);
        assert!((bw.bound() - 1.0).abs() < 1e-15);
        let bw = law(300.0, 50.0, 50.0, 2.0);
        assert!((bw.bound() - 3.0f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn real_exponent_agrees_with_integer_paths() {
        let two = law(500.0, 250.0, 250.0, 2.0);
        let near_two = BoucWen {
            exponent: Exponent::Real(2.0),
            ..two
        };
        for (z, v) in [(0.3, 0.2), (-0.7, 0.5), (0.9, -1.0)] {
            assert!((two.rate(z, v) - near_two.rate(z, v)).abs() < 1e-9);
        }
    }
}
