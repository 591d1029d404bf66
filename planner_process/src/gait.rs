//! The walking target from a `gait_reference` file (issue 17): the recorded gait that the
//! planner tracks instead of the stand when `gait-reference` names one.
//!
//! The file's layout is the `Trajectory` topic's (the SDK chart), as is [`planner::Gait`]'s;
//! this module only moves the numbers across and refuses a file recorded with another knot
//! interval than the planner's Δ (a gait is tracked knot for knot).

use gait_reference::format::{ContactKind, GaitReference};
use planner::{Gait, GaitEvent, GaitKnot};
use std::path::Path;

/// Why a gait file cannot be the planner's target.
#[derive(Debug, thiserror::Error)]
pub enum GaitFileError {
    /// Not a valid reference file.
    #[error("{path}: {err}")]
    Format {
        /// The file.
        path: String,
        /// Why.
        err: gait_reference::format::FormatError,
    },
    /// A valid file that does not fit the planner.
    #[error("{path}: {why}")]
    Mismatch {
        /// The file.
        path: String,
        /// Why.
        why: String,
    },
}

fn array<const N: usize>(v: &[f64]) -> [f64; N] {
    std::array::from_fn(|i| v[i])
}

/// Reads `path` and converts it for a planner with knot interval `knot_dt` (s).
pub fn load(path: &Path, knot_dt: f64) -> Result<Gait, GaitFileError> {
    let name = path.display().to_string();
    let r = GaitReference::read(path).map_err(|err| GaitFileError::Format { path: name.clone(), err })?;
    from_reference(&r, knot_dt).map_err(|why| GaitFileError::Mismatch { path: name, why })
}

/// Converts a (validated) reference.
pub fn from_reference(r: &GaitReference, knot_dt: f64) -> Result<Gait, String> {
    if (r.meta.knot_dt - knot_dt).abs() > 1e-9 {
        return Err(format!("recorded with knots of {} s; the planner's knot interval is {knot_dt} s", r.meta.knot_dt));
    }
    let knots = r.knots.iter().map(|k| GaitKnot { q: array(&k.q), v: array(&k.v), u: array(&k.u), mask: k.mask, grf: k.grf }).collect();
    let mut events = Vec::new();
    for k in &r.knots {
        let mut mask = k.mask;
        for e in &k.events {
            let bit = 1u8 << e.foot;
            let to = match e.kind {
                ContactKind::Touchdown => mask | bit,
                ContactKind::Liftoff => mask & !bit,
            };
            // `e.t` is the raw contact change; the debounced mask (the planner's mode) changes at
            // confirmation, inside knot k, up to the debounce earlier: keep the event in its knot.
            let t = e.t.max(k.t);
            events.push(GaitEvent {
                knot: k.k as usize,
                t,
                from: mask,
                to,
                q_minus: array(&e.q_minus),
                v_minus: array(&e.v_minus),
                q_plus: array(&e.q_plus),
                v_plus: array(&e.v_plus),
            });
            mask = to;
        }
    }
    let gait = Gait { dt: knot_dt, knots, events, terminal: (array(&r.terminal.q), array(&r.terminal.v)), hold_u: r.meta.hold_u };
    gait.validate().map_err(|e| e.to_string())?;
    Ok(gait)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../gait_reference/refs/trot_0p2.json")
    }

    #[test]
    fn the_shipped_trot_converts_with_its_events_chained() {
        let g = load(&shipped(), 0.01).unwrap();
        assert_eq!(g.knots.len(), 1000);
        assert!(g.events.len() > 150, "{} events in a 10 s trot", g.events.len());
        assert_eq!(g.knots[0].mask, 0b1111);
    }

    #[test]
    fn another_knot_interval_is_refused_by_name() {
        let e = load(&shipped(), 0.02).unwrap_err().to_string();
        assert!(e.contains("0.01 s") && e.contains("trot_0p2.json"), "{e}");
    }
}
