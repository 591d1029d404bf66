//! Which packet goes out this cycle: passive, damping, or the stack's (clamped) command.
//!
//! Rules, in priority order (each a unit test below):
//! 1. after a shutdown request: damping, for at least `shutdown-damping-ms`, then exit;
//! 2. until the first valid LowState: passive (no torque; the SDK's `InitCmdData` packet);
//! 3. a latched trip (e-stop from the remote or `OperatorCommand`, PowerProtect): damping until an
//!    operator reset (`OperatorCommand::Reset` or the remote's reset combination);
//! 4. no valid LowState for `state-timeout-ms`: damping;
//! 5. no fresh LowCmd for `command-timeout-ms` (or none yet): damping;
//! 6. otherwise the newest LowCmd, clamped to the robot's limits.
//!
//! Rules 4 and 5 are not latched: when states and commands flow again the stack's commands go out
//! again (the tracker is expected to ramp from damping itself). All times are `CLOCK_MONOTONIC` ns
//! of the hal's own machine: they judge the liveness of the robot link and of the tracker process.

use msgs::{LowState, OperatorMode};
use serde::{Deserialize, Serialize};

use super::power::PowerProtect;
use crate::wire::remote::{keys, WirelessRemote};

/// Safety settings (`[safety]` in the hal's TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct SafetyConfig {
    /// Master switch of the clamps, PowerProtect and the command timeout. Off is for bench tests
    /// on a hung-up robot only; passive start-up, state timeout, e-stop and the shutdown tail stay.
    pub enabled: bool,
    /// Damping after this long without a new LowCmd, ms.
    pub command_timeout_ms: f64,
    /// Damping after this long without a valid LowState, ms.
    pub state_timeout_ms: f64,
    /// Kd of the damping packet, N·m·s/rad.
    pub damping_kd: f64,
    /// Run the SDK's PowerProtect check.
    pub power_protect: bool,
    /// PowerProtect factor 1..=10: the limit is factor·10 % of 1000 W (SDK semantics; the SDK
    /// advises 1 for first experiments).
    pub power_factor: f64,
    /// Remote keys that, held together, latch an e-stop.
    pub estop_buttons: Vec<String>,
    /// Remote keys that, newly pressed together (and without the e-stop keys), reset a latch.
    pub reset_buttons: Vec<String>,
    /// Damping sent after SIGTERM/SIGINT before exiting, ms (at least 100).
    pub shutdown_damping_ms: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            command_timeout_ms: 50.0,
            state_timeout_ms: 50.0,
            damping_kd: 3.0,
            power_protect: true,
            // The SDK's advice for first runs: factor 1 (100 W); raise it once the robot is known
            // to behave.
            power_factor: 1.0,
            estop_buttons: vec!["L2".into(), "B".into()],
            reset_buttons: vec!["L2".into(), "A".into()],
            shutdown_damping_ms: 200.0,
        }
    }
}

/// A reason that holds damping until an operator reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Latch {
    /// The remote's e-stop combination.
    RemoteEStop,
    /// `OperatorCommand::EStop`.
    OperatorEStop,
    /// PowerProtect tripped.
    PowerProtect,
}

/// Why the joints are damped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DampingReason {
    /// A valid LowState arrived but no LowCmd yet.
    NoCommand,
    /// No fresh LowCmd within the timeout.
    CommandTimeout,
    /// No valid LowState within the timeout.
    StateTimeout,
    /// A latched trip.
    Latched(Latch),
    /// Shutting down.
    Shutdown,
}

/// What to send this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// The passive packet (no torque).
    Passive,
    /// The damping packet.
    Damp(DampingReason),
    /// The newest LowCmd, clamped.
    Forward,
}

impl Action {
    /// Code for `LoopStats::state_code`: 0 passive, 1 forward, 2 damping (timeout or no command),
    /// 3 damping (latched), 4 shutting down.
    pub fn code(&self) -> u32 {
        match self {
            Action::Passive => 0,
            Action::Forward => 1,
            Action::Damp(DampingReason::Latched(_)) => 3,
            Action::Damp(DampingReason::Shutdown) => 4,
            Action::Damp(_) => 2,
        }
    }
}

/// A change of action, for the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// Previous action.
    pub from: Action,
    /// New action.
    pub to: Action,
}

/// A key name in the configuration is unknown.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown remote key `{0}` (known: {known})", known = keys::NAMES.join(", "))]
pub struct UnknownKey(pub String);

/// The safety state machine.
#[derive(Debug, Clone)]
pub struct Supervisor {
    enabled: bool,
    command_timeout_ns: u64,
    state_timeout_ns: u64,
    shutdown_tail_ns: u64,
    power_protect: bool,
    estop_mask: u16,
    reset_mask: u16,
    power: PowerProtect,
    first_state: bool,
    last_state_ns: u64,
    last_cmd_ns: Option<u64>,
    latch: Option<Latch>,
    reset_was_pressed: bool,
    shutdown_at_ns: Option<u64>,
    last_action: Action,
}

fn ms_to_ns(ms: f64) -> u64 {
    (ms.max(0.0) * 1e6) as u64
}

impl Supervisor {
    /// A supervisor for `cfg`; fails on an unknown key name. The shutdown tail is at least 100 ms.
    pub fn new(cfg: &SafetyConfig) -> Result<Self, UnknownKey> {
        let estop_mask = keys::mask_of(&cfg.estop_buttons).map_err(UnknownKey)?;
        let reset_mask = keys::mask_of(&cfg.reset_buttons).map_err(UnknownKey)?;
        Ok(Self {
            enabled: cfg.enabled,
            command_timeout_ns: ms_to_ns(cfg.command_timeout_ms),
            state_timeout_ns: ms_to_ns(cfg.state_timeout_ms),
            shutdown_tail_ns: ms_to_ns(cfg.shutdown_damping_ms.max(100.0)),
            power_protect: cfg.enabled && cfg.power_protect,
            estop_mask,
            reset_mask,
            power: PowerProtect::new(PowerProtect::limit_for_factor(cfg.power_factor)),
            first_state: false,
            last_state_ns: 0,
            last_cmd_ns: None,
            latch: None,
            reset_was_pressed: false,
            shutdown_at_ns: None,
            last_action: Action::Passive,
        })
    }

    /// A valid LowState arrived at `now_ns`. Returns a latch this state caused, if any.
    pub fn on_state(&mut self, now_ns: u64, state: &LowState, remote: &WirelessRemote) -> Option<Latch> {
        self.first_state = true;
        self.last_state_ns = now_ns;
        let mut tripped = None;
        let estop_held = remote.pressed(self.estop_mask);
        if estop_held && self.latch.is_none() {
            tripped = Some(Latch::RemoteEStop);
        }
        let reset_pressed = remote.pressed(self.reset_mask);
        if reset_pressed && !self.reset_was_pressed && !estop_held {
            self.reset();
        }
        self.reset_was_pressed = reset_pressed;
        if self.power_protect && self.power.update(PowerProtect::power(state)) && self.latch.is_none() && tripped.is_none() {
            tripped = Some(Latch::PowerProtect);
        }
        if tripped.is_some() {
            self.latch = tripped;
        }
        tripped
    }

    /// A new LowCmd arrived at `now_ns`.
    pub fn on_command(&mut self, now_ns: u64) {
        self.last_cmd_ns = Some(now_ns);
    }

    /// An operator command arrived. Returns a latch it caused, if any. Damp, Stand and Track
    /// are the tracker's business.
    pub fn on_operator(&mut self, mode: OperatorMode) -> Option<Latch> {
        match mode {
            OperatorMode::EStop if self.latch.is_none() => {
                self.latch = Some(Latch::OperatorEStop);
                self.latch
            }
            OperatorMode::Reset => {
                self.reset();
                None
            }
            _ => None,
        }
    }

    /// Clear a latch and the PowerProtect counter; returns the latch that was cleared.
    pub fn reset(&mut self) -> Option<Latch> {
        self.power.reset();
        self.latch.take()
    }

    /// SIGTERM/SIGINT at `now_ns`: damping from now on (idempotent).
    pub fn begin_shutdown(&mut self, now_ns: u64) {
        self.shutdown_at_ns.get_or_insert(now_ns);
    }

    /// Whether the shutdown tail has been sent for long enough.
    pub fn shutdown_complete(&self, now_ns: u64) -> bool {
        self.shutdown_at_ns.is_some_and(|t| now_ns.saturating_sub(t) >= self.shutdown_tail_ns)
    }

    /// The latched trip, if any.
    pub fn latch(&self) -> Option<Latch> {
        self.latch
    }

    /// Whether clamps apply to forwarded commands.
    pub fn clamps_enabled(&self) -> bool {
        self.enabled
    }

    /// PowerProtect's counter.
    pub fn power_count(&self) -> u8 {
        self.power.count()
    }

    /// The action for `now_ns` by the rules of the module doc.
    pub fn decide(&self, now_ns: u64) -> Action {
        if self.shutdown_at_ns.is_some() {
            return Action::Damp(DampingReason::Shutdown);
        }
        if !self.first_state {
            return Action::Passive;
        }
        if let Some(l) = self.latch {
            return Action::Damp(DampingReason::Latched(l));
        }
        if now_ns.saturating_sub(self.last_state_ns) > self.state_timeout_ns {
            return Action::Damp(DampingReason::StateTimeout);
        }
        match self.last_cmd_ns {
            None => Action::Damp(DampingReason::NoCommand),
            Some(t) if self.enabled && now_ns.saturating_sub(t) > self.command_timeout_ns => Action::Damp(DampingReason::CommandTimeout),
            Some(_) => Action::Forward,
        }
    }

    /// [`Self::decide`], remembering the action and reporting a change.
    pub fn step(&mut self, now_ns: u64) -> (Action, Option<Transition>) {
        let action = self.decide(now_ns);
        let change = (action != self.last_action).then_some(Transition { from: self.last_action, to: action });
        self.last_action = action;
        (action, change)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn sup() -> Supervisor {
        Supervisor::new(&SafetyConfig::default()).unwrap()
    }

    fn remote(k: u16) -> WirelessRemote {
        WirelessRemote { keys: k, ..Default::default() }
    }

    #[test]
    fn passive_until_first_state_then_damping_until_a_command() {
        let mut s = sup();
        s.on_command(0);
        assert_eq!(s.decide(10 * MS), Action::Passive, "commands alone do not arm it");
        let mut s = sup();
        assert_eq!(s.decide(0), Action::Passive);
        s.on_state(MS, &LowState::default(), &remote(0));
        assert_eq!(s.decide(MS), Action::Damp(DampingReason::NoCommand));
        s.on_command(2 * MS);
        assert_eq!(s.decide(2 * MS), Action::Forward);
    }

    #[test]
    fn command_and_state_timeouts_damp_and_recover() {
        let mut s = sup();
        s.on_state(0, &LowState::default(), &remote(0));
        s.on_command(0);
        for t in (1..=50).map(|k| k * MS) {
            s.on_state(t, &LowState::default(), &remote(0));
            assert_eq!(s.decide(t), Action::Forward, "at {t}");
        }
        s.on_state(51 * MS, &LowState::default(), &remote(0));
        assert_eq!(s.decide(50 * MS + 1), Action::Damp(DampingReason::CommandTimeout));
        s.on_command(52 * MS);
        assert_eq!(s.decide(52 * MS), Action::Forward);
        // States stop: 50 ms later, damping.
        s.on_command(102 * MS);
        assert_eq!(s.decide(101 * MS), Action::Forward);
        assert_eq!(s.decide(101 * MS + 1), Action::Damp(DampingReason::StateTimeout));
    }

    #[test]
    fn disabled_safety_forwards_stale_commands_but_still_needs_states() {
        let mut s = Supervisor::new(&SafetyConfig { enabled: false, ..Default::default() }).unwrap();
        s.on_state(0, &LowState::default(), &remote(0));
        s.on_command(0);
        s.on_state(999 * MS, &LowState::default(), &remote(0));
        assert_eq!(s.decide(999 * MS), Action::Forward);
        assert_eq!(s.decide(1100 * MS), Action::Damp(DampingReason::StateTimeout));
        assert!(!s.clamps_enabled());
    }

    #[test]
    fn remote_estop_latches_until_a_reset_edge_without_the_estop_keys() {
        let mut s = sup();
        s.on_command(0);
        assert_eq!(s.on_state(0, &LowState::default(), &remote(keys::L2 | keys::B)), Some(Latch::RemoteEStop));
        s.on_state(MS, &LowState::default(), &remote(0));
        assert_eq!(s.decide(MS), Action::Damp(DampingReason::Latched(Latch::RemoteEStop)));
        // Reset held together with the e-stop keys: ignored.
        s.on_state(2 * MS, &LowState::default(), &remote(keys::L2 | keys::A | keys::B));
        assert!(s.latch().is_some());
        s.on_state(3 * MS, &LowState::default(), &remote(0));
        // A fresh reset edge clears it.
        s.on_state(4 * MS, &LowState::default(), &remote(keys::L2 | keys::A));
        s.on_command(4 * MS);
        assert_eq!(s.latch(), None);
        assert_eq!(s.decide(4 * MS), Action::Forward);
    }

    #[test]
    fn operator_estop_and_reset() {
        let mut s = sup();
        s.on_state(0, &LowState::default(), &remote(0));
        s.on_command(0);
        assert_eq!(s.on_operator(OperatorMode::Track), None);
        assert_eq!(s.on_operator(OperatorMode::EStop), Some(Latch::OperatorEStop));
        assert_eq!(s.decide(MS), Action::Damp(DampingReason::Latched(Latch::OperatorEStop)));
        s.on_command(2 * MS);
        assert_eq!(s.decide(2 * MS), Action::Damp(DampingReason::Latched(Latch::OperatorEStop)), "commands do not clear it");
        s.on_operator(OperatorMode::Reset);
        assert_eq!(s.decide(2 * MS), Action::Forward);
    }

    #[test]
    fn power_protect_trips_latches_and_resets() {
        let mut s = sup();
        let mut hot = LowState::default();
        for m in &mut hot.motors {
            m.tau_est = 20.0;
            m.dq = 10.0; // 12 × 200 W = 2400 W > 1000 W
        }
        s.on_command(0);
        for k in 0..5 {
            assert_eq!(s.on_state(k * MS, &hot, &remote(0)), None);
        }
        assert_eq!(s.on_state(5 * MS, &hot, &remote(0)), Some(Latch::PowerProtect));
        for k in 6..20 {
            s.on_state(k * MS, &LowState::default(), &remote(0));
        }
        s.on_command(19 * MS);
        assert_eq!(s.decide(19 * MS), Action::Damp(DampingReason::Latched(Latch::PowerProtect)), "latched though power is back to 0");
        assert_eq!(s.reset(), Some(Latch::PowerProtect));
        assert_eq!(s.power_count(), 0);
        assert_eq!(s.decide(19 * MS), Action::Forward);
    }

    #[test]
    fn default_power_protect_is_the_sdks_first_run_factor_1() {
        assert_eq!(SafetyConfig::default().power_factor, 1.0);
        // 12 joints × 2 N·m × 10 rad/s = 240 W: over factor 1's 100 W, far under factor 10's 1000 W.
        let mut s = sup();
        let mut warm = LowState::default();
        for m in &mut warm.motors {
            m.tau_est = 2.0;
            m.dq = 10.0;
        }
        s.on_command(0);
        let trips: Vec<_> = (0..10).filter_map(|k| s.on_state(k * MS, &warm, &remote(0))).collect();
        assert_eq!(trips, vec![Latch::PowerProtect], "240 W trips the default PowerProtect");
    }

    #[test]
    fn shutdown_overrides_everything_for_at_least_100_ms() {
        let mut s = Supervisor::new(&SafetyConfig { shutdown_damping_ms: 10.0, ..Default::default() }).unwrap();
        s.begin_shutdown(5 * MS);
        s.begin_shutdown(50 * MS); // idempotent
        assert_eq!(s.decide(6 * MS), Action::Damp(DampingReason::Shutdown), "even before any state");
        assert!(!s.shutdown_complete(104 * MS));
        assert!(s.shutdown_complete(105 * MS));
    }

    #[test]
    fn step_reports_transitions_once() {
        let mut s = sup();
        assert_eq!(s.step(0), (Action::Passive, None));
        s.on_state(MS, &LowState::default(), &remote(0));
        let (a, t) = s.step(MS);
        assert_eq!(t, Some(Transition { from: Action::Passive, to: a }));
        assert_eq!(s.step(MS).1, None);
        assert_eq!(Action::Damp(DampingReason::Latched(Latch::PowerProtect)).code(), 3);
    }

    #[test]
    fn unknown_key_names_are_rejected() {
        let e = Supervisor::new(&SafetyConfig { estop_buttons: vec!["Z9".into()], ..Default::default() }).unwrap_err();
        assert!(e.to_string().contains("Z9"));
    }
}
