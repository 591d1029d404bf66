//! The simulator's parameters, one struct per concern, each field with its unit, its default and
//! what raising it does (rapier's `IntegrationParameters` pattern). All are plain data with
//! `serde` (kebab-case keys, every key optional), so a scenario file can override any of them.

use serde::{Deserialize, Serialize};

/// Everything [`crate::Simulator`] needs besides the model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct SimParams {
    /// Time step, s. Default 0.001 (the A1's 1 kHz motor loop). The implicit PD keeps stiff gains
    /// stable at this step; raising it coarsens contact timing and the Baumgarte correction.
    pub dt: f64,
    /// Ground and contact solver.
    pub contact: ContactParams,
    /// Motor model.
    pub motor: MotorParams,
    /// Largest |v| entry accepted after a step (m/s, rad/s). Default 1000. A state beyond it (or
    /// non-finite) is quarantined: the step is rolled back and reported.
    pub max_speed: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self { dt: 1e-3, contact: ContactParams::default(), motor: MotorParams::default(), max_speed: 1e3 }
    }
}

/// Flat ground and the velocity-level Coulomb contact solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct ContactParams {
    /// Ground height (world z), m. Default 0.
    pub ground_height: f64,
    /// Coulomb friction coefficient μ (dimensionless). Default 0.8 (rubber foot on a floor).
    pub friction: f64,
    /// Baumgarte factor β: the fraction of a penetration removed per step (dimensionless,
    /// 0 < β ≤ 1). Default 0.2. Raising it removes penetration faster but injects energy.
    pub baumgarte: f64,
    /// A foot joins the contact problem when its predicted gap (gap + dt·approach speed) is below
    /// this, m. Default 0.002. Such "speculative" contacts only push when the foot would
    /// otherwise end the step below the ground, so impacts are inelastic and penetration-free.
    pub margin: f64,
    /// Penetration the simulator promises not to exceed at rest, m. Default 0.001. Only checked
    /// (tests, [`crate::StepReport::max_penetration`]); the solver aims at zero.
    pub penetration_tolerance: f64,
    /// Gauss–Seidel sweeps at most per step. Default 50. Raising it tightens sliding contacts.
    pub pgs_sweeps: usize,
    /// Sweeps stop early when no impulse changed by more than this, N·s. Default 1e-10.
    pub pgs_tolerance: f64,
    /// A foot counts as in contact (mask bit set) when its normal force exceeds this, N.
    /// Default 0.01.
    pub force_threshold: f64,
    /// Gap below which a foot counts as touching in a state not produced by a step (the initial
    /// state of a rollout or a scenario), m. Default 0.001.
    pub touch_gap: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            ground_height: 0.0,
            friction: 0.8,
            baumgarte: 0.2,
            margin: 0.002,
            penetration_tolerance: 0.001,
            pgs_sweeps: 50,
            pgs_tolerance: 1e-10,
            force_threshold: 0.01,
            touch_gap: 0.001,
        }
    }
}

/// The A1 motor as its board applies a command: τ = τ_ff + kp (q* − q) + kd (q̇* − q̇), then
/// limited by the torque–speed envelope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct MotorParams {
    /// Peak torque, N·m. Default [`robot::TORQUE_LIMIT`] (33.5).
    pub torque_limit: f64,
    /// Speed at which the motor can no longer drive (torque in the direction of motion reaches
    /// zero), rad/s. Default [`robot::VELOCITY_LIMIT`] (21).
    pub no_load_speed: f64,
    /// Speed up to which the full peak torque is available in the direction of motion, rad/s;
    /// between it and `no_load_speed` the available driving torque falls linearly (a DC motor's
    /// back-EMF line). Braking torque (opposite to the motion) is always available up to the peak.
    /// Default 10.5 (half the no-load speed). Unitree publishes no curve: this is a modelling choice.
    pub full_torque_speed: f64,
    /// Viscous friction in every joint, N·m·s/rad (folded in implicitly like kd). Default 0.
    pub joint_damping: f64,
    /// Re-solves when the torque at the end of the step leaves the envelope (the implicit PD is
    /// linear only while unsaturated). Default 2.
    pub saturation_passes: usize,
}

impl Default for MotorParams {
    fn default() -> Self {
        Self {
            torque_limit: robot::TORQUE_LIMIT,
            no_load_speed: robot::VELOCITY_LIMIT,
            full_torque_speed: 0.5 * robot::VELOCITY_LIMIT,
            joint_damping: 0.0,
            saturation_passes: 2,
        }
    }
}

impl MotorParams {
    /// Torque range `(lo, hi)` available at joint speed `speed` (rad/s), N·m.
    ///
    /// Driving torque (same sign as the speed) falls linearly from the peak at
    /// `full_torque_speed` to zero at `no_load_speed` (and stays zero beyond, so the motor cannot
    /// push a joint faster); braking torque is the peak at any speed.
    #[inline]
    pub fn torque_range(&self, speed: f64) -> (f64, f64) {
        let peak = self.torque_limit;
        let s = speed.abs();
        let span = (self.no_load_speed - self.full_torque_speed).max(1e-9);
        let drive = if s <= self.full_torque_speed {
            peak
        } else {
            (peak * (self.no_load_speed - s) / span).max(0.0)
        };
        if speed >= 0.0 {
            (-peak, drive)
        } else {
            (-drive, peak)
        }
    }
}

/// A parameter that is out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{name}` = {value} is invalid: {why}")]
pub struct ParamError {
    /// Key of the parameter.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// The rule it breaks.
    pub why: &'static str,
}

impl SimParams {
    /// Checks every range; the simulator refuses parameters that fail.
    pub fn validate(&self) -> Result<(), ParamError> {
        let rule = |name, value: f64, ok: bool, why| if ok { Ok(()) } else { Err(ParamError { name, value, why }) };
        rule("dt", self.dt, self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.02, "must be in (0, 0.02] s")?;
        let c = &self.contact;
        rule("contact.ground-height", c.ground_height, c.ground_height.is_finite(), "must be finite")?;
        rule("contact.friction", c.friction, c.friction.is_finite() && c.friction >= 0.0, "must be ≥ 0")?;
        rule("contact.baumgarte", c.baumgarte, c.baumgarte > 0.0 && c.baumgarte <= 1.0, "must be in (0, 1]")?;
        rule("contact.margin", c.margin, c.margin.is_finite() && c.margin >= 0.0, "must be ≥ 0")?;
        rule("contact.pgs-sweeps", c.pgs_sweeps as f64, c.pgs_sweeps >= 1, "must be ≥ 1")?;
        rule("contact.pgs-tolerance", c.pgs_tolerance, c.pgs_tolerance >= 0.0, "must be ≥ 0")?;
        rule("contact.force-threshold", c.force_threshold, c.force_threshold >= 0.0, "must be ≥ 0")?;
        let m = &self.motor;
        rule("motor.torque-limit", m.torque_limit, m.torque_limit.is_finite() && m.torque_limit > 0.0, "must be > 0")?;
        rule(
            "motor.full-torque-speed",
            m.full_torque_speed,
            m.full_torque_speed >= 0.0 && m.full_torque_speed < m.no_load_speed && m.no_load_speed.is_finite(),
            "must satisfy 0 ≤ full-torque-speed < no-load-speed",
        )?;
        rule("motor.joint-damping", m.joint_damping, m.joint_damping.is_finite() && m.joint_damping >= 0.0, "must be ≥ 0")?;
        rule("max-speed", self.max_speed, self.max_speed > 0.0, "must be > 0")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_gives_peak_torque_at_rest_and_no_drive_beyond_no_load_speed() {
        let m = MotorParams::default();
        assert_eq!(m.torque_range(0.0), (-33.5, 33.5));
        let (lo, hi) = m.torque_range(15.75); // halfway down the line
        assert_eq!(lo, -33.5);
        assert!((hi - 16.75).abs() < 1e-12);
        assert_eq!(m.torque_range(25.0), (-33.5, 0.0));
        assert_eq!(m.torque_range(-25.0), (-0.0, 33.5));
    }

    #[test]
    fn defaults_validate_and_a_bad_friction_is_named() {
        assert!(SimParams::default().validate().is_ok());
        let mut p = SimParams::default();
        p.contact.friction = -1.0;
        assert_eq!(p.validate().unwrap_err().name, "contact.friction");
    }
}
