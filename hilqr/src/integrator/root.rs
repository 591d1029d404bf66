//! Bracketed root finding for event location: the Illinois variant of regula falsi.
//!
//! Given f(a) > 0 ≥ f(b), returns a bracket [a, b] of width ≤ `tol` that still satisfies
//! f(a) > 0 ≥ f(b). The event is placed at `b`, the side where the guard has been crossed, so
//! that the post-event state never re-triggers the guard it just left.

/// The result of a bracketed search: the final bracket and the number of evaluations.
#[derive(Clone, Copy, Debug)]
pub struct Bracket {
    /// Last point with f > 0.
    pub a: f64,
    /// First point with f ≤ 0 (the event time).
    pub b: f64,
    /// f(b).
    pub fb: f64,
    /// Function evaluations used.
    pub evaluations: usize,
}

/// Illinois root finding on a bracket with f(a) = `fa` > 0 and f(b) = `fb` ≤ 0.
pub fn illinois(mut f: impl FnMut(f64) -> f64, mut a: f64, mut fa: f64, mut b: f64, mut fb: f64, tol: f64, max_iter: usize) -> Bracket {
    let mut side = 0i8;
    let mut evaluations = 0;
    for _ in 0..max_iter {
        if (b - a).abs() <= tol || fb == 0.0 {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        // Keep the new point strictly inside the bracket (guards against flat f).
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        evaluations += 1;
        if fc > 0.0 {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
        // Once the secant has stalled, bisect to guarantee the bracket shrinks.
        if evaluations % 8 == 0 {
            let m = 0.5 * (a + b);
            let fm = f(m);
            evaluations += 1;
            if fm > 0.0 {
                a = m;
                fa = fm;
            } else {
                b = m;
                fb = fm;
            }
        }
    }
    Bracket { a, b, fb, evaluations }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn illinois_finds_the_crossing_and_keeps_the_crossed_side() {
        let f = |t: f64| 1.0 - t * t; // root at 1, positive before
        let r = illinois(f, 0.0, 1.0, 2.0, -3.0, 1e-12, 200);
        assert!((r.b - 1.0).abs() < 1e-11);
        assert!(f(r.b) <= 0.0);
        assert!(f(r.a) > 0.0);
    }
}
