//! The bridge's configuration (TOML, kebab-case, every key optional; `--print-config` shows it).

use serde::{Deserialize, Serialize};

/// How robot time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ClockMode {
    /// Wall-clock paced: one tick per period, whatever the controller does.
    RealTime,
    /// One tick only when the LowCmd answering the previous LowState has arrived (the paper
    /// pauses its simulator while the controller computes).
    LockStep,
}

/// Configuration of `sim_bridge`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct BridgeConfig {
    /// LowState rate, Hz: 1000 (default) or 500. The physics step stays the scenario's `dt`
    /// (1 ms); at 500 Hz each tick is two steps under the same command.
    pub rate_hz: f64,
    /// Real time (default) or lock-step.
    pub clock: ClockMode,
    /// Real time: the joints are damped after this long without a valid LowCmd (wall clock), ms.
    /// Default 50 (the A1 motor board's behaviour).
    pub command_timeout_ms: f64,
    /// Lock-step: the liveness watchdog fires after this long without a valid LowCmd (wall
    /// clock), ms; the simulation then advances in real time with damping. Default 200.
    pub liveness_timeout_ms: f64,
    /// Lock-step: how long the bridge waits for the first valid LowCmd (the stack's start-up),
    /// ms, before the liveness watchdog takes over. Default 30000: a stack that starts slowly on
    /// a loaded machine must not get extra damped ticks (with the 200 ms liveness it did: 2-3
    /// instead of 1 in lock-step sweeps beside other work, and a different run).
    pub startup_timeout_ms: f64,
    /// Damping gain of every joint when commands stop (τ = −kd·dq), N·m·s/rad. Default 3.
    /// The A1's damping mode has no published gain: a modelling choice.
    pub damping_kd: f64,
    /// LoopStats period, ms. Default 1000.
    pub stats_period_ms: f64,
    /// Scenario file (TOML, see the `sim::scenario` docs); none: stand on flat ground forever.
    pub scenario: Option<std::path::PathBuf>,
    /// Exit (status 0) once the scenario's End event is published. Default true.
    pub exit_on_end: bool,
    /// Lock-step only: every `gate-ms` of robot time, hold the simulation until a final plan
    /// that starts at or after the state has answered it (see [`crate::gate`]). Default false.
    pub wait_for_trajectory: bool,
    /// Gate period, ms of robot time (a multiple of the tick). Default 10 (the planner's knot).
    pub gate_ms: f64,
    /// Wall time a gate waits once a final plan has been seen, ms; then the gate is suspended
    /// until the next final plan. Default 3000 (ten cutoffs of 0.25 s, and some).
    pub gate_timeout_ms: f64,
    /// Wall time the first gate waits for the first final plan (the planner's start-up), ms.
    /// Default 60000.
    pub gate_startup_timeout_ms: f64,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            clock: ClockMode::RealTime,
            command_timeout_ms: 50.0,
            liveness_timeout_ms: 200.0,
            startup_timeout_ms: 30000.0,
            damping_kd: 3.0,
            stats_period_ms: 1000.0,
            scenario: None,
            exit_on_end: true,
            wait_for_trajectory: false,
            gate_ms: 10.0,
            gate_timeout_ms: 3000.0,
            gate_startup_timeout_ms: 60000.0,
        }
    }
}

/// A configuration value out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("config `{key}` is invalid: {why}")]
pub struct ConfigError {
    /// The key.
    pub key: &'static str,
    /// What is wrong.
    pub why: String,
}

impl BridgeConfig {
    /// Checks ranges; `dt` is the scenario's physics step, s.
    pub fn validate(&self, dt: f64) -> Result<(), ConfigError> {
        let bad = |key, why: String| Err(ConfigError { key, why });
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return bad("rate-hz", "must be > 0".into());
        }
        let steps = 1.0 / (self.rate_hz * dt);
        if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
            return bad("rate-hz", format!("1/rate must be a whole number of physics steps of {dt} s (e.g. 1000 or 500)"));
        }
        for (key, v) in [
            ("command-timeout-ms", self.command_timeout_ms),
            ("liveness-timeout-ms", self.liveness_timeout_ms),
            ("startup-timeout-ms", self.startup_timeout_ms),
            ("stats-period-ms", self.stats_period_ms),
            ("gate-ms", self.gate_ms),
            ("gate-timeout-ms", self.gate_timeout_ms),
            ("gate-startup-timeout-ms", self.gate_startup_timeout_ms),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, "must be > 0".into());
            }
        }
        if !(self.damping_kd.is_finite() && self.damping_kd >= 0.0) {
            return bad("damping-kd", "must be ≥ 0".into());
        }
        if self.wait_for_trajectory && self.clock != ClockMode::LockStep {
            return bad("wait-for-trajectory", "needs the lock-step clock (in real time nothing waits for the planner)".into());
        }
        let ticks = self.gate_ms * 1e-3 * self.rate_hz;
        if (ticks - ticks.round()).abs() > 1e-6 || ticks.round() < 1.0 {
            return bad("gate-ms", format!("must be a whole number of ticks of {} ms", 1e3 / self.rate_hz));
        }
        Ok(())
    }

    /// Physics steps per published tick.
    pub fn steps_per_tick(&self, dt: f64) -> usize {
        (1.0 / (self.rate_hz * dt)).round() as usize
    }
}
