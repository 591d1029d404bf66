//! Trot scheduler: stand until `start_s`, then a periodic offset/duration gait (MIT's
//! `OffsetDurationGait` in continuous time), with a forward-speed command ramped from zero.
//!
//! Leg i's local phase is φ_i = frac((t − start)/period − offset_i). φ_i < duty is stance (its
//! progress φ_i / duty), the rest is swing (progress (φ_i − duty)/(1 − duty)). Legs are SDK
//! order (FR, FL, RR, RL); the trot pairs FR+RL (offset 0) and FL+RR (offset ½).

/// Gait settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitSettings {
    /// Gait period, s.
    pub period_s: f64,
    /// Stance fraction of the period.
    pub duty: f64,
    /// Phase offset per leg (SDK order), fraction of the period.
    pub offsets: [f64; 4],
    /// Time at which stepping starts (standing before), s.
    pub start_s: f64,
    /// Commanded forward speed, m/s (body x).
    pub speed_mps: f64,
    /// Acceleration of the speed ramp after the start, m/s².
    pub accel_mps2: f64,
}

impl Default for GaitSettings {
    /// A1 trot: 0.4 s period at 50 % duty (unitree_guide's walking trot), stand 0.5 s, then
    /// ramp at 0.2 m/s² to 0.2 m/s.
    fn default() -> Self {
        Self { period_s: 0.4, duty: 0.5, offsets: [0.0, 0.5, 0.5, 0.0], start_s: 0.5, speed_mps: 0.2, accel_mps2: 0.2 }
    }
}

/// What one leg does at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegPhase {
    /// On the ground; progress through stance in [0, 1).
    Stance(f64),
    /// In the air; progress through swing in [0, 1).
    Swing(f64),
}

impl LegPhase {
    /// Whether the leg is scheduled on the ground.
    pub fn is_stance(self) -> bool {
        matches!(self, LegPhase::Stance(_))
    }
}

/// The scheduler (stateless: every query is a function of time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gait {
    /// Settings.
    pub s: GaitSettings,
}

impl Gait {
    /// A gait with settings `s`.
    pub fn new(s: GaitSettings) -> Self {
        Self { s }
    }

    /// Stance duration, s.
    pub fn stance_s(&self) -> f64 {
        self.s.duty * self.s.period_s
    }

    /// Swing duration, s.
    pub fn swing_s(&self) -> f64 {
        (1.0 - self.s.duty) * self.s.period_s
    }

    /// Leg `leg`'s phase at time `t`; all legs stand before the start.
    pub fn leg(&self, leg: usize, t: f64) -> LegPhase {
        if t < self.s.start_s {
            return LegPhase::Stance(0.0);
        }
        let cycles = (t - self.s.start_s) / self.s.period_s - self.s.offsets[leg];
        let phi = cycles - cycles.floor();
        if phi < self.s.duty {
            LegPhase::Stance(phi / self.s.duty)
        } else {
            LegPhase::Swing((phi - self.s.duty) / (1.0 - self.s.duty))
        }
    }

    /// Scheduled stance mask at `t` (bit i = SDK leg i).
    pub fn stance_mask(&self, t: f64) -> u8 {
        (0..4).fold(0, |m, i| if self.leg(i, t).is_stance() { m | 1 << i } else { m })
    }

    /// Seconds of swing left for leg `leg` at `t` (0 in stance).
    pub fn swing_left_s(&self, leg: usize, t: f64) -> f64 {
        match self.leg(leg, t) {
            LegPhase::Swing(p) => (1.0 - p) * self.swing_s(),
            LegPhase::Stance(_) => 0.0,
        }
    }

    /// Commanded forward speed at `t`: 0 before the start, then a ramp to `speed_mps`.
    pub fn speed(&self, t: f64) -> f64 {
        let ramp = (t - self.s.start_s).max(0.0) * self.s.accel_mps2;
        ramp.min(self.s.speed_mps.abs()) * self.s.speed_mps.signum()
    }

    /// Forward distance the command has covered by `t` (the integral of [`Gait::speed`]), m.
    pub fn distance(&self, t: f64) -> f64 {
        let tau = (t - self.s.start_s).max(0.0);
        let v = self.s.speed_mps.abs();
        if self.s.accel_mps2 <= 0.0 {
            return 0.0;
        }
        let t_ramp = v / self.s.accel_mps2;
        let d = if tau < t_ramp { 0.5 * self.s.accel_mps2 * tau * tau } else { 0.5 * v * t_ramp + v * (tau - t_ramp) };
        d * self.s.speed_mps.signum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trot_phases_pair_the_diagonals_and_split_the_period() {
        let g = Gait::new(GaitSettings::default());
        // Standing before the start.
        assert_eq!(g.stance_mask(0.2), 0b1111);
        // Right after the start: FR + RL stand at progress 0, FL + RR swing at progress 0.
        let t = 0.5 + 1e-9;
        assert!(matches!(g.leg(0, t), LegPhase::Stance(p) if p < 1e-6));
        assert!(matches!(g.leg(1, t), LegPhase::Swing(p) if p < 1e-6));
        assert_eq!(g.stance_mask(t), 0b1001);
        // A quarter period in: stance progress ½ for FR, swing progress ½ for FL.
        let t = 0.5 + 0.1;
        match (g.leg(0, t), g.leg(1, t)) {
            (LegPhase::Stance(a), LegPhase::Swing(b)) => assert!((a - 0.5).abs() < 1e-9 && (b - 0.5).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        // Half a period in, the pairs have swapped; a whole period later it repeats.
        assert_eq!(g.stance_mask(0.5 + 0.2 + 1e-9), 0b0110);
        assert_eq!(g.stance_mask(0.5 + 0.4 + 0.05), g.stance_mask(0.5 + 0.05));
        // Swing time left at FL's swing progress ½: half of a 0.2 s swing.
        assert!((g.swing_left_s(1, 0.6) - 0.1).abs() < 1e-9);
        // Any instant: exactly two legs stand in a 50 % trot.
        for k in 0..400 {
            let t = 0.5 + k as f64 * 0.00731;
            assert_eq!(g.stance_mask(t).count_ones(), 2, "t = {t}");
        }
    }

    #[test]
    fn duty_sets_stance_and_swing_durations() {
        let g = Gait::new(GaitSettings { duty: 0.6, period_s: 0.5, ..Default::default() });
        assert!((g.stance_s() - 0.3).abs() < 1e-12 && (g.swing_s() - 0.2).abs() < 1e-12);
        // Leg 0 stands for 0.3 s from the start, then swings.
        assert!(g.leg(0, 0.5 + 0.299).is_stance() && !g.leg(0, 0.5 + 0.301).is_stance());
    }

    #[test]
    fn speed_ramps_and_distance_integrates_it() {
        let g = Gait::new(GaitSettings::default());
        assert_eq!(g.speed(0.3), 0.0);
        assert!((g.speed(1.0) - 0.1).abs() < 1e-12);
        assert!((g.speed(5.0) - 0.2).abs() < 1e-12);
        // Numerical integral of the speed matches the closed form.
        let (mut d, dt) = (0.0, 1e-4);
        for k in 0..40_000 {
            d += g.speed((k as f64 + 0.5) * dt) * dt;
        }
        assert!((d - g.distance(4.0)).abs() < 1e-6, "{d} vs {}", g.distance(4.0));
    }
}
