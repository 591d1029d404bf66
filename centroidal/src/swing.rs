//! Footholds (Raibert heuristic plus the capture-point term) and swing-foot trajectories.

use nalgebra::Vector3;

/// Foothold settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootholdSettings {
    /// Gain of the capture-point term on the velocity error, s (√(h/g) for the LIP).
    pub capture_gain_s: f64,
    /// Largest horizontal offset from the nominal foothold, m.
    pub max_offset_m: f64,
    /// Swing apex height above the straight line, m.
    pub height_m: f64,
}

impl Default for FootholdSettings {
    fn default() -> Self {
        // √(0.27/9.81) ≈ 0.166 s: the capture point of a 0.27 m inverted pendulum.
        Self { capture_gain_s: (0.27f64 / robot::GRAVITY).sqrt(), max_offset_m: 0.15, height_m: 0.08 }
    }
}

/// Where a swing foot lands (world, z = ground):
///
/// `nominal + v_des·t_left + v·T_stance/2 + k (v − v_des)`, horizontal only.
///
/// - `nominal_now`: the foot's nominal standing point under the robot now (world xy);
/// - `v`, `v_des`: measured and commanded base velocity (world, horizontal part used);
/// - `t_left`: swing time left; `t_stance`: stance duration.
///
/// The first two terms carry the hip to where it will be at touchdown; the Raibert term
/// centres the stance under the hip; the capture-point term steps toward where the body's
/// momentum would carry a linear inverted pendulum to rest relative to the command.
pub fn foothold(
    s: &FootholdSettings,
    nominal_now: &Vector3<f64>,
    v: &Vector3<f64>,
    v_des: &Vector3<f64>,
    t_left: f64,
    t_stance: f64,
    ground_z: f64,
) -> Vector3<f64> {
    let mut off = v_des * t_left + v * (0.5 * t_stance) + (v - v_des) * s.capture_gain_s;
    off.z = 0.0;
    // Clamp the part beyond the hip's own travel, so a large push cannot ask for a wild step.
    let travel = v_des * t_left;
    for a in 0..2 {
        off[a] = travel[a] + (off[a] - travel[a]).clamp(-s.max_offset_m, s.max_offset_m);
    }
    Vector3::new(nominal_now.x + off.x, nominal_now.y + off.y, ground_z)
}

/// A point of a swing trajectory: position, velocity, acceleration (world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingPoint {
    /// Position, m.
    pub p: Vector3<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Acceleration, m/s².
    pub a: Vector3<f64>,
}

/// Smoothstep y0 + (3s² − 2s³)(y1 − y0) and its first two derivatives in s.
fn smoothstep(y0: f64, y1: f64, s: f64) -> (f64, f64, f64) {
    let d = y1 - y0;
    (y0 + (3.0 * s * s - 2.0 * s * s * s) * d, (6.0 * s - 6.0 * s * s) * d, (6.0 - 12.0 * s) * d)
}

/// The swing from `start` to `end` at progress `s` ∈ [0, 1] of a swing lasting `duration`:
/// horizontal smoothstep over the whole swing; z rises by `height` above the higher end in the
/// first half and comes down in the second (MIT's FootSwingTrajectory form; zero velocity at
/// lift-off, apex and touchdown).
pub fn swing_point(start: &Vector3<f64>, end: &Vector3<f64>, height: f64, s: f64, duration: f64) -> SwingPoint {
    let s = s.clamp(0.0, 1.0);
    let t = duration.max(1e-3);
    let mut p = Vector3::zeros();
    let mut v = Vector3::zeros();
    let mut a = Vector3::zeros();
    for k in 0..2 {
        let (y, dy, ddy) = smoothstep(start[k], end[k], s);
        p[k] = y;
        v[k] = dy / t;
        a[k] = ddy / (t * t);
    }
    let apex = start.z.max(end.z) + height;
    // Each half lasts t/2, so the half's progress 2s (or 2s − 1) advances at 2/t.
    let (y, dy, ddy) = if s < 0.5 { smoothstep(start.z, apex, 2.0 * s) } else { smoothstep(apex, end.z, 2.0 * s - 1.0) };
    p.z = y;
    v.z = 2.0 * dy / t;
    a.z = 4.0 * ddy / (t * t);
    SwingPoint { p, v, a }
}

/// The lift-off point of a swing already under way: the foot is at `now` at progress `s` of a
/// swing ending at `end`. Horizontally the start that puts [`swing_point`] at `now` (late in the
/// swing, where that start would lie far behind, the extrapolation is capped at 10 times the
/// distance left); vertically the ground, `end.z` (a swing lifts off from where it lands), so the
/// height profile is the nominal one a controller on the same gait clock was flying.
pub fn swing_start_under_way(now: &Vector3<f64>, end: &Vector3<f64>, s: f64) -> Vector3<f64> {
    let (sigma, _, _) = smoothstep(0.0, 1.0, s.clamp(0.0, 1.0));
    let back = sigma / (1.0 - sigma).max(0.1);
    Vector3::new(now.x + back * (now.x - end.x), now.y + back * (now.y - end.y), end.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swing_starts_peaks_and_lands_at_rest() {
        let (a, b) = (Vector3::new(0.0, 0.0, 0.02), Vector3::new(0.1, 0.02, 0.02));
        let p0 = swing_point(&a, &b, 0.08, 0.0, 0.2);
        let pm = swing_point(&a, &b, 0.08, 0.5, 0.2);
        let p1 = swing_point(&a, &b, 0.08, 1.0, 0.2);
        assert!((p0.p - a).norm() < 1e-12 && (p1.p - b).norm() < 1e-12);
        assert!((pm.p.z - 0.10).abs() < 1e-12 && (pm.p.x - 0.05).abs() < 1e-12);
        assert!(p0.v.norm() < 1e-12 && p1.v.norm() < 1e-12 && pm.v.z.abs() < 1e-12);
        // The analytic velocity is the derivative of the position.
        let (s, h) = (0.3, 1e-6);
        let d = (swing_point(&a, &b, 0.08, s + h, 0.2).p - swing_point(&a, &b, 0.08, s - h, 0.2).p) / (2.0 * h * 0.2);
        assert!((d - swing_point(&a, &b, 0.08, s, 0.2).v).norm() < 1e-6);
    }

    #[test]
    fn a_swing_joined_under_way_continues_from_where_the_foot_is() {
        let (a, b) = (Vector3::new(0.0, -0.13, 0.015), Vector3::new(0.1, -0.11, 0.015));
        for s in [0.1, 0.3, 0.5, 0.7] {
            let now = swing_point(&a, &b, 0.08, s, 0.2).p;
            let start = swing_start_under_way(&now, &b, s);
            assert!((start - a).norm() < 1e-12, "s = {s}: {start} vs {a}");
            assert!((swing_point(&start, &b, 0.08, s, 0.2).p - now).norm() < 1e-12);
        }
        // Late in the swing the start is not extrapolated without bound.
        let start = swing_start_under_way(&Vector3::new(0.05, 0.0, 0.05), &Vector3::new(0.1, 0.0, 0.015), 0.99);
        assert!((start.x - 0.05).abs() <= 10.0 * 0.05 + 1e-12 && start.z == 0.015, "{start}");
    }

    #[test]
    fn foothold_adds_raibert_and_capture_terms_and_clamps() {
        let s = FootholdSettings { capture_gain_s: 0.1, max_offset_m: 0.15, height_m: 0.08 };
        let n = Vector3::new(0.2, -0.13, 0.3);
        let f = foothold(&s, &n, &Vector3::new(0.2, 0.1, 0.0), &Vector3::new(0.2, 0.0, 0.0), 0.1, 0.2, 0.0);
        // x: 0.2 + 0.2·0.1 + 0.2·0.1 + 0; y: −0.13 + 0 + 0.1·0.1 + 0.1·0.1.
        assert!((f - Vector3::new(0.24, -0.11, 0.0)).norm() < 1e-12, "{f}");
        let f = foothold(&s, &n, &Vector3::new(0.0, 3.0, 0.0), &Vector3::zeros(), 0.1, 0.2, 0.0);
        assert!((f.y - (-0.13 + 0.15)).abs() < 1e-12);
    }
}
