//! Scenarios: what happens to the simulated robot and when, as first-class inputs.
//!
//! A scenario is a TOML file (all keys kebab-case, all optional except where noted):
//!
//! ```toml
//! name = "lateral push 1.0 m/s"
//! duration-s = 6.0          # scenario end (robot time), s
//! seed = 7                  # noise and plant randomisation
//! input-delay-s = 0.010     # commands act this much later (the real A1 has ~10 ms)
//!
//! [initial]                 # where the robot starts
//! joints = [0.0, 0.9, -1.8, 0.0, 0.9, -1.8, 0.0, 0.9, -1.8, 0.0, 0.9, -1.8]  # SDK order
//! height-m = 0.0            # lowest foot above the ground
//!
//! [plant]                   # any SimParams key, e.g.
//! contact = { friction = 0.8 }
//!
//! [noise]                   # sensor noise (see NoiseProfile for the default profile)
//! enabled = true
//!
//! [randomize]               # a deliberately mismatched plant
//! mass-scale = 0.1          # every body's mass and inertia × U[0.9, 1.1]
//! friction = [0.5, 1.0]     # μ ~ U[0.5, 1.0]
//!
//! [[push]]                  # base velocity change, world frame
//! time-s = 2.0
//! speed-mps = 1.0
//! direction = [0.0, 1.0, 0.0]
//!
//! [[motor-block]]           # motors give no torque for a while
//! time-s = 4.0
//! duration-s = 0.150
//! ```
//!
//! The scenario ends with success when the robot has not fallen at its end, by the stack's one
//! fall rule ([`robot::fall`]).

mod noise;
mod plant;
mod runner;

pub use noise::{NoiseProfile, SensorReading};
pub use plant::Randomize;
pub use runner::{FiredEvent, ScenarioRunner, TickOutput, MAX_EVENTS_PER_TICK};

use serde::{Deserialize, Serialize};

use crate::params::SimParams;

/// Why a scenario could not be loaded or started.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The TOML did not parse (the message names the key and line).
    #[error("scenario does not parse: {0}")]
    Parse(String),
    /// A value is out of range.
    #[error("scenario field `{field}` is invalid: {why}")]
    Invalid {
        /// The key.
        field: String,
        /// The rule it breaks.
        why: String,
    },
    /// The simulator refused the plant.
    #[error(transparent)]
    Sim(#[from] crate::simulator::SimError),
}

/// A scenario (see the module docs for the file format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct Scenario {
    /// Human-readable name.
    pub name: String,
    /// The scenario ends at this robot time, s (`None`: runs until stopped).
    pub duration_s: Option<f64>,
    /// Seed of the noise and the plant randomisation.
    pub seed: u64,
    /// Commands take effect this much later, s (rounded to whole steps).
    pub input_delay_s: f64,
    /// Initial state.
    pub initial: Initial,
    /// Simulator parameters of the plant.
    pub plant: SimParams,
    /// Sensor noise.
    pub noise: NoiseProfile,
    /// Plant randomisation (off unless given).
    pub randomize: Option<Randomize>,
    /// Base velocity pushes.
    pub push: Vec<Push>,
    /// Motor blocks.
    pub motor_block: Vec<MotorBlock>,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: "stand".into(),
            duration_s: None,
            seed: 0,
            input_delay_s: 0.0,
            initial: Initial::default(),
            plant: SimParams::default(),
            noise: NoiseProfile::default(),
            randomize: None,
            push: Vec::new(),
            motor_block: Vec::new(),
        }
    }
}

/// Initial state: a joint pose with the lowest foot at a height above the ground, at rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct Initial {
    /// Joint angles, SDK order, rad. Default [`robot::STAND_POSE`].
    pub joints: [f64; robot::NUM_MOTORS],
    /// Lowest foot above the ground, m. Default 0 (standing on the ground).
    pub height_m: f64,
}

impl Default for Initial {
    fn default() -> Self {
        Self { joints: robot::STAND_POSE, height_m: 0.0 }
    }
}

/// An instantaneous change of the base's linear velocity (world frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Push {
    /// Robot time, s.
    pub time_s: f64,
    /// Magnitude of the velocity change, m/s (the paper pushes 1.0 and 1.5 laterally).
    pub speed_mps: f64,
    /// Direction in the world frame (normalised on load). Default +y (lateral, to the left).
    #[serde(default = "lateral")]
    pub direction: [f64; 3],
}

fn lateral() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

impl Push {
    /// The velocity change, world frame, m/s.
    pub fn delta_v(&self) -> [f64; 3] {
        let n = self.direction.iter().map(|x| x * x).sum::<f64>().sqrt();
        std::array::from_fn(|i| self.speed_mps * self.direction[i] / n)
    }
}

/// Motor commands blocked: every motor gives zero torque for the window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct MotorBlock {
    /// Robot time of the start, s.
    pub time_s: f64,
    /// Length, s (the paper blocks 150 ms).
    pub duration_s: f64,
}


impl Scenario {
    /// Parses and checks a scenario file's text.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks every range.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let bad = |field: &str, why: &str| Err(ScenarioError::Invalid { field: field.into(), why: why.into() });
        self.plant.validate().map_err(|e| ScenarioError::Invalid { field: format!("plant.{}", e.name), why: e.why.into() })?;
        if let Some(d) = self.duration_s {
            if !(d.is_finite() && d > 0.0) {
                return bad("duration-s", "must be > 0");
            }
        }
        if !(self.input_delay_s.is_finite() && (0.0..=1.0).contains(&self.input_delay_s)) {
            return bad("input-delay-s", "must be in [0, 1] s");
        }
        if !(self.initial.joints.iter().all(|x| x.is_finite()) && self.initial.height_m.is_finite() && self.initial.height_m >= 0.0) {
            return bad("initial", "joints must be finite and height-m ≥ 0");
        }
        self.noise.validate()?;
        if let Some(r) = &self.randomize {
            r.validate()?;
        }
        for (i, p) in self.push.iter().enumerate() {
            let n = p.direction.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(p.time_s.is_finite() && p.time_s >= 0.0 && p.speed_mps.is_finite() && n.is_finite() && n > 1e-9) {
                return bad(&format!("push[{i}]"), "needs time-s ≥ 0, a finite speed and a non-zero direction");
            }
        }
        for (i, b) in self.motor_block.iter().enumerate() {
            if !(b.time_s.is_finite() && b.time_s >= 0.0 && b.duration_s.is_finite() && b.duration_s > 0.0) {
                return bad(&format!("motor-block[{i}]"), "needs time-s ≥ 0 and duration-s > 0");
            }
        }
        Ok(())
    }

    /// Input delay in whole steps.
    pub fn delay_steps(&self) -> usize {
        (self.input_delay_s / self.plant.dt).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_file_keeps_defaults_and_unknown_keys_are_named() {
        let s = Scenario::from_toml("duration-s = 2.0\n[[push]]\ntime-s = 1.0\nspeed-mps = 1.5\n").unwrap();
        assert_eq!(s.duration_s, Some(2.0));
        assert_eq!(s.push[0].delta_v(), [0.0, 1.5, 0.0]);
        assert_eq!(s.plant, SimParams::default());
        let e = Scenario::from_toml("bogus = 1\n").unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        let e = Scenario::from_toml("[[motor-block]]\ntime-s = 1.0\nduration-s = -0.1\n").unwrap_err();
        assert!(e.to_string().contains("motor-block[0]"), "{e}");
    }
}
