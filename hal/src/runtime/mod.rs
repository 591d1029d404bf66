//! The `hal run` loop: the stack's clock on the real robot.
//!
//! Each cycle (500 Hz or 1 kHz, absolute deadlines):
//! 1. drain the socket, checking every datagram's length, CRC and levelFlag (bad ones counted and
//!    dropped), keep the newest valid LowState, unwrap its tick, validate and publish it;
//! 2. take the newest LowCmd and any OperatorCommand;
//! 3. ask the [`Supervisor`] what goes out (passive, damping, or the command clamped to the robot's
//!    limits), encode it with saturation reports and send it (unless dry-run);
//! 4. once a stats interval, publish `LoopStats`.
//!
//! After SIGTERM/SIGINT the loop keeps running and sends damping for the shutdown tail, then
//! returns its counters. Everything is sized before the first cycle; the loop allocates nothing.

mod counters;

use std::io::ErrorKind;
use std::net::UdpSocket;
use std::time::Duration;

use msgs::process::{shutdown_requested, JitterWindow, PeriodicTimer, RateLimiter};
use msgs::{monotonic_ns, Bus, BusError, LoopStats, LowCmd, LowState, OperatorCommand, Validate, SCHEMA_VERSION};
use robot::wire::LOWLEVEL;
use tracing::{error, info, warn};

pub use counters::{Counters, LatenessHistogram, LatenessSummary};

use crate::config::{ConfigValueError, HalConfig};
use crate::mapping::{datagram_to_low_state, low_cmd_to_datagram, TickStep, TickUnwrapper};
use crate::safety::{apply_limits, damping_datagram, Action, Supervisor};
use crate::wire::remote::WirelessRemote;
use crate::wire::{DecodeError, LowCmdDatagram, LowStateDatagram};

/// Why the loop could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum HalError {
    /// A configuration value is invalid.
    #[error("config: {0}")]
    Config(#[from] ConfigValueError),
    /// The UDP socket could not be set up.
    #[error("socket {what}: {source}")]
    Socket {
        /// What was attempted.
        what: String,
        /// OS error.
        source: std::io::Error,
    },
    /// The iceoryx2 services could not be opened.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// What a finished run reports.
#[derive(Debug, Clone, Copy)]
pub struct RunReport {
    /// Counters since start.
    pub counters: Counters,
    /// Wake-up lateness over the whole run.
    pub lateness: LatenessSummary,
    /// The local address the socket was bound to.
    pub local_addr: std::net::SocketAddr,
}

/// Open the socket: bound to `local`, connected to `robot`, non-blocking (as the SDK's `UDP::init`).
pub fn open_socket(cfg: &HalConfig) -> Result<UdpSocket, HalError> {
    let (local, robot) = cfg.check()?;
    let err = |what: String| move |source| HalError::Socket { what, source };
    let socket = UdpSocket::bind(local).map_err(err(format!("bind {local}")))?;
    socket.connect(robot).map_err(err(format!("connect {robot}")))?;
    socket.set_nonblocking(true).map_err(err("set_nonblocking".into()))?;
    Ok(socket)
}

/// Run until shutdown is requested (and the damping tail is sent). `on_bound` is called once with
/// the socket's local address before the first cycle.
pub fn run(cfg: &HalConfig, prefix: &str, on_bound: impl FnOnce(std::net::SocketAddr)) -> Result<RunReport, HalError> {
    let socket = open_socket(cfg)?;
    let local_addr = socket.local_addr().map_err(|source| HalError::Socket { what: "local_addr".into(), source })?;
    let bus = Bus::new(prefix, "hal")?;
    let mut hal = Hal::new(cfg, socket, &bus)?;
    info!(%local_addr, robot = %cfg.robot_addr, rate_hz = cfg.rate_hz, dry_run = cfg.dry_run, safety = cfg.safety.enabled, "hal running");
    if !cfg.safety.enabled {
        warn!("SAFETY LAYER DISABLED: no clamps, no PowerProtect, no command timeout");
    }
    on_bound(local_addr);
    hal.run_loop();
    info!(counters = ?hal.counters, "hal stopped");
    Ok(RunReport { counters: hal.counters, lateness: hal.lateness.summary(), local_addr })
}

struct Hal<'a> {
    cfg: &'a HalConfig,
    socket: UdpSocket,
    state_pub: msgs::TopicPublisher<LowState>,
    stats_pub: msgs::TopicPublisher<LoopStats>,
    cmd_sub: msgs::TopicSubscriber<LowCmd>,
    op_sub: msgs::TopicSubscriber<OperatorCommand>,
    supervisor: Supervisor,
    ticks: TickUnwrapper,
    shutting_down: bool,
    counters: Counters,
    lateness: LatenessHistogram,
    jitter: JitterWindow,
    // Buffers, sized once.
    rx: [u8; 2048],
    newest: Option<LowStateDatagram>,
    state: LowState,
    command: LowCmd,
    damping: LowCmdDatagram,
    tx: LowCmdDatagram,
    tx_bytes: [u8; LowCmdDatagram::LEN],
    // Per-window bookkeeping for LoopStats.
    window_start_ns: u64,
    window_rejected: u64,
    window_dropped: u64,
    log_rx: RateLimiter,
    log_tx: RateLimiter,
    log_limits: RateLimiter,
    log_bus: RateLimiter,
    log_tick: RateLimiter,
}

impl<'a> Hal<'a> {
    fn new(cfg: &'a HalConfig, socket: UdpSocket, bus: &Bus) -> Result<Self, HalError> {
        let supervisor = Supervisor::new(&cfg.safety).map_err(|e| ConfigValueError::Safety(e.to_string()))?;
        let period_us = cfg.period_ns() as f64 / 1000.0;
        let per_window = ((cfg.stats_interval_ms * 1000.0 / period_us).ceil() as usize).max(16);
        let second = Duration::from_secs(1);
        Ok(Self {
            cfg,
            socket,
            state_pub: bus.publisher::<LowState>()?,
            stats_pub: bus.publisher::<LoopStats>()?,
            cmd_sub: bus.subscriber::<LowCmd>(8)?,
            op_sub: bus.subscriber::<OperatorCommand>(16)?,
            supervisor,
            ticks: TickUnwrapper::new(),
            shutting_down: false,
            counters: Counters::default(),
            lateness: LatenessHistogram::default(),
            jitter: JitterWindow::new(per_window, period_us),
            rx: [0; 2048],
            newest: None,
            state: LowState::default(),
            command: LowCmd::default(),
            damping: damping_datagram(cfg.safety.damping_kd),
            tx: LowCmdDatagram::passive(),
            tx_bytes: [0; LowCmdDatagram::LEN],
            window_start_ns: monotonic_ns(),
            window_rejected: 0,
            window_dropped: 0,
            log_rx: RateLimiter::new(second),
            log_tx: RateLimiter::new(second),
            log_limits: RateLimiter::new(second),
            log_bus: RateLimiter::new(second),
            log_tick: RateLimiter::new(second),
        })
    }

    fn run_loop(&mut self) {
        let mut timer = PeriodicTimer::new(self.cfg.period_ns());
        // READY once the socket is bound and every port is open (done in `new`); the watchdog
        // helper keeps systemd fed while this loop beats. STOPPING once the damping tail is done.
        let sd = msgs::process::SystemdNotify::ready("hal: socket bound, ports open");
        let beat = sd.heartbeat();
        loop {
            let late_ns = timer.wait();
            beat.beat();
            self.lateness.record_ns(late_ns);
            self.jitter.record(late_ns as f64 / 1000.0);
            self.counters.cycles += 1;
            let now = monotonic_ns();
            self.drain_socket();
            self.publish_newest_state(now);
            self.take_inputs(now);
            if shutdown_requested() && !self.shutting_down {
                self.shutting_down = true;
                self.supervisor.begin_shutdown(now);
                info!(tail_ms = self.cfg.safety.shutdown_damping_ms.max(100.0), "shutdown requested: damping tail");
            }
            let action = self.step_supervisor(now);
            self.build_command(action);
            self.send();
            if now.saturating_sub(self.window_start_ns) as f64 >= self.cfg.stats_interval_ms * 1e6 {
                self.publish_stats(now, action);
            }
            if self.supervisor.shutdown_complete(now) {
                break;
            }
        }
        sd.stopping();
    }

    /// Read every datagram waiting; keep the newest valid one in `self.newest`.
    fn drain_socket(&mut self) {
        self.newest = None;
        loop {
            let n = match self.socket.recv(&mut self.rx) {
                Ok(n) => n,
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) => {
                    // E.g. ECONNREFUSED after an ICMP port-unreachable: nobody at the robot's port.
                    self.counters.recv_errors += 1;
                    if let Some(more) = self.log_rx.check() {
                        warn!(error = %e, suppressed = more, "recv failed");
                    }
                    break;
                }
            };
            self.counters.datagrams += 1;
            match LowStateDatagram::decode(&self.rx[..n]) {
                Ok(d) if d.header.level_flag != LOWLEVEL => {
                    self.counters.bad_level_flag += 1;
                    self.window_rejected += 1;
                    if let Some(more) = self.log_rx.check() {
                        warn!(level_flag = d.header.level_flag, suppressed = more, "dropped a state with a wrong levelFlag");
                    }
                }
                Ok(d) => {
                    if self.newest.replace(d).is_some() {
                        self.counters.superseded_state += 1;
                    }
                }
                Err(e) => {
                    match e {
                        DecodeError::Length { .. } => self.counters.bad_length += 1,
                        DecodeError::Crc { .. } => self.counters.bad_crc += 1,
                    }
                    self.window_rejected += 1;
                    if let Some(more) = self.log_rx.check() {
                        warn!(error = %e, suppressed = more, "dropped a datagram");
                    }
                }
            }
        }
    }

    fn publish_newest_state(&mut self, now: u64) {
        let Some(d) = self.newest.take() else { return };
        let (time_us, step) = self.ticks.peek(d.tick);
        if !step.accepted() {
            // Not published; remembered by the unwrapper as a possible new timeline (a tick
            // reset or a long gap is followed after RESYNC_AFTER consistent ticks).
            self.ticks.update(d.tick);
            self.counters.stale_state += 1;
            self.window_dropped += 1;
            if matches!(step, TickStep::Jump(_)) || matches!(step, TickStep::Backward(b) if b > crate::mapping::MAX_FORWARD_US) {
                if let Some(more) = self.log_tick.check() {
                    warn!(tick = d.tick, ?step, suppressed = more, "state tick off the current timeline: dropped (resynchronising after {} consistent ticks)", crate::mapping::RESYNC_AFTER);
                }
            }
            return;
        }
        datagram_to_low_state(&d, time_us.saturating_mul(1000), &self.cfg.foot_force, &mut self.state);
        self.state.header.schema_version = SCHEMA_VERSION;
        if let Err(e) = self.state.validate() {
            self.counters.invalid_state += 1;
            self.window_rejected += 1;
            if let Some(more) = self.log_rx.check() {
                warn!(error = %e, suppressed = more, "dropped a state with invalid values");
            }
            return;
        }
        if self.ticks.update(d.tick).1 == TickStep::Resync {
            self.counters.tick_resyncs += 1;
            warn!(tick = d.tick, robot_time_us = self.ticks.time_us(), "state tick resynchronised to a new timeline (tick reset or long gap)");
        }
        let remote = WirelessRemote::parse(&d.wireless_remote);
        if let Some(latch) = self.supervisor.on_state(now, &self.state, &remote) {
            self.counters.trips += 1;
            error!(?latch, power_w = crate::safety::PowerProtect::power(&self.state), "safety trip: damping latched until an operator reset");
        }
        let state = &self.state;
        match self.state_pub.publish_with(|p| *p = *state) {
            Ok(_) => self.counters.states_published += 1,
            Err(e) => self.bus_error("publish LowState", &e),
        }
    }

    fn take_inputs(&mut self, now: u64) {
        match self.cmd_sub.latest() {
            Ok(Some(sample)) => {
                self.command = *sample.payload();
                self.counters.commands += 1;
                self.supervisor.on_command(now);
            }
            Ok(None) => {}
            Err(e) => self.bus_error("receive LowCmd", &e),
        }
        self.counters.invalid_commands = self.cmd_sub.stats().invalid;
        loop {
            match self.op_sub.receive() {
                Ok(Some(sample)) => {
                    let Some(mode) = sample.payload().mode() else { continue };
                    if let Some(latch) = self.supervisor.on_operator(mode) {
                        self.counters.trips += 1;
                        error!(?latch, "operator e-stop: damping latched until reset");
                    } else if mode == msgs::OperatorMode::Reset {
                        info!("operator reset");
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    self.bus_error("receive OperatorCommand", &e);
                    break;
                }
            }
        }
    }

    fn step_supervisor(&mut self, now: u64) -> Action {
        let (action, change) = self.supervisor.step(now);
        if let Some(t) = change {
            match t.to {
                Action::Forward | Action::Passive => info!(from = ?t.from, to = ?t.to, "safety"),
                Action::Damp(reason) => warn!(from = ?t.from, ?reason, "safety: damping"),
            }
        }
        match action {
            Action::Passive => self.counters.passive_cycles += 1,
            Action::Damp(_) => self.counters.damping_cycles += 1,
            Action::Forward => self.counters.forward_cycles += 1,
        }
        action
    }

    fn build_command(&mut self, action: Action) {
        match action {
            Action::Passive => self.tx = LowCmdDatagram::passive(),
            Action::Damp(_) => self.tx = self.damping,
            Action::Forward => {
                let mut cmd = self.command;
                let limits = if self.supervisor.clamps_enabled() { apply_limits(&mut cmd) } else { Default::default() };
                self.tx = LowCmdDatagram::passive();
                let sat = low_cmd_to_datagram(&cmd, &mut self.tx);
                let clamped = (limits.position.count_ones() + limits.velocity.count_ones() + limits.torque.count_ones() + limits.mode.count_ones()) as u64;
                self.counters.clamped_values += clamped;
                self.counters.saturated_values += sat.count() as u64;
                if (limits.any() || sat.any()) && self.log_limits.check().is_some() {
                    warn!(?limits, ?sat, "command clamped / saturated (bit i = motor i)");
                }
            }
        }
        self.tx.encode(&mut self.tx_bytes);
    }

    fn send(&mut self) {
        if self.cfg.dry_run {
            if let Some(more) = self.log_tx.check() {
                let m = &self.tx.motors[0];
                info!(suppressed = more, motor0 = ?m, crc = format!("0x{:08X}", crate::crc::stored_crc(&self.tx_bytes).unwrap_or(0)), "dry-run: not sent");
            }
            return;
        }
        match self.socket.send(&self.tx_bytes) {
            Ok(_) => self.counters.sent += 1,
            Err(e) => {
                self.counters.send_errors += 1;
                if let Some(more) = self.log_tx.check() {
                    warn!(error = %e, suppressed = more, "send failed");
                }
            }
        }
    }

    fn publish_stats(&mut self, now: u64, action: Action) {
        let mut stats = LoopStats::default();
        stats.set_process_name("hal");
        stats.period_us = self.cfg.period_ns() as f64 / 1000.0;
        self.jitter.flush_into(&mut stats);
        stats.invalid_inputs = std::mem::take(&mut self.window_rejected);
        stats.dropped_inputs = std::mem::take(&mut self.window_dropped);
        stats.state_code = action.code();
        self.window_start_ns = now;
        if let Err(e) = self.stats_pub.publish_with(|p| *p = stats) {
            self.bus_error("publish LoopStats", &e);
        }
    }

    fn bus_error(&mut self, what: &str, e: &BusError) {
        self.counters.bus_errors += 1;
        if let Some(more) = self.log_bus.check() {
            warn!(error = %e, suppressed = more, "{what} failed");
        }
    }
}
