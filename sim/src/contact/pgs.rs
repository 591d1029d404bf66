//! Solver of a [`ContactProblem`]: exact stick solve, else projected block Gauss–Seidel.

use super::{ContactProblem, SolveInfo, MAX_CONTACTS, MAX_ROWS};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

/// Scratch of the solver (a factor of the largest problem), reused every step.
#[derive(Debug, Clone)]
pub struct PgsSolver {
    factor: SMatrix<f64, MAX_ROWS, MAX_ROWS>,
    rhs: SVector<f64, MAX_ROWS>,
}

impl Default for PgsSolver {
    fn default() -> Self {
        Self { factor: SMatrix::zeros(), rhs: SVector::zeros() }
    }
}

/// Relative slack when checking the exact solve against the cone and the gap constraints.
const ACCEPT_SLACK: f64 = 1e-12;

impl PgsSolver {
    /// Solves `p` into `lambda` (impulses per slot, world frame, N·s). `lambda` holds the warm
    /// start on entry (the previous step's impulses of the same points, zero for new ones).
    pub fn solve(&mut self, p: &ContactProblem, lambda: &mut SVector<f64, MAX_ROWS>, max_sweeps: usize, tolerance: f64) -> SolveInfo {
        if p.count == 0 {
            return SolveInfo { direct: true, sweeps: 0 };
        }
        if self.try_stick(p, lambda) {
            return SolveInfo { direct: true, sweeps: 0 };
        }
        let sweeps = gauss_seidel(p, lambda, max_sweeps, tolerance);
        SolveInfo { direct: false, sweeps }
    }

    /// Exact solve with every previously loaded point sticking and the others free. Accepted only
    /// if it satisfies every constraint; then it is the solution of the complementarity problem
    /// (G is positive definite), with no Gauss–Seidel creep.
    fn try_stick(&mut self, p: &ContactProblem, lambda: &mut SVector<f64, MAX_ROWS>) -> bool {
        let mut slots = [0usize; MAX_CONTACTS];
        let mut m = 0;
        for s in 0..p.count {
            if lambda[3 * s + 2] > 0.0 {
                slots[m] = s;
                m += 1;
            }
        }
        if m == 0 {
            return false;
        }
        let k = 3 * m;
        // The sticking slots' rows and columns of G, 3 × 3 block by block (per element index
        // arithmetic would cost more than the factorisation).
        for (i, &si) in slots[..m].iter().enumerate() {
            for a in 0..3 {
                self.rhs[3 * i + a] = -p.u_free[3 * si + a] - if a == 2 { p.normal_bias[si] } else { 0.0 };
            }
            for (t, &st) in slots[..m].iter().enumerate() {
                for b in 0..3 {
                    for a in 0..3 {
                        self.factor[(3 * i + a, 3 * t + b)] = p.delassus[(3 * si + a, 3 * st + b)];
                    }
                }
            }
        }
        if !cholesky_in_place(&mut self.factor, k) {
            return false;
        }
        cholesky_solve(&self.factor, k, self.rhs.as_mut_slice());
        // Cone of the sticking points.
        for (i, &s) in slots[..m].iter().enumerate() {
            let (lx, ly, lz) = (self.rhs[3 * i], self.rhs[3 * i + 1], self.rhs[3 * i + 2]);
            if lz < 0.0 || (lx * lx + ly * ly).sqrt() > p.friction * lz * (1.0 + ACCEPT_SLACK) {
                return false;
            }
            let _ = s;
        }
        // Gap constraint of the free points.
        for s in 0..p.count {
            if slots[..m].contains(&s) {
                continue;
            }
            let r = 3 * s + 2;
            let mut u = p.u_free[r] + p.normal_bias[s];
            for (i, &t) in slots[..m].iter().enumerate() {
                for a in 0..3 {
                    u += p.delassus[(r, 3 * t + a)] * self.rhs[3 * i + a];
                }
            }
            if u < -ACCEPT_SLACK * (1.0 + p.u_free[r].abs()) {
                return false;
            }
        }
        lambda.fill(0.0);
        for (i, &s) in slots[..m].iter().enumerate() {
            for a in 0..3 {
                lambda[3 * s + a] = self.rhs[3 * i + a];
            }
        }
        true
    }
}

/// Projected block Gauss–Seidel: per point, the normal impulse (clamped at zero), then the
/// tangential pair: by its 2 × 2 block where that stays inside the disc of radius μ λ_z, else an
/// isotropic step (1 / the block's largest eigenvalue) projected onto the disc. Returns the sweeps.
fn gauss_seidel(p: &ContactProblem, lambda: &mut SVector<f64, MAX_ROWS>, max_sweeps: usize, tolerance: f64) -> usize {
    let n = p.count;
    let k = 3 * n;
    let g = &p.delassus;
    let mut tangent_inv = [Matrix2::<f64>::zeros(); MAX_CONTACTS];
    let mut tangent_max = [0.0f64; MAX_CONTACTS];
    for (s, t) in tangent_inv.iter_mut().enumerate().take(n) {
        let b = 3 * s;
        let m = Matrix2::new(g[(b, b)], g[(b, b + 1)], g[(b + 1, b)], g[(b + 1, b + 1)]);
        *t = m.try_inverse().unwrap_or_else(Matrix2::zeros);
        let (mean, half) = (0.5 * (m[(0, 0)] + m[(1, 1)]), 0.5 * (m[(0, 0)] - m[(1, 1)]));
        tangent_max[s] = mean + (half * half + 0.25 * (m[(0, 1)] + m[(1, 0)]).powi(2)).sqrt();
    }
    // Start inside the cone.
    for s in 0..n {
        project(lambda, s, p.friction);
    }
    let mut sweeps = 0;
    while sweeps < max_sweeps {
        sweeps += 1;
        let mut change: f64 = 0.0;
        for (s, t_inv) in tangent_inv.iter().enumerate().take(n) {
            let b = 3 * s;
            let mut r = [p.u_free[b], p.u_free[b + 1], p.u_free[b + 2] + p.normal_bias[s]];
            for c in 0..k {
                let l = lambda[c];
                r[0] += g[(b, c)] * l;
                r[1] += g[(b + 1, c)] * l;
                r[2] += g[(b + 2, c)] * l;
            }
            let gnn = g[(b + 2, b + 2)];
            let old_n = lambda[b + 2];
            let new_n = if gnn > 0.0 { (old_n - r[2] / gnn).max(0.0) } else { 0.0 };
            let dn = new_n - old_n;
            lambda[b + 2] = new_n;
            r[0] += g[(b, b + 2)] * dn;
            r[1] += g[(b + 1, b + 2)] * dn;
            let old_t = Vector2::new(lambda[b], lambda[b + 1]);
            let r_t = Vector2::new(r[0], r[1]);
            // Sticking: the block's exact step. Beyond the disc the foot slides, and Coulomb's
            // law (maximum dissipation) wants friction against the slip itself: an isotropic
            // step projected onto the disc has that as its fixed point, the block's step
            // projected has friction against G_tt⁻¹·slip, skewed by the mass matrix.
            let newton = old_t - t_inv * r_t;
            let new_t = if newton.norm() <= p.friction * new_n || tangent_max[s] <= 0.0 { newton } else { old_t - r_t / tangent_max[s] };
            lambda[b] = new_t.x;
            lambda[b + 1] = new_t.y;
            project(lambda, s, p.friction);
            change = change.max(dn.abs()).max((lambda[b] - old_t.x).abs()).max((lambda[b + 1] - old_t.y).abs());
        }
        if change <= tolerance {
            break;
        }
    }
    sweeps
}

/// Scales slot `s`'s tangential impulse onto the disc ‖λ_xy‖ ≤ μ λ_z.
#[inline]
fn project(lambda: &mut SVector<f64, MAX_ROWS>, s: usize, mu: f64) {
    let b = 3 * s;
    let n = lambda[b + 2].max(0.0);
    lambda[b + 2] = n;
    let t = (lambda[b] * lambda[b] + lambda[b + 1] * lambda[b + 1]).sqrt();
    let limit = mu * n;
    if t > limit {
        let scale = if t > 0.0 { limit / t } else { 0.0 };
        lambda[b] *= scale;
        lambda[b + 1] *= scale;
    }
}

/// In-place dense Cholesky `A = C Cᵀ` of the top-left `k × k` block (lower triangle).
fn cholesky_in_place(a: &mut SMatrix<f64, MAX_ROWS, MAX_ROWS>, k: usize) -> bool {
    for j in 0..k {
        let mut d = a[(j, j)];
        for p in 0..j {
            d -= a[(j, p)] * a[(j, p)];
        }
        if d.is_nan() || d <= 1e-14 * (1.0 + a[(j, j)].abs()) {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..k {
            let mut s = a[(i, j)];
            for p in 0..j {
                s -= a[(i, p)] * a[(j, p)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

fn cholesky_solve(c: &SMatrix<f64, MAX_ROWS, MAX_ROWS>, k: usize, x: &mut [f64]) {
    for i in 0..k {
        let mut s = x[i];
        for p in 0..i {
            s -= c[(i, p)] * x[p];
        }
        x[i] = s / c[(i, i)];
    }
    for i in (0..k).rev() {
        let mut s = x[i];
        for p in i + 1..k {
            s -= c[(p, i)] * x[p];
        }
        x[i] = s / c[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_foot(u_free: [f64; 3], mu: f64) -> ContactProblem {
        let mut p = ContactProblem { count: 1, friction: mu, ..Default::default() };
        // A foot with a mildly coupled, positive definite Delassus block.
        let g = [[2.0, 0.1, 0.2], [0.1, 1.5, -0.1], [0.2, -0.1, 1.0]];
        for (r, row) in g.iter().enumerate() {
            for (c, &x) in row.iter().enumerate() {
                p.delassus[(r, c)] = x;
            }
            p.u_free[r] = u_free[r];
        }
        p
    }

    fn post_velocity(p: &ContactProblem, l: &SVector<f64, MAX_ROWS>) -> [f64; 3] {
        std::array::from_fn(|r| p.u_free[r] + (0..3).map(|c| p.delassus[(r, c)] * l[c]).sum::<f64>())
    }

    #[test]
    fn a_foot_inside_the_cone_sticks_and_stops_exactly() {
        let p = one_foot([0.01, -0.02, -1.0], 1.0);
        let mut l = SVector::zeros();
        let info = PgsSolver::default().solve(&p, &mut l, 100, 1e-14);
        let u = post_velocity(&p, &l);
        assert!(u.iter().all(|x| x.abs() < 1e-9), "{u:?} {info:?}");
        assert!((l[0] * l[0] + l[1] * l[1]).sqrt() < l[2]);
    }

    #[test]
    fn a_foot_beyond_the_cone_slides_against_its_friction_force_on_the_cone() {
        let p = one_foot([1.0, 0.0, -0.1], 0.2);
        let mut l = SVector::zeros();
        PgsSolver::default().solve(&p, &mut l, 200, 1e-14);
        let u = post_velocity(&p, &l);
        let t = (l[0] * l[0] + l[1] * l[1]).sqrt();
        assert!(l[2] > 0.0 && (t - 0.2 * l[2]).abs() < 1e-9 * l[2], "on the cone: {l:?}");
        assert!(u[2].abs() < 1e-6, "normal velocity stopped: {u:?}");
        assert!(u[0] > 0.1, "still sliding forward: {u:?}");
        assert!(l[0] < 0.0, "friction opposes the slide: {l:?}");
    }

    /// Coulomb's law (maximum dissipation): a sliding foot's friction is anti-parallel to its
    /// slip velocity after the step, whatever the Delassus block's anisotropy. Projecting the
    /// 2 × 2 block's Newton step onto the disc instead left it anti-parallel to G_tt⁻¹·u_t,
    /// skewed by the mass matrix, so the slip direction depended on the motors' gains.
    #[test]
    fn a_sliding_foot_gets_friction_against_its_slip() {
        let mut p = one_foot([1.0, 0.6, -0.1], 0.2);
        p.delassus[(0, 1)] = 0.9;
        p.delassus[(1, 0)] = 0.9;
        let mut l = SVector::zeros();
        PgsSolver::default().solve(&p, &mut l, 500, 1e-15);
        let u = post_velocity(&p, &l);
        let (ut, lt) = (Vector2::new(u[0], u[1]), Vector2::new(l[0], l[1]));
        assert!(ut.norm() > 0.1 && (lt.norm() - 0.2 * l[2]).abs() < 1e-9 * l[2], "sliding on the cone: u {u:?} λ {l:?}");
        let sine = (lt.x * ut.y - lt.y * ut.x) / (lt.norm() * ut.norm());
        assert!(sine.abs() < 1e-6 && lt.dot(&ut) < 0.0, "friction {lt:?} not against the slip {ut:?} (sin {sine:e})");
    }

    #[test]
    fn a_foot_moving_away_gets_no_impulse() {
        let p = one_foot([0.3, 0.0, 0.5], 1.0);
        let mut l = SVector::zeros();
        l[2] = 0.1; // stale warm start
        PgsSolver::default().solve(&p, &mut l, 50, 1e-14);
        assert!(l.iter().all(|x| x.abs() < 1e-12), "{l:?}");
    }
}
