//! The Convex MPC's discretisation and condensed matrices against a two-step case derived by
//! hand. At yaw 0 the SRBD's A is nilpotent (A³ = 0: g → v → p and ω → rpy), so the exact ZOH
//! is a finite series: Ad = I + A dt + A² dt²/2 and Bd = B dt + A B dt²/2 (A²B = 0) — the
//! constant-acceleration kinematics written out below entry by entry.

use centroidal::mpc::{ConvexMpc, MpcSettings};
use centroidal::srbd::{skew, Body, G_STATE, NU, NX};
use nalgebra::{DMatrix, Matrix3, SVector, Vector3};

// State indices.
const RPY: usize = 0;
const P: usize = 3;
const W: usize = 6;
const V: usize = 9;

fn body() -> Body {
    Body { mass: 12.0, inertia: Matrix3::from_diagonal(&Vector3::new(0.05, 0.2, 0.25)) }
}

fn feet() -> [Vector3<f64>; 4] {
    [Vector3::new(0.18, -0.13, -0.27), Vector3::new(0.18, 0.13, -0.27), Vector3::new(-0.2, -0.13, -0.28), Vector3::new(-0.2, 0.13, -0.28)]
}

/// Ad^j by hand at yaw 0: steps of length `t = j·dt`.
fn ad_hand(t: f64) -> DMatrix<f64> {
    let mut a = DMatrix::identity(NX, NX);
    for k in 0..3 {
        a[(RPY + k, W + k)] = t;
        a[(P + k, V + k)] = t;
    }
    a[(V + 2, G_STATE)] = t;
    a[(P + 2, G_STATE)] = t * t / 2.0;
    a
}

/// The response after `t_total` to a force held for `t_on` then released (Ad^(j)·Bd blocks):
/// velocity gains f·t_on/m, position f·t_on·(t_total − t_on/2)/m, likewise ω and rpy through
/// I⁻¹[r]×.
fn b_hand(body: &Body, r: &[Vector3<f64>; 4], t_on: f64, t_total: f64) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(NX, NU);
    let iinv = body.inertia.try_inverse().unwrap();
    let lever = t_on * (t_total - t_on / 2.0);
    for (i, ri) in r.iter().enumerate() {
        let ang = iinv * skew(ri);
        for a in 0..3 {
            b[(V + a, 3 * i + a)] = t_on / body.mass;
            b[(P + a, 3 * i + a)] = lever / body.mass;
            for c in 0..3 {
                b[(W + a, 3 * i + c)] = t_on * ang[(a, c)];
                b[(RPY + a, 3 * i + c)] = lever * ang[(a, c)];
            }
        }
    }
    b
}

fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, what: &str) {
    let e = (a - b).amax();
    assert!(e < 1e-12, "{what}: max error {e:e}\n{a:.6}\n{b:.6}");
}

#[test]
fn two_step_condensed_matrices_match_the_hand_derivation() {
    let dt = 0.03;
    let s = MpcSettings { dt, horizon: 2, ..Default::default() };
    let mut mpc = ConvexMpc::new(body(), s);
    mpc.condense(0.0, &feet());
    // Aqp = [Ad; Ad²].
    assert_close(&mpc.aqp.rows(0, NX).into_owned(), &ad_hand(dt), "Ad");
    assert_close(&mpc.aqp.rows(NX, NX).into_owned(), &ad_hand(2.0 * dt), "Ad²");
    // Bqp = [[Bd, 0], [Ad·Bd, Bd]].
    let b = |r0: usize, c0: usize| mpc.bqp.view((r0, c0), (NX, NU)).into_owned();
    assert_close(&b(0, 0), &b_hand(&body(), &feet(), dt, dt), "Bd");
    assert_close(&b(0, NU), &DMatrix::zeros(NX, NU), "no effect of u1 on x1");
    assert_close(&b(NX, 0), &b_hand(&body(), &feet(), dt, 2.0 * dt), "Ad·Bd");
    assert_close(&b(NX, NU), &b_hand(&body(), &feet(), dt, dt), "Bd (second step)");
}

#[test]
fn yaw_rotates_the_angular_rate_map() {
    let dt = 0.025;
    let mut mpc = ConvexMpc::new(body(), MpcSettings { dt, horizon: 1, ..Default::default() });
    let yaw: f64 = 0.7;
    mpc.condense(yaw, &feet());
    // d(rpy)/dt = R_z(ψ)ᵀ ω, and nothing feeds ω without forces: Ad's rpy-ω block is dt·R_zᵀ.
    let (s, c) = yaw.sin_cos();
    let rzt = Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0);
    let blk = mpc.ad.fixed_view::<3, 3>(RPY, W).into_owned();
    assert!((blk - rzt * dt).amax() < 1e-12, "{blk}");
}

#[test]
fn cost_and_swing_elimination_follow_the_condensed_form() {
    let dt = 0.03;
    let s = MpcSettings { dt, horizon: 2, sparse: false, ..Default::default() };
    let mut mpc = ConvexMpc::new(body(), s);
    let mut x0 = SVector::<f64, NX>::zeros();
    x0[P + 2] = 0.27;
    x0[V] = 0.1;
    x0[G_STATE] = -9.81;
    let mut xr = SVector::<f64, NX>::zeros();
    xr[P + 2] = 0.28;
    xr[V] = 0.2;
    xr[G_STATE] = -9.81;
    // Step 0: legs 0 and 3 stand; step 1: all four.
    let table = [0b1001u8, 0b1111];
    mpc.build(&x0, &[xr, xr], &table, 0.0, &feet()).unwrap();
    // Variables: 2 + 4 feet, 3 forces each; 5 rows each (f_min = 0: the pyramid implies f_z ≥ 0).
    assert_eq!((mpc.qp.n, mpc.qp.m), (18, 30));
    // H = 2 (BrᵀSBr + αI) and g = 2 BrᵀS(Aqp x0 − Xref) with Br the kept columns of the hand Bqp.
    let cols: Vec<usize> = [0, 1, 2, 9, 10, 11].into_iter().chain(NU..2 * NU).collect();
    let mut bq = DMatrix::zeros(2 * NX, 2 * NU);
    bq.view_mut((0, 0), (NX, NU)).copy_from(&b_hand(&body(), &feet(), dt, dt));
    bq.view_mut((NX, 0), (NX, NU)).copy_from(&b_hand(&body(), &feet(), dt, 2.0 * dt));
    bq.view_mut((NX, NU), (NX, NU)).copy_from(&b_hand(&body(), &feet(), dt, dt));
    let br = DMatrix::from_fn(2 * NX, cols.len(), |r, c| bq[(r, cols[c])]);
    let w: Vec<f64> = (0..2 * NX).map(|r| if r % NX < 12 { s.q[r % NX] } else { 0.0 }).collect();
    let sm = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w));
    let h = (br.transpose() * &sm * &br + DMatrix::identity(18, 18) * s.alpha) * 2.0;
    let mut err = nalgebra::DVector::zeros(2 * NX);
    let x0d = nalgebra::DVector::from_column_slice(x0.as_slice());
    let xrd = nalgebra::DVector::from_column_slice(xr.as_slice());
    err.rows_mut(0, NX).copy_from(&(ad_hand(dt) * &x0d - &xrd));
    err.rows_mut(NX, NX).copy_from(&(ad_hand(2.0 * dt) * &x0d - &xrd));
    let g = br.transpose() * &sm * err * 2.0;
    let hq = mpc.qp.h.view((0, 0), (18, 18)).into_owned();
    assert!((&hq - &h).amax() < 1e-9 * h.amax(), "H differs by {:e}", (&hq - &h).amax());
    let gq = mpc.qp.g.rows(0, 18).into_owned();
    assert!((&gq - &g).amax() < 1e-9 * g.amax().max(1.0), "g differs by {:e}", (&gq - &g).amax());
    // The solved first step pushes only with the stance feet.
    let f = mpc.solve().unwrap();
    assert!(f[1].norm() == 0.0 && f[2].norm() == 0.0 && f[0].z > 0.0 && f[3].z > 0.0);
}

#[test]
fn sparse_and_condensed_forms_have_the_same_optimum() {
    let mut x0 = SVector::<f64, NX>::zeros();
    x0[P + 2] = 0.27;
    x0[V] = 0.15;
    x0[V + 1] = -0.1;
    x0[W + 2] = 0.2;
    x0[RPY] = 0.03;
    x0[G_STATE] = -9.81;
    let xref: Vec<_> = (0..10)
        .map(|k| {
            let mut x = SVector::<f64, NX>::zeros();
            x[P] = 0.005 * (k + 1) as f64;
            x[P + 2] = 0.28;
            x[V] = 0.2;
            x[G_STATE] = -9.81;
            x
        })
        .collect();
    let table: Vec<u8> = (0..10).map(|k| if k < 4 { 0b1001 } else if k < 8 { 0b0110 } else { 0b1001 }).collect();
    let mut u = [vec![0.0; NU * 10], vec![0.0; NU * 10]];
    for (i, sparse) in [false, true].into_iter().enumerate() {
        let mut mpc = ConvexMpc::new(body(), MpcSettings { sparse, ..Default::default() });
        mpc.build(&x0, &xref, &table, 0.1, &feet()).unwrap();
        mpc.solve().unwrap();
        mpc.forces_over_horizon(&mut u[i]);
    }
    let e = u[0].iter().zip(&u[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(e < 1e-3, "forces differ by {e} N");
    assert!(u[0][2] > 20.0, "FR carries weight at step 0: {}", u[0][2]);
}
