//! The paper's push times (Sec. VI-B): "four when each foot is in swing when getting up to speed
//! and the other four when the gait is in steady state", read off the gait reference's phase
//! table (`gait_reference/refs/trot_0p2.json`, `meta.swing_schedule`).
//!
//! The rule, per phase (accelerating: from the first swing until the ramp reaches its speed;
//! steady: from [`STEADY_FROM_S`]), for each foot in SDK order (FR, FL, RR, RL): the mid-swing time
//! of that foot's first swing in the phase that no earlier push of the phase falls in. A trot
//! swings diagonal pairs together (FR+RL, FL+RR), so the first swings of FR and RL are one and the
//! same interval; taken literally, "each foot's first swing" would push twice at the same time.
//! The second foot of a pair therefore takes its pair's next swing, which gives four distinct
//! times per phase, each with one diagonal pair in swing.
//!
//! **Time base.** The reference's time is its controller's: t = 0 at the first estimate. In the
//! stack, the baselines' gait clock also starts at their first estimate, and that estimate is the
//! bridge's first tick at robot time 1 ms (measured: the first `Trajectory` of a `convex_walk` run
//! has `t0_robot_s` = 0.001, and its ground-truth feet lift off at 0.502-0.504 s where the
//! reference's schedule says 0.5 s). Scenario (robot) time = reference time +
//! [`GAIT_CLOCK_OFFSET_S`]; the integration test re-measures it on a real trial.

use serde::Deserialize;
use std::path::Path;

/// Robot time of the baselines' first estimate, s: scenario time = reference time + this.
pub const GAIT_CLOCK_OFFSET_S: f64 = 0.001;

/// Start of the steady phase for the steady-state pushes, reference time, s (the ramp ends at
/// 1.5 s; by 3 s the forward speed has settled).
pub const STEADY_FROM_S: f64 = 3.0;

/// Feet in SDK order, as the schedule lists them.
pub const FOOT_NAMES: [&str; 4] = ["FR", "FL", "RR", "RL"];

/// The part of the reference the push times come from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct GaitTiming {
    /// Scheduled swing intervals per foot (SDK order), reference time, s.
    pub swing_schedule: Vec<Vec<[f64; 2]>>,
    /// Standing time before the first step, s.
    pub start_s: f64,
    /// Forward speed the ramp reaches, m/s.
    pub speed_mps: f64,
    /// Ramp acceleration, m/s².
    pub accel_mps2: f64,
}

#[derive(Deserialize)]
struct RefFile {
    meta: RefMeta,
}

#[derive(Deserialize)]
struct RefMeta {
    swing_schedule: Vec<Vec<[f64; 2]>>,
    gait: RefGait,
}

#[derive(Deserialize)]
#[serde(rename_all = "kebab-case")]
struct RefGait {
    start_s: f64,
    speed_mps: f64,
    accel_mps2: f64,
}

impl GaitTiming {
    /// From the reference file's JSON text (only `meta.swing_schedule` and `meta.gait` are read).
    pub fn from_reference_json(text: &str) -> Result<Self, String> {
        let f: RefFile = serde_json::from_str(text).map_err(|e| format!("gait reference: {e}"))?;
        if f.meta.swing_schedule.len() != 4 {
            return Err(format!("gait reference: swing_schedule has {} feet, not 4", f.meta.swing_schedule.len()));
        }
        let g = f.meta.gait;
        Ok(Self { swing_schedule: f.meta.swing_schedule, start_s: g.start_s, speed_mps: g.speed_mps, accel_mps2: g.accel_mps2 })
    }

    /// From the reference file.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::from_reference_json(&text)
    }

    /// Reference time at which the speed ramp reaches its speed, s.
    pub fn ramp_end_s(&self) -> f64 {
        self.start_s + self.speed_mps.abs() / self.accel_mps2
    }
}

/// Which part of the walk a push falls in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitPhase {
    /// Getting up to speed.
    Accelerating,
    /// Steady state.
    Steady,
}

/// One push time of the paper's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushTime {
    /// Scenario (robot) time of the push, s, on the simulator's 1 ms grid.
    pub at_s: f64,
    /// The foot whose swing it is (SDK index); its diagonal partner swings too.
    pub foot: usize,
    /// The swing interval, reference time, s.
    pub swing: [f64; 2],
    /// Accelerating or steady.
    pub phase: GaitPhase,
}

impl PushTime {
    /// "FL+RR swing (accelerating)": which feet are in swing at the push, from the schedule.
    pub fn label(&self, timing: &GaitTiming) -> String {
        let t = self.at_s - GAIT_CLOCK_OFFSET_S;
        let feet: Vec<&str> = (0..4).filter(|&f| timing.swing_schedule[f].iter().any(|s| s[0] <= t && t < s[1])).map(|f| FOOT_NAMES[f]).collect();
        let phase = match self.phase {
            GaitPhase::Accelerating => "accelerating",
            GaitPhase::Steady => "steady",
        };
        format!("{} swing ({phase})", feet.join("+"))
    }
}

/// Rounds a time to the simulator's 1 ms tick.
pub fn on_tick(t_s: f64) -> f64 {
    (t_s * 1000.0).round() / 1000.0
}

/// The eight push times of the paper's rule (see the module docs), in time order.
pub fn paper_push_times(timing: &GaitTiming) -> Result<Vec<PushTime>, String> {
    let first_swing = timing.swing_schedule.iter().flatten().map(|s| s[0]).fold(f64::INFINITY, f64::min);
    if !first_swing.is_finite() {
        return Err("gait reference: the swing schedule is empty".into());
    }
    let ramp_end = timing.ramp_end_s();
    let mut out = Vec::with_capacity(8);
    for (phase, from, until) in [(GaitPhase::Accelerating, first_swing, ramp_end), (GaitPhase::Steady, STEADY_FROM_S, f64::INFINITY)] {
        let mut taken: Vec<f64> = Vec::new();
        for (foot, swings) in timing.swing_schedule.iter().enumerate() {
            let swing = swings
                .iter()
                .find(|s| s[0] >= from - 1e-9 && !taken.iter().any(|&t| s[0] <= t && t < s[1]))
                .ok_or_else(|| format!("foot {} has no free swing after {from} s", FOOT_NAMES[foot]))?;
            let mid = 0.5 * (swing[0] + swing[1]);
            if mid >= until {
                return Err(format!(
                    "foot {}'s first free swing in the {phase:?} phase is at {mid:.3} s, after the ramp ends ({until:.3} s)",
                    FOOT_NAMES[foot]
                ));
            }
            taken.push(mid);
            out.push(PushTime { at_s: on_tick(mid + GAIT_CLOCK_OFFSET_S), foot, swing: *swing, phase });
        }
    }
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped reference: the same file the sweep reads.
    fn shipped() -> GaitTiming {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../gait_reference/refs/trot_0p2.json");
        GaitTiming::load(&path).unwrap()
    }

    #[test]
    fn the_shipped_trot_gives_four_accelerating_and_four_steady_mid_swing_times() {
        let timing = shipped();
        assert!((timing.ramp_end_s() - 1.5).abs() < 1e-12, "{}", timing.ramp_end_s());
        let pushes = paper_push_times(&timing).unwrap();
        let at: Vec<f64> = pushes.iter().map(|p| p.at_s).collect();
        assert_eq!(at, [0.601, 0.801, 1.001, 1.201, 3.201, 3.401, 3.601, 3.801]);
        let feet: Vec<&str> = pushes.iter().map(|p| FOOT_NAMES[p.foot]).collect();
        assert_eq!(feet, ["FL", "FR", "RR", "RL", "FR", "FL", "RL", "RR"]);
        for p in &pushes {
            // Every push lands in the middle of its foot's swing, within the right phase.
            let t = p.at_s - GAIT_CLOCK_OFFSET_S;
            assert!(p.swing[0] < t && t < p.swing[1], "{p:?}");
            assert!(((p.swing[0] + p.swing[1]) / 2.0 - t).abs() < 1e-3, "{p:?}");
            assert_eq!(p.phase == GaitPhase::Accelerating, t < timing.ramp_end_s(), "{p:?}");
            // Exactly one diagonal pair is in swing, and it includes the push's foot.
            let label = p.label(&timing);
            assert!(label.contains(FOOT_NAMES[p.foot]) && label.matches('+').count() == 1, "{label}");
        }
        // Each foot is pushed in swing once per phase.
        for phase in [GaitPhase::Accelerating, GaitPhase::Steady] {
            let mut f: Vec<usize> = pushes.iter().filter(|p| p.phase == phase).map(|p| p.foot).collect();
            f.sort_unstable();
            assert_eq!(f, [0, 1, 2, 3]);
        }
    }

    #[test]
    fn a_schedule_that_cannot_fit_the_ramp_is_refused() {
        // One swing per foot before the ramp ends: the paired feet find no free swing in time.
        let timing = GaitTiming {
            swing_schedule: vec![vec![[0.5, 0.7], [3.1, 3.3]], vec![[0.5, 0.7], [3.3, 3.5]], vec![[0.7, 0.9], [3.5, 3.7]], vec![[0.7, 0.9], [3.7, 3.9]]],
            start_s: 0.5,
            speed_mps: 0.2,
            accel_mps2: 0.2,
        };
        let e = paper_push_times(&timing).unwrap_err();
        assert!(e.contains("FL"), "{e}");
    }

    #[test]
    fn the_file_format_is_read_from_the_meta_only() {
        let text = r#"{"meta": {"swing_schedule": [[[0.5, 0.7]], [[0.7, 0.9]], [[0.9, 1.1]], [[1.1, 1.3]]],
            "gait": {"period-s": 0.4, "start-s": 0.5, "speed-mps": 0.2, "accel-mps2": 0.2}, "other": 1}, "knots": []}"#;
        let t = GaitTiming::from_reference_json(text).unwrap();
        assert_eq!(t.swing_schedule[3], vec![[1.1, 1.3]]);
        assert!(GaitTiming::from_reference_json(r#"{"meta": {"swing_schedule": [], "gait": {"start-s": 0, "speed-mps": 0, "accel-mps2": 1}}}"#).is_err());
    }
}
