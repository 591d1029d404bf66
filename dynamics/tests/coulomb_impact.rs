//! The impact map with Coulomb friction: a foot outside its cone slides on the cone's boundary
//! while the others stop; without slip it is the plastic map; its derivatives (slip held
//! fixed) equal exact dual-number derivatives of the map with that slip.

mod common;

use dynamics::{
    coulomb_impact_map, coulomb_impact_map_derivatives, foot_velocities, impact_map,
    impact_map_with_slip, kinetic_energy, stand_configuration, MotorMap, SlideRows, Slip,
    StanceSet,
};
use nalgebra::{DMatrix, DVector};

const ROWS: [SlideRows; 2] = [SlideRows::Normal, SlideRows::NormalAndLateral];

/// The stand with the base moving sideways and yawing, feet at rest relative to the base.
fn standing_with_a_lateral_push() -> (dynamics::Model, dynamics::Data, DVector<f64>, DVector<f64>) {
    let (model, mut data) = common::a1();
    let map = MotorMap::new(&model).unwrap();
    let q = stand_configuration(&model, &mut data, &map, &robot::STAND_POSE).unwrap();
    let mut v = DVector::zeros(model.nv);
    v[1] = 0.8;
    v[5] = 0.6;
    v[2] = -0.3;
    (model, data, q, v)
}

#[test]
fn feet_outside_their_cone_slide_on_its_boundary_and_the_others_stop() {
    let (model, mut data, q, v) = standing_with_a_lateral_push();
    let stance = StanceSet::from_mask(0b1111);
    for rows in ROWS {
        let (v_plus, impulse, slip) = {
            let s = coulomb_impact_map(&model, &mut data, &q, &v, stance, 0.3, rows).unwrap();
            (s.v_plus.clone(), s.impulse.clone(), s.slip)
        };
        assert!(
            !slip.sliding.is_empty(),
            "{rows:?}: the push should make a foot slide at mu 0.3"
        );
        let feet = foot_velocities(&model, &mut data, &q, &v_plus)
            .unwrap()
            .to_vec();
        for f in 0..4 {
            let (l, vf) = (impulse.fixed_rows::<3>(3 * f), feet[f]);
            let t = (l[0] * l[0] + l[1] * l[1]).sqrt();
            assert!(
                vf.z.abs() < 1e-9,
                "{rows:?} foot {f}: normal velocity {}",
                vf.z
            );
            if slip.sliding.contains(f) {
                // Along its direction the friction is on the cone; across it, free only with
                // the lateral row stopped.
                let d = slip.direction[f];
                let (along, across) = (l[0] * d.x + l[1] * d.y, -l[0] * d.y + l[1] * d.x);
                assert!(
                    (along - 0.3 * l[2]).abs() < 1e-9 * (1.0 + l[2]),
                    "{rows:?} foot {f}: friction {along} along its slip, cone {}",
                    0.3 * l[2]
                );
                match rows {
                    SlideRows::Normal => assert!(
                        across.abs() < 1e-9,
                        "{rows:?} foot {f}: friction {across} across its slip"
                    ),
                    SlideRows::Coulomb => unreachable!(),
                    SlideRows::NormalAndLateral => assert!(
                        (vf.x * -d.y + vf.y * d.x).abs() < 1e-9,
                        "{rows:?} foot {f}: slips across its direction"
                    ),
                }
            } else {
                assert!(
                    vf.norm() < 1e-9,
                    "{rows:?} foot {f} sticks but moves at {}",
                    vf.norm()
                );
                assert!(
                    t <= 0.3 * l[2] * (1.0 + 1e-9),
                    "{rows:?} foot {f} sticks outside its cone"
                );
            }
        }
        // Friction only takes energy out here.
        let (e0, e1) = (
            kinetic_energy(&model, &mut data, &q, &v).unwrap(),
            kinetic_energy(&model, &mut data, &q, &v_plus).unwrap(),
        );
        assert!(e1 <= e0, "{rows:?}: kinetic energy {e0} -> {e1}");
    }
}

#[test]
fn with_ample_friction_it_is_the_plastic_map() {
    let (model, mut data, q, v) = standing_with_a_lateral_push();
    let stance = StanceSet::from_mask(0b1011);
    let plastic = impact_map(&model, &mut data, &q, &v, stance)
        .unwrap()
        .v_plus
        .clone();
    let s = coulomb_impact_map(&model, &mut data, &q, &v, stance, 50.0, SlideRows::Normal).unwrap();
    assert!(s.slip.sliding.is_empty());
    assert_eq!(s.v_plus, &plastic);
}

fn stacked(
    a: &DVector<num_dual::Dual64>,
    b: &DVector<num_dual::Dual64>,
) -> DVector<num_dual::Dual64> {
    DVector::from_iterator(a.len() + b.len(), a.iter().chain(b.iter()).copied())
}

#[test]
fn derivatives_with_the_slip_held_equal_dual_number_derivatives() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(91);
    let nv = model.nv;
    let mut sliding_cases = 0;
    for mask in [0b1111u32, 0b0110, 0b1001, 0b0111, 0b1000] {
        for rows in ROWS {
            let stance = StanceSet::from_mask(mask);
            let q = common::random_q(&model, &mut rng);
            let v = common::random_v(&model, &mut rng, 1.5);
            let d = coulomb_impact_map_derivatives(&model, &mut data, &q, &v, stance, 0.2, rows)
                .unwrap();
            let slip = d.slip;
            let d = d.impact;
            sliding_cases += usize::from(!slip.sliding.is_empty());
            let got: Vec<DMatrix<f64>> = [(d.v_plus_dq, d.impulse_dq), (d.v_plus_dv, d.impulse_dv)]
                .iter()
                .map(|(a, b)| {
                    let mut g = DMatrix::zeros(nv + 12, nv);
                    g.rows_mut(0, nv).copy_from(*a);
                    g.rows_mut(nv, 12).copy_from(*b);
                    g
                })
                .collect();
            let dual_slip = Slip {
                sliding: slip.sliding,
                direction: slip.direction.map(|t| t.map(num_dual::Dual64::from_re)),
            };
            for (wrt, g) in got.iter().enumerate() {
                let want =
                    common::dual_jacobian(&model, &q, &v, &v, wrt, nv + 12, |m, dd, q, v, _| {
                        let s = impact_map_with_slip(
                            m,
                            dd,
                            q,
                            v,
                            stance,
                            num_dual::Dual64::from_re(0.2),
                            rows,
                            &dual_slip,
                        )
                        .unwrap();
                        stacked(s.v_plus, s.impulse)
                    });
                let e = common::rel_mat(g, &want);
                assert!(
                    e < 1e-7,
                    "stance {mask:#06b} {rows:?} sliding {:#06b} wrt {wrt}: {e}",
                    slip.sliding.0
                );
            }
        }
    }
    assert!(
        sliding_cases >= 6,
        "only {sliding_cases} of 10 cases slide: the test does not exercise the sliding map"
    );
}
