//! The hal's configuration (TOML, every key optional; `hal --print-config` shows the defaults).

use std::net::SocketAddr;

use serde::{Deserialize, Serialize};

use crate::mapping::FootForceCalibration;
use crate::safety::{SafetyConfig, Supervisor};

/// Everything `hal run` needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct HalConfig {
    /// Loop rate, Hz: 500 (the SDK examples) or 1000. Anything in 50..=2000 is accepted.
    pub rate_hz: f64,
    /// Local address the socket binds (the SDK's client port is 8080).
    pub local_addr: String,
    /// The motion controller's low-level address.
    pub robot_addr: String,
    /// Encode and log the commands but never send them.
    pub dry_run: bool,
    /// Period of `LoopStats`, ms.
    pub stats_interval_ms: f64,
    /// Foot force counts → newtons.
    pub foot_force: FootForceCalibration,
    /// The safety layer.
    pub safety: SafetyConfig,
}

impl Default for HalConfig {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            local_addr: format!("0.0.0.0:{}", robot::wire::LOCAL_PORT),
            robot_addr: robot::wire::ROBOT_ADDR.to_string(),
            dry_run: false,
            stats_interval_ms: 1000.0,
            foot_force: FootForceCalibration::default(),
            safety: SafetyConfig::default(),
        }
    }
}

/// A configuration value that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigValueError {
    /// `rate-hz` outside 50..=2000.
    #[error("rate-hz = {0} is outside 50..=2000")]
    Rate(f64),
    /// An address does not parse as `ip:port`.
    #[error("{field} = `{value}` is not an ip:port address")]
    Address {
        /// Key.
        field: &'static str,
        /// Value.
        value: String,
    },
    /// A safety setting is invalid.
    #[error("safety: {0}")]
    Safety(String),
}

impl HalConfig {
    /// Check every value; returns the parsed (local, robot) addresses.
    pub fn check(&self) -> Result<(SocketAddr, SocketAddr), ConfigValueError> {
        if !(50.0..=2000.0).contains(&self.rate_hz) {
            return Err(ConfigValueError::Rate(self.rate_hz));
        }
        let addr = |field, value: &str| value.parse::<SocketAddr>().map_err(|_| ConfigValueError::Address { field, value: value.to_string() });
        let local = addr("local-addr", &self.local_addr)?;
        let robot = addr("robot-addr", &self.robot_addr)?;
        Supervisor::new(&self.safety).map_err(|e| ConfigValueError::Safety(e.to_string()))?;
        let s = &self.safety;
        for (name, v) in [("command-timeout-ms", s.command_timeout_ms), ("state-timeout-ms", s.state_timeout_ms), ("damping-kd", s.damping_kd)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigValueError::Safety(format!("{name} = {v} must be > 0")));
            }
        }
        if s.damping_kd >= robot::wire::KD_WIRE_MAX {
            return Err(ConfigValueError::Safety(format!("damping-kd = {} does not fit the wire", s.damping_kd)));
        }
        Ok((local, robot))
    }

    /// The loop period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_sdk_addresses_and_pass_the_check() {
        let c = HalConfig::default();
        let (local, robot) = c.check().unwrap();
        assert_eq!(local.port(), 8080);
        assert_eq!(robot.to_string(), "192.168.123.10:8007");
        assert_eq!(c.period_ns(), 1_000_000);
    }

    #[test]
    fn bad_values_are_named() {
        let c = HalConfig { rate_hz: 5.0, ..Default::default() };
        assert_eq!(c.check(), Err(ConfigValueError::Rate(5.0)));
        let c = HalConfig { robot_addr: "robot".into(), ..Default::default() };
        assert!(c.check().unwrap_err().to_string().contains("robot-addr"));
        let mut c = HalConfig::default();
        c.safety.damping_kd = -1.0;
        assert!(c.check().unwrap_err().to_string().contains("damping-kd"));
    }

    #[test]
    fn partial_toml_keeps_defaults() {
        let c: HalConfig = toml_like("rate-hz = 500.0\n[safety]\ndamping-kd = 2.0\n");
        assert_eq!(c.rate_hz, 500.0);
        assert_eq!(c.safety.damping_kd, 2.0);
        assert_eq!(c.safety.command_timeout_ms, 50.0);
    }

    fn toml_like(s: &str) -> HalConfig {
        toml::from_str(s).unwrap()
    }
}
