//! Spatial algebra against its matrix definitions: transforms of motions and forces preserve
//! power, the block-wise articulated-inertia transform equals `X* I X*ᵀ`, inertia sums and
//! frame changes agree with the 6×6 matrices, and the cross products match `ad`/`ad*`.

use dynamics::lie::exp6;
use dynamics::spatial::{skew, Force, Inertia, Motion, SE3};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use proptest::prelude::*;

fn v3() -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-1.0..1.0f64).prop_map(Vector3::from)
}

fn pose() -> impl Strategy<Value = SE3<f64>> {
    (v3(), v3()).prop_map(|(l, a)| exp6(&Motion::new(l, a * 2.0)))
}

fn inertia() -> impl Strategy<Value = Inertia<f64>> {
    (0.1..5.0f64, v3(), v3(), v3()).prop_map(|(m, c, d, o)| {
        let r = dynamics::lie::exp3(&o);
        let diag = Matrix3::from_diagonal(&(d.abs() + Vector3::repeat(0.01)));
        Inertia::new(m, c * 0.3, r * diag * r.transpose())
    })
}

/// The 6×6 force transform `X*` (b → a) in (linear, angular) order.
fn force_matrix(m: &SE3<f64>) -> Matrix6<f64> {
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&m.rotation);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&m.rotation);
    x.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(skew(&m.translation) * m.rotation));
    x
}

proptest! {
    #[test]
    fn transforms_preserve_power_and_match_their_matrices(m in pose(), a in v3(), b in v3(), c in v3(), d in v3()) {
        let (mo, fo) = (Motion::new(a, b), Force::new(c, d));
        let (mo_a, fo_a) = (m.act_motion(&mo), m.act_force(&fo));
        prop_assert!((mo.dot(&fo) - mo_a.dot(&fo_a)).abs() < 1e-12);
        prop_assert!((m.motion_matrix() * mo.to_vector() - mo_a.to_vector()).amax() < 1e-12);
        prop_assert!((force_matrix(&m) * fo.to_vector() - fo_a.to_vector()).amax() < 1e-12);
        prop_assert!((m.act_inv_motion(&mo_a).to_vector() - mo.to_vector()).amax() < 1e-12);
        prop_assert!((m.act_inv_force(&fo_a).to_vector() - fo.to_vector()).amax() < 1e-12);
        let inv = m.inverse() * m;
        prop_assert!((inv.rotation - Matrix3::identity()).amax() < 1e-12 && inv.translation.amax() < 1e-12);
    }

    #[test]
    fn articulated_inertia_transform_is_the_congruence(m in pose(), y in inertia(), y2 in inertia()) {
        let i6 = y.to_matrix() + y2.to_matrix() * 0.5;
        let x = force_matrix(&m);
        prop_assert!((m.act_symmetric6(&i6) - x * i6 * x.transpose()).amax() < 1e-11);
    }

    #[test]
    fn inertias_add_and_move_like_their_matrices(m in pose(), y in inertia(), y2 in inertia(), a in v3(), b in v3()) {
        prop_assert!(((y + y2).to_matrix() - (y.to_matrix() + y2.to_matrix())).amax() < 1e-12);
        let x = force_matrix(&m);
        prop_assert!((m.act_inertia(&y).to_matrix() - x * y.to_matrix() * x.transpose()).amax() < 1e-12);
        let v = Motion::new(a, b);
        prop_assert!((y.mul_motion(&v).to_vector() - y.to_matrix() * v.to_vector()).amax() < 1e-12);
        let comp = dynamics::algorithm::crba::CompositeInertia::from_inertia(&y).transformed(&m).to_inertia();
        let direct = m.act_inertia(&y);
        prop_assert!((comp.to_matrix() - direct.to_matrix()).amax() < 1e-12);
    }

    #[test]
    fn cross_products_are_ad_and_dual_ad(a in v3(), b in v3(), c in v3(), d in v3()) {
        let v = Motion::new(a, b);
        let mut ad = Matrix6::zeros();
        ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&b));
        ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&skew(&b));
        ad.fixed_view_mut::<3, 3>(0, 3).copy_from(&skew(&a));
        let m = Motion::new(c, d);
        prop_assert!((v.cross(&m).to_vector() - ad * m.to_vector()).amax() < 1e-12);
        let f = Force::new(c, d);
        prop_assert!((v.cross_force(&f).to_vector() - (-ad.transpose()) * f.to_vector()).amax() < 1e-12);
        let _ = Vector6::<f64>::zeros();
    }
}
