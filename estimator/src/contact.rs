//! Contact detection from foot force: a probability with hysteresis and a short debounce.
//!
//! p = clamp((F − F₀)/F₁, 0, 1). A leg switches to contact when p ≥ p_on and to swing when
//! p ≤ p_off (hysteresis), and a switch is reported only after it has persisted for the debounce
//! time, measured in robot time (≤ 3 ms, so a touchdown is never reported late by more).

use robot::NUM_LEGS;

use crate::config::ContactConfig;

/// Per-leg detector state.
#[derive(Debug, Clone, Copy, Default)]
struct LegState {
    in_contact: bool,
    /// Robot time at which the raw (hysteresis) state first disagreed with `in_contact`.
    pending_since_ns: Option<u64>,
    probability: f64,
}

/// Contact detector for the four legs.
#[derive(Debug, Clone)]
pub struct ContactDetector {
    cfg: ContactConfig,
    legs: [LegState; NUM_LEGS],
}

impl ContactDetector {
    /// A detector with every leg in swing.
    pub fn new(cfg: ContactConfig) -> Self {
        Self { cfg, legs: [LegState::default(); NUM_LEGS] }
    }

    /// Contact probability of a force, before hysteresis.
    pub fn probability(&self, force_n: f64) -> f64 {
        ((force_n - self.cfg.force_offset_n) / self.cfg.force_ramp_n).clamp(0.0, 1.0)
    }

    /// Feed one sample of foot forces at robot time `t_ns`.
    pub fn update(&mut self, force_n: &[f64; NUM_LEGS], t_ns: u64) {
        let debounce_ns = (self.cfg.debounce_ms * 1e6) as u64;
        for (leg, &f) in self.legs.iter_mut().zip(force_n) {
            let p = ((f - self.cfg.force_offset_n) / self.cfg.force_ramp_n).clamp(0.0, 1.0);
            leg.probability = p;
            let raw = if leg.in_contact { p > self.cfg.off_probability } else { p >= self.cfg.on_probability };
            if raw == leg.in_contact {
                leg.pending_since_ns = None;
                continue;
            }
            let since = *leg.pending_since_ns.get_or_insert(t_ns);
            if t_ns.saturating_sub(since) >= debounce_ns {
                leg.in_contact = raw;
                leg.pending_since_ns = None;
            }
        }
    }

    /// Forget pending (not yet debounced) switches: robot time jumped, so how long they have been
    /// pending is unknown (after a backward jump they would otherwise wait for the old time).
    pub fn restart_debounce(&mut self) {
        for leg in &mut self.legs {
            leg.pending_since_ns = None;
        }
    }

    /// Bit i set: leg i in contact.
    pub fn mask(&self) -> u8 {
        self.legs.iter().enumerate().fold(0, |m, (i, l)| m | ((l.in_contact as u8) << i))
    }

    /// Contact probability per leg (before hysteresis).
    pub fn probabilities(&self) -> [f64; NUM_LEGS] {
        std::array::from_fn(|i| self.legs[i].probability)
    }

    /// Kalman-filter trust per leg: the probability, but zero for a leg the detector says is in swing
    /// (so a lightly loaded swing foot never anchors the estimate).
    pub fn trust(&self) -> [f64; NUM_LEGS] {
        std::array::from_fn(|i| if self.legs[i].in_contact { self.legs[i].probability.max(0.2) } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det() -> ContactDetector {
        ContactDetector::new(ContactConfig::default())
    }

    #[test]
    fn touchdown_is_reported_after_the_debounce_and_not_later() {
        let mut d = det();
        let ms = 1_000_000;
        d.update(&[0.0; 4], 0);
        assert_eq!(d.mask(), 0);
        // Leg 2 loads at t = 1 ms; debounce 2 ms -> reported at the sample of t = 3 ms.
        for t in 1..=2 {
            d.update(&[0.0, 0.0, 60.0, 0.0], t * ms);
            assert_eq!(d.mask(), 0, "t = {t} ms");
        }
        d.update(&[0.0, 0.0, 60.0, 0.0], 3 * ms);
        assert_eq!(d.mask(), 0b0100);
    }

    #[test]
    fn hysteresis_and_debounce_reject_chatter() {
        let mut d = det();
        let ms = 1_000_000;
        for t in 0..5 {
            d.update(&[60.0; 4], t * ms);
        }
        assert_eq!(d.mask(), 0b1111);
        // A force dip to p = 0.33 (between off 0.2 and on 0.5) keeps contact (hysteresis) ...
        d.update(&[10.0; 4], 5 * ms);
        assert_eq!(d.mask(), 0b1111);
        // ... and a 1 ms spike to zero is shorter than the debounce.
        d.update(&[0.0; 4], 6 * ms);
        d.update(&[60.0; 4], 7 * ms);
        assert_eq!(d.mask(), 0b1111);
        // A sustained unload is reported after the debounce.
        for t in 8..=10 {
            d.update(&[0.0; 4], t * ms);
        }
        assert_eq!(d.mask(), 0);
        assert_eq!(d.trust(), [0.0; 4]);
    }

    #[test]
    fn probability_ramps_between_offset_and_ramp() {
        let d = det();
        assert_eq!(d.probability(4.0), 0.0);
        assert!((d.probability(12.5) - 0.5).abs() < 1e-12);
        assert_eq!(d.probability(100.0), 1.0);
    }
}
