//! Forward-mode dual numbers for exact Jacobians of the example systems' nonlinear pieces
//! (constraint forces, friction, rotations). A system writes one generic function over
//! [`Real`] and evaluates it with `f64` for the value and [`Dual`] for a Jacobian column block.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The scalar operations the example dynamics need.
pub trait Real: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self> {
    /// A constant.
    fn c(v: f64) -> Self;
    /// The value part.
    fn re(self) -> f64;
    /// sin.
    fn sin(self) -> Self;
    /// cos.
    fn cos(self) -> Self;
    /// sqrt.
    fn sqrt(self) -> Self;
}

impl Real for f64 {
    fn c(v: f64) -> Self {
        v
    }
    fn re(self) -> f64 {
        self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
}

/// A dual number a + Σ bᵢ εᵢ with N infinitesimal directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub re: f64,
    /// Derivatives along the N seeded directions.
    pub eps: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The variable seeded in direction `i`.
    pub fn var(re: f64, i: usize) -> Self {
        let mut eps = [0.0; N];
        eps[i] = 1.0;
        Self { re, eps }
    }
    fn map(self, f: f64, df: f64) -> Self {
        let mut eps = self.eps;
        for e in &mut eps {
            *e *= df;
        }
        Self { re: f, eps }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self.re += o.re;
        for i in 0..N {
            self.eps[i] += o.eps[i];
        }
        self
    }
}
impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    fn sub(mut self, o: Self) -> Self {
        self.re -= o.re;
        for i in 0..N {
            self.eps[i] -= o.eps[i];
        }
        self
    }
}
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let mut eps = [0.0; N];
        for (i, e) in eps.iter_mut().enumerate() {
            *e = self.eps[i] * o.re + self.re * o.eps[i];
        }
        Self { re: self.re * o.re, eps }
    }
}
impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let mut eps = [0.0; N];
        for (i, e) in eps.iter_mut().enumerate() {
            *e = (self.eps[i] * o.re - self.re * o.eps[i]) * inv * inv;
        }
        Self { re: self.re * inv, eps }
    }
}
impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    fn neg(self) -> Self {
        self.map(-self.re, -1.0)
    }
}
impl<const N: usize> Real for Dual<N> {
    fn c(v: f64) -> Self {
        Self { re: v, eps: [0.0; N] }
    }
    fn re(self) -> f64 {
        self.re
    }
    fn sin(self) -> Self {
        self.map(self.re.sin(), self.re.cos())
    }
    fn cos(self) -> Self {
        self.map(self.re.cos(), -self.re.sin())
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.map(s, 0.5 / s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn dual_derivative_of_a_composite_matches_the_chain_rule() {
        let x = Dual::<1>::var(0.7, 0);
        let y = (x * x).sin() / (x + Dual::c(1.0)).sqrt();
        let h = 1e-6;
        let f = |v: f64| (v * v).sin() / (v + 1.0).sqrt();
        let fd = (f(0.7 + h) - f(0.7 - h)) / (2.0 * h);
        assert!((y.eps[0] - fd).abs() < 1e-8);
        assert!((y.re - f(0.7)).abs() < 1e-15);
    }
}
