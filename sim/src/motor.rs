//! The A1 motor board in a velocity-level step: PD + feed-forward law, its implicit fold into
//! the mass matrix, and the torque–speed envelope.
//!
//! The board applies τ = τ_ff + kp (q* − q) + kd (q̇* − q̇). Evaluated at the end of a step of
//! length dt (q⁺ ≈ q + dt v⁺) this is τ̂ − (kp dt + kd)(v⁺ − v) with the *prediction*
//! τ̂ = τ_ff + kp (q* − q − dt v) + kd (q̇* − v). Multiplied by dt, the second term is the
//! implicit diagonal D = dt kd + dt² kp that the simulator adds to M, which keeps stiff gains
//! stable at 1 ms without sub-stepping. A motor whose torque leaves its envelope
//! ([`MotorParams::torque_range`] at the current speed) is instead fixed at the envelope bound
//! (explicit, D = 0) for the step: a pure-torque motor when τ̂ does, a PD motor when its torque
//! at the end of the step does (the simulator re-solves).

use dynamics::MotorMap;
use robot::NUM_MOTORS;

use crate::command::MotorCommand;
use crate::params::MotorParams;
use crate::state::SimState;

/// Per-step motor quantities (SDK motor order).
#[derive(Debug, Clone, Default)]
pub struct MotorStep {
    /// Implicit term D = dt kd + dt² kp per motor (0 for an invalid command), kg·m².
    pub implicit: [f64; NUM_MOTORS],
    /// Predicted torque τ̂, N·m.
    pub predicted: [f64; NUM_MOTORS],
    /// Torque of each saturated motor (at its envelope bound), N·m.
    pub saturated_torque: [f64; NUM_MOTORS],
    /// Bit i: motor i's command was invalid (it applies no torque).
    pub invalid: u16,
}

impl MotorStep {
    /// τ̂ and D of every motor at `state` under `command`; returns the pure-torque motors whose
    /// prediction is already outside the envelope (their torque fixed at the bound).
    pub fn predict(&mut self, params: &MotorParams, map: &MotorMap, dt: f64, state: &SimState, command: &MotorCommand) -> u16 {
        let mut invalid = command.invalid_mask();
        let mut saturated = 0u16;
        for i in 0..NUM_MOTORS {
            let (qi, vi) = (state.q[map.q_index(i)], state.v[map.v_index(i)]);
            let t = &command.motors[i];
            let (mut tau, mut implicit) = (0.0, 0.0);
            if invalid >> i & 1 == 0 {
                tau = t.tau + t.kp * (t.q - qi - dt * vi) + t.kd * (t.dq - vi);
                implicit = dt * t.kd + dt * dt * t.kp;
                if !tau.is_finite() {
                    invalid |= 1 << i;
                    (tau, implicit) = (0.0, 0.0);
                }
            }
            self.predicted[i] = tau;
            self.implicit[i] = implicit;
            let (lo, hi) = params.torque_range(vi);
            // Without PD terms the prediction is the torque. With them it is only the start of
            // the step's; the end-of-step torque, checked after the solve, decides
            // (`newly_saturated`): a fast joint on its way to the target can predict far beyond
            // the envelope and end inside it.
            if implicit == 0.0 && (tau < lo || tau > hi) {
                saturated |= 1 << i;
                self.saturated_torque[i] = tau.clamp(lo, hi);
            }
        }
        self.invalid = invalid;
        saturated
    }

    /// The torque motor `i` applies if unsaturated, given its rate before (`v`) and after
    /// (`v_next`) the step.
    #[inline]
    pub fn end_of_step_torque(&self, i: usize, dt: f64, v: f64, v_next: f64) -> f64 {
        self.predicted[i] - self.implicit[i] / dt * (v_next - v)
    }

    /// Motors (not yet in `saturated`) whose end-of-step torque leaves the envelope; their
    /// torque is fixed at the bound. `rate(i)` gives motor i's rate before and after the step.
    pub fn newly_saturated(&mut self, params: &MotorParams, dt: f64, saturated: u16, rate: impl Fn(usize) -> (f64, f64)) -> u16 {
        let mut newly = 0u16;
        for i in 0..NUM_MOTORS {
            if saturated >> i & 1 == 1 {
                continue;
            }
            let (v, v_next) = rate(i);
            let tau = self.end_of_step_torque(i, dt, v, v_next);
            let (lo, hi) = params.torque_range(v);
            if tau < lo || tau > hi {
                newly |= 1 << i;
                self.saturated_torque[i] = tau.clamp(lo, hi);
            }
        }
        newly
    }

    /// (torque over the step, implicit term) of motor `i` in a solve with `saturated`.
    #[inline]
    pub fn solve_terms(&self, i: usize, saturated: u16) -> (f64, f64) {
        if saturated >> i & 1 == 1 {
            (self.saturated_torque[i], 0.0)
        } else {
            (self.predicted[i], self.implicit[i])
        }
    }
}
