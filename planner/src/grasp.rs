//! The internal forces of a stance: the part of the feet's forces that makes no wrench on the
//! body, i.e. the null space of the grasp map G (6 × 12; a stance foot's columns are [I; r̂],
//! r its position relative to the base, a swing foot's are zero). The projector onto it is
//! P = I_s − G⁺G, I_s the identity on the stance feet's entries.
//!
//! The cost scores ‖P f‖² at every knot of every line-search rollout, so P is not formed by an
//! SVD there (which was 7 % of a walking solve's time):
//! - three or more feet not on one line: G has full row rank, so G⁺G = Gᵀ(GGᵀ)⁻¹G = YᵀY with
//!   Y = L⁻¹G, L the 6 × 6 Cholesky factor of GGᵀ, and fᵀPf = ‖f_s‖² − ‖Y f‖² needs no 12 × 12
//!   product;
//! - two feet: the one internal direction is the squeeze along the line joining them,
//!   w = (e, −e)/√2 with e the unit vector from one foot to the other, and P = w wᵀ;
//! - degenerate stances (feet on one line, two feet at one point): the SVD, as before.

use dynamics::StanceSet;
use nalgebra::{Cholesky, SMatrix, SVector, Vector3};
use robot::NUM_LEGS;

/// Force entries of the four feet (world, SDK legs, 3 per foot).
pub type Forces = SVector<f64, 12>;

/// Smallest pivot of the Cholesky factor of GGᵀ, relative to the largest, below which the
/// stance counts as degenerate. Feet on one line make GGᵀ singular (a pivot at rounding level,
/// ~1e-8 relative); a real stance's smallest pivot is ~1e-1 of its largest.
const DEGENERATE_PIVOT: f64 = 1e-6;

/// The internal-force projector of one stance, in the form that is cheapest to apply.
pub struct InternalForces {
    stance: [bool; NUM_LEGS],
    kind: Kind,
}

// Lives on the stack for one knot's scoring; boxing the dense case would allocate there.
#[allow(clippy::large_enum_variant)]
enum Kind {
    /// Two feet: P = w wᵀ.
    Squeeze(Forces),
    /// Three or four feet: Y = L⁻¹G with GGᵀ = LLᵀ, so that G⁺G = YᵀY.
    Full(SMatrix<f64, 6, 12>),
    /// Any degenerate stance: P itself, from the SVD.
    Dense(SMatrix<f64, 12, 12>),
}

impl InternalForces {
    /// For the stance feet of `mode` at world positions `feet` with the base at `base`; None
    /// with fewer than two feet (one foot has no internal forces).
    pub fn new(mode: StanceSet, feet: &[Vector3<f64>; NUM_LEGS], base: &Vector3<f64>) -> Option<Self> {
        let stance: [bool; NUM_LEGS] = std::array::from_fn(|leg| mode.contains(leg));
        let count = stance.iter().filter(|&&s| s).count();
        if count < 2 {
            return None;
        }
        let g = grasp_map(&stance, feet, base);
        if count == 2 {
            let mut pair = (0..NUM_LEGS).filter(|&l| stance[l]);
            let (a, b) = (pair.next()?, pair.next()?);
            let line = feet[b] - feet[a];
            let length = line.norm();
            if length > 1e-9 {
                let e = line / (length * std::f64::consts::SQRT_2);
                let mut w = Forces::zeros();
                w.fixed_rows_mut::<3>(3 * a).copy_from(&e);
                w.fixed_rows_mut::<3>(3 * b).copy_from(&(-e));
                return Some(Self { stance, kind: Kind::Squeeze(w) });
            }
        } else if let Some(chol) = Cholesky::new(g * g.transpose()) {
            let d = chol.l_dirty().diagonal();
            if d.min() > DEGENERATE_PIVOT * d.max() {
                let y = chol.l().solve_lower_triangular(&g)?;
                return Some(Self { stance, kind: Kind::Full(y) });
            }
        }
        Some(Self { stance, kind: Kind::Dense(svd_projector(&g, &stance)?) })
    }

    /// fᵀ P f: the squared norm of the internal part of `f`.
    pub fn norm_squared(&self, f: &Forces) -> f64 {
        match &self.kind {
            Kind::Squeeze(w) => w.dot(f).powi(2),
            Kind::Full(y) => {
                let stance_norm: f64 = (0..NUM_LEGS).filter(|&l| self.stance[l]).map(|l| f.fixed_rows::<3>(3 * l).norm_squared()).sum();
                // Never below zero: the subtraction loses only rounding.
                (stance_norm - (y * f).norm_squared()).max(0.0)
            }
            Kind::Dense(p) => f.dot(&(p * f)),
        }
    }

    /// P (12 × 12, symmetric, idempotent; swing rows and columns zero).
    pub fn projector(&self) -> SMatrix<f64, 12, 12> {
        match &self.kind {
            Kind::Squeeze(w) => w * w.transpose(),
            Kind::Full(y) => {
                let mut p = -(y.transpose() * y);
                for l in (0..NUM_LEGS).filter(|&l| self.stance[l]) {
                    for a in 0..3 {
                        p[(3 * l + a, 3 * l + a)] += 1.0;
                    }
                }
                p
            }
            Kind::Dense(p) => *p,
        }
    }
}

/// G of the stance feet about the base.
fn grasp_map(stance: &[bool; NUM_LEGS], feet: &[Vector3<f64>; NUM_LEGS], base: &Vector3<f64>) -> SMatrix<f64, 6, 12> {
    let mut g = SMatrix::<f64, 6, 12>::zeros();
    for leg in (0..NUM_LEGS).filter(|&l| stance[l]) {
        g.fixed_view_mut::<3, 3>(0, 3 * leg).fill_with_identity();
        g.fixed_view_mut::<3, 3>(3, 3 * leg).copy_from(&(feet[leg] - base).cross_matrix());
    }
    g
}

/// I_s − G⁺G by the SVD (the degenerate stances, and the tests' reference).
fn svd_projector(g: &SMatrix<f64, 6, 12>, stance: &[bool; NUM_LEGS]) -> Option<SMatrix<f64, 12, 12>> {
    let g_pinv = g.pseudo_inverse(1e-9).ok()?;
    let mut p = SMatrix::<f64, 12, 12>::identity() - g_pinv * g;
    for leg in (0..NUM_LEGS).filter(|&l| !stance[l]) {
        p.fixed_rows_mut::<3>(3 * leg).fill(0.0);
        p.fixed_columns_mut::<3>(3 * leg).fill(0.0);
    }
    Some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic stream of numbers in [−1, 1).
    fn numbers(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    fn stand_like(next: &mut impl FnMut() -> f64) -> ([Vector3<f64>; NUM_LEGS], Vector3<f64>) {
        let corners = [(0.18, -0.13), (0.18, 0.13), (-0.18, -0.13), (-0.18, 0.13)];
        let feet = std::array::from_fn(|l| Vector3::new(corners[l].0 + 0.1 * next(), corners[l].1 + 0.1 * next(), 0.02 + 0.02 * next()));
        (feet, Vector3::new(0.05 * next(), 0.05 * next(), 0.27 + 0.05 * next()))
    }

    #[test]
    fn the_closed_forms_equal_the_svd_for_every_stance_of_two_or_more_feet() {
        let mut next = numbers(7);
        for trial in 0..200 {
            let (feet, base) = stand_like(&mut next);
            let mode = StanceSet(trial % 16);
            let stance: [bool; NUM_LEGS] = std::array::from_fn(|l| mode.contains(l));
            let Some(internal) = InternalForces::new(mode, &feet, &base) else {
                assert!(mode.len() < 2, "mode {mode:?} has internal forces");
                continue;
            };
            assert!(!matches!(internal.kind, Kind::Dense(_)), "a generic stance takes a closed form");
            let want = svd_projector(&grasp_map(&stance, &feet, &base), &stance).unwrap();
            let p = internal.projector();
            // The SVD's own error at the zero singular values is ~1e-9 here; the closed forms'
            // is at rounding level (G P = 0, P² = P, trace = dimension of the null space).
            assert!((p - want).amax() < 1e-8, "mode {mode:?}: projector off by {}", (p - want).amax());
            let g = grasp_map(&stance, &feet, &base);
            assert!((g * p).amax() < 1e-12, "mode {mode:?}: G P = {}", (g * p).amax());
            assert!((p * p - p).amax() < 1e-12 && (p - p.transpose()).amax() < 1e-15);
            let dimension = if mode.len() == 2 { 1.0 } else { 3.0 * mode.len() as f64 - 6.0 };
            assert!((p.trace() - dimension).abs() < 1e-12, "mode {mode:?}: trace {}", p.trace());
            let f = Forces::from_fn(|_, _| 60.0 * next());
            let (got, want_norm) = (internal.norm_squared(&f), f.dot(&(want * f)));
            assert!((got - want_norm).abs() < 1e-9 * f.norm_squared(), "mode {mode:?}: {got} vs {want_norm}");
        }
    }

    #[test]
    fn feet_on_one_line_fall_back_to_the_svd() {
        let feet = [Vector3::new(0.2, -0.1, 0.0), Vector3::new(0.0, 0.0, 0.0), Vector3::new(-0.2, 0.1, 0.0), Vector3::new(0.1, 0.3, 0.0)];
        let base = Vector3::new(0.0, 0.0, 0.27);
        let mode = StanceSet(0b0111);
        let internal = InternalForces::new(mode, &feet, &base).unwrap();
        assert!(matches!(internal.kind, Kind::Dense(_)), "three feet on one line are degenerate");
        let stance = [true, true, true, false];
        let want = svd_projector(&grasp_map(&stance, &feet, &base), &stance).unwrap();
        assert_eq!(internal.projector(), want);
    }
}
