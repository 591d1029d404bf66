//! A deliberately mismatched plant: randomised body masses and ground friction.

use dynamics::spatial::Inertia;
use dynamics::Model;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::ScenarioError;

/// Randomisation of the plant, drawn once from the scenario's seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct Randomize {
    /// Each body's mass and rotational inertia are scaled by U[1 − s, 1 + s] (centres of mass
    /// kept). Default 0.1.
    pub mass_scale: f64,
    /// Friction coefficient μ ~ U[lo, hi] (replaces `plant.contact.friction`). Default [0.5, 1.0].
    pub friction: [f64; 2],
}

impl Default for Randomize {
    fn default() -> Self {
        Self { mass_scale: 0.1, friction: [0.5, 1.0] }
    }
}

impl Randomize {
    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        let [lo, hi] = self.friction;
        if !(self.mass_scale.is_finite() && (0.0..0.9).contains(&self.mass_scale)) {
            return Err(ScenarioError::Invalid { field: "randomize.mass-scale".into(), why: "must be in [0, 0.9)".into() });
        }
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
            return Err(ScenarioError::Invalid { field: "randomize.friction".into(), why: "must be [lo, hi] with 0 ≤ lo ≤ hi".into() });
        }
        Ok(())
    }

    /// The randomised copy of `model` and the friction coefficient.
    pub fn apply(&self, model: &Model, rng: &mut ChaCha8Rng) -> (Model, f64) {
        let mut m = model.clone();
        for y in m.body_inertia.iter_mut() {
            let s = 1.0 + rng.random_range(-1.0..=1.0) * self.mass_scale;
            *y = Inertia::new(y.mass * s, y.com, y.rotational * s);
        }
        let [lo, hi] = self.friction;
        let mu = if hi > lo { rng.random_range(lo..=hi) } else { lo };
        (m, mu)
    }
}
