//! The reference file: format round trip, deterministic generation, the committed file is what
//! the generator makes and passes its check, and corrupted copies fail the check that names
//! their defect.

use gait_reference::check::{events_per_stride, grf_over_strides, one_knot_residual, pd_feedforward_rollout, rollout_with_gains};
use gait_reference::tvlqr;
use gait_reference::{check, generate, ContactKind, Event, GaitReference, DEFAULT_FILE};
use std::path::PathBuf;
use std::sync::OnceLock;

fn committed_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(DEFAULT_FILE)
}

fn committed_text() -> &'static str {
    static T: OnceLock<String> = OnceLock::new();
    T.get_or_init(|| std::fs::read_to_string(committed_path()).expect("the committed reference exists"))
}

fn committed() -> GaitReference {
    GaitReference::from_json(committed_text()).expect("the committed reference is valid")
}

#[test]
fn round_trip_of_the_file_format() {
    let r = generate(0.5).unwrap();
    let text = r.to_json();
    let back = GaitReference::from_json(&text).unwrap();
    assert_eq!(back, r);
    assert_eq!(back.to_json(), text, "re-serialising changes bytes");
    let dir = std::env::temp_dir().join(format!("gait_reference_rt_{}", std::process::id()));
    let path = dir.join("r.json");
    r.write(&path).unwrap();
    assert_eq!(GaitReference::read(&path).unwrap(), r);
    std::fs::remove_dir_all(&dir).ok();
    // Shapes of the layout.
    assert_eq!(r.knots.len(), 50);
    assert!(r.knots.iter().all(|k| k.q.len() == 19 && k.v.len() == 18 && k.u.len() == 12));
    assert_eq!(r.meta.ticks_per_knot, 10);
}

#[test]
fn generation_is_deterministic() {
    let a = generate(2.0).unwrap().to_json();
    let b = generate(2.0).unwrap().to_json();
    assert!(a == b, "two generations of 2 s differ");
}

#[test]
fn committed_file_is_what_the_generator_makes() {
    let r = committed();
    let fresh = generate(r.meta.duration_s).unwrap().to_json();
    assert!(
        fresh == committed_text(),
        "{DEFAULT_FILE} is stale: regenerate it with `cargo run --release -p gait_reference -- generate --out {DEFAULT_FILE}`"
    );
}

#[test]
fn committed_file_passes_its_check() {
    let r = committed();
    let c = check(&r).unwrap();
    assert!(c.pass, "{}", serde_json::to_string(&c).unwrap());
    assert!(c.tvlqr_rollout_6s.pass && c.tvlqr_rollout_6s.duration_s >= 6.0);
    assert_eq!(c.events_per_stride.max_events, 2);
}

#[test]
fn the_mask_and_the_events_must_agree() {
    let mut r = committed();
    // Flip a knot's mask without an event: invalid.
    r.knots[300].mask ^= 0b0001;
    assert!(r.validate().is_err());
    let mut r = committed();
    r.meta.schema_version += 1;
    assert!(GaitReference::from_json(&r.to_json()).is_err());
}

/// A stance foot of a steady stride chatters: a liftoff and a touchdown in one knot (a valid
/// file: the masks agree with the events).
#[test]
fn chattering_masks_fail_the_event_check() {
    let mut r = committed();
    assert!(events_per_stride(&r).pass);
    let k = 400; // 4.0 s, steady trot
    let kn = &r.knots[k];
    let foot = (0..4u8).find(|f| kn.mask >> f & 1 == 1 && kn.events.iter().all(|e| e.foot != *f)).expect("a stance foot");
    let tick = k as u64 * 10 + 3;
    let ev = |kind, tick| Event { foot, kind, tick, confirmed_tick: tick + 1, t: tick as f64 * 1e-3, q_minus: kn.q.clone(), v_minus: kn.v.clone(), q_plus: kn.q.clone(), v_plus: kn.v.clone() };
    let pair = [ev(ContactKind::Liftoff, tick), ev(ContactKind::Touchdown, tick + 3)];
    let events = &mut r.knots[k].events;
    let at = events.iter().position(|e| e.confirmed_tick > tick + 1).unwrap_or(events.len());
    events.splice(at..at, pair);
    r.validate().expect("the corrupted file is still structurally valid");
    let e = events_per_stride(&r);
    assert!(!e.pass && e.max_events == 4, "{e:?}");
    assert!(!check(&r).unwrap().pass);
}

#[test]
fn scaled_foot_forces_fail_the_grf_check() {
    let mut r = committed();
    for k in r.knots.iter_mut() {
        for f in k.grf.iter_mut() {
            f[2] *= 1.05;
        }
    }
    let g = grf_over_strides(&r);
    assert!(!g.pass && (g.ratio - 1.05).abs() < 0.01, "{g:?}");
    assert!(!check(&r).unwrap().pass);
}

#[test]
fn biased_torques_fail_the_residual_check() {
    let mut r = committed();
    assert!(one_knot_residual(&r).unwrap().pass);
    for k in r.knots.iter_mut() {
        k.u[2] += 3.0; // FR calf
    }
    let x = one_knot_residual(&r).unwrap();
    assert!(!x.pass, "{x:?}");
}

/// The TV-LQR check is the gains' doing: without them (the open-loop replay of û) the robot
/// does not walk the reference, with them it does.
#[test]
fn the_rollout_check_needs_the_gains() {
    let r = committed();
    let knots = 600;
    let ks = tvlqr::gains(&r, knots, &tvlqr::Weights::default()).unwrap();
    let with = rollout_with_gains(&r, &ks, None).unwrap();
    assert!(with.pass, "{with:?}");
    let without = rollout_with_gains(&r, &vec![tvlqr::Gain::zeros(); knots], None).unwrap();
    assert!(!without.pass, "{without:?}");
}

#[test]
fn reversed_torques_fail_the_tvlqr_check() {
    let mut r = committed();
    for k in r.knots.iter_mut() {
        for u in k.u.iter_mut() {
            *u = -*u;
        }
    }
    let c = check(&r).unwrap();
    assert!(!c.tvlqr_rollout_6s.pass && !c.pass, "{:?}", c.tvlqr_rollout_6s);
}

#[test]
fn reversed_torques_fail_the_pd_rollout() {
    let mut r = committed();
    for k in r.knots.iter_mut() {
        for u in k.u.iter_mut() {
            *u = -*u;
        }
    }
    let o = pd_feedforward_rollout(&r).unwrap();
    assert!(!o.pass && o.max_base_position_error_m > gait_reference::check::ROLLOUT_MAX_BASE_ERROR_M, "{o:?}");
}

#[test]
fn a_short_file_cannot_pass_the_6_s_rollout() {
    let r = generate(2.0).unwrap();
    let o = pd_feedforward_rollout(&r).unwrap();
    assert!(!o.pass && !o.fell && (o.duration_s - 2.0).abs() < 1e-9, "{o:?}");
}
