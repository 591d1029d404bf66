//! The bridge's loops on the bus: real time and lock-step.
//!
//! Both publish, per tick, a LowState, a GroundTruth and the tick's ScenarioEvents, and a
//! LoopStats every `stats-period-ms`. LowCmds are drained every tick: `msgs::Validate` rejects
//! NaN/negative gains at the subscriber, the bridge rejects what the motor board could not take
//! (gains or torque beyond the wire range, unknown modes); both are counted in
//! `LoopStats.invalid_inputs`.
//!
//! - **Real time**: one tick per period, robot time locked to the wall clock (ticks that fell
//!   due during a stall run back to back, see [`crate::pacer`]). The joints are damped once no
//!   valid LowCmd arrived for `command-timeout-ms` (like the A1's boards).
//! - **Lock-step**: after publishing tick k the bridge waits for a valid LowCmd whose
//!   `robot_time_ns` answers it. A wall-clock liveness watchdog (`liveness-timeout-ms` since the
//!   last valid LowCmd, or, before the first, `startup-timeout-ms` since the bridge began waiting
//!   for it) fires if the controller falls silent: the simulation then advances in real time with
//!   damping until valid commands return. Only the first tick, which no controller can answer, is
//!   always damped, and it is one tick however late the bridge wakes, so a run does not depend on
//!   how fast its controller starts or how loaded the machine is.

use std::time::{Duration, Instant};

use msgs::process::{shutdown_requested, JitterWindow, RateLimiter};
use msgs::{Bus, BusError, GroundTruth, LoopStats, LowCmd, LowState, ScenarioEvent, TopicPublisher, TopicSubscriber};
use tracing::{info, warn};

use crate::bridge::{Bridge, DriveState};
use crate::config::{BridgeConfig, ClockMode};
use crate::gate::{Gate, GateDecision};
use crate::pacer::Pacer;

/// Most ticks run back to back after a late wake-up (real-time clock).
const MAX_BURST: u64 = 20;

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct RunSummary {
    /// Ticks published.
    pub ticks: u64,
    /// Robot time at the end, s.
    pub robot_time_s: f64,
    /// Valid commands applied.
    pub commands: u64,
    /// Commands rejected (by validation or by the board rules).
    pub invalid_commands: u64,
    /// Ticks run with damping.
    pub damping_ticks: u64,
    /// Real-time ticks given up because the simulation fell too far behind the wall clock.
    pub slipped_ticks: u64,
    /// `Some(success)` if the scenario ended.
    pub success: Option<bool>,
    /// Lock-step gates passed (a final plan answered the state).
    pub gates_passed: u64,
    /// Gates given up (no final plan within the timeout; the gate was then suspended).
    pub gates_given_up: u64,
    /// Wall time spent waiting at gates, s.
    pub gate_wait_s: f64,
    /// The referee's verdict on the true state (fall, deviation, slip, latency).
    #[serde(flatten)]
    pub verdict: crate::judge::Verdict,
}

struct Ports {
    low_state: TopicPublisher<LowState>,
    ground_truth: TopicPublisher<GroundTruth>,
    events: TopicPublisher<ScenarioEvent>,
    stats: TopicPublisher<LoopStats>,
    low_cmd: TopicSubscriber<LowCmd>,
}

/// Runs the bridge on `bus` until shutdown, or the scenario's end if `exit-on-end`.
pub fn run(bus: &Bus, config: &BridgeConfig, bridge: &mut Bridge) -> Result<RunSummary, BusError> {
    let mut ports = Ports {
        low_state: bus.publisher::<LowState>()?,
        ground_truth: bus.publisher::<GroundTruth>()?,
        events: bus.publisher::<ScenarioEvent>()?,
        stats: bus.publisher::<LoopStats>()?,
        low_cmd: bus.subscriber::<LowCmd>(64)?,
    };
    let mut lp = LoopState::new(config);
    info!(clock = ?config.clock, rate_hz = config.rate_hz, "sim_bridge running");
    let period = Duration::from_secs_f64(1.0 / config.rate_hz);
    let mut pacer = Pacer::new(period.as_nanos() as u64, MAX_BURST);
    let liveness = Duration::from_secs_f64(config.liveness_timeout_ms * 1e-3);
    let startup = Duration::from_secs_f64(config.startup_timeout_ms * 1e-3);
    let command_timeout = Duration::from_secs_f64(config.command_timeout_ms * 1e-3);
    let mut paced = false;
    let mut first_wait: Option<Instant> = None;
    // READY once every port is open; the watchdog helper keeps systemd fed while this loop beats.
    let sd = msgs::process::SystemdNotify::ready("sim_bridge: ports open");
    let beat = sd.heartbeat();
    'run: while !shutdown_requested() {
        beat.beat();
        // How many ticks to run now, and whether damped.
        let (ticks, damp) = match config.clock {
            ClockMode::RealTime => {
                let (due, late) = pacer.wait();
                lp.jitter.record(late as f64 * 1e-3);
                drain(&mut ports, bridge, &mut lp)?;
                (due, bridge.commands_stale(Instant::now(), command_timeout))
            }
            ClockMode::LockStep if lp.last_published_ns.is_none() => {
                // The first tick answers no published state, so no controller can have answered
                // it: exactly one damped tick. Through the pacer a late wake-up ran the overdue
                // ticks back to back, and a loaded machine started the same run with 2-4 damped
                // ticks (one Table II trial fell in one run and not in another).
                (1, true)
            }
            ClockMode::LockStep => {
                let answered_at = bridge.robot_time_ns();
                loop {
                    drain(&mut ports, bridge, &mut lp)?;
                    let now = Instant::now();
                    let (plan_t0, plan_final) = bridge.last_plan();
                    let seen = lp.last_published_ns == Some(answered_at);
                    let decision = if seen { lp.gate.decide(answered_at, bridge.last_answered_ns(), plan_t0, plan_final, now) } else { GateDecision::Open };
                    match decision {
                        GateDecision::Passed => {
                            paced = false;
                            break (1, false);
                        }
                        GateDecision::Wait => {
                            // The planner is solving: no command watchdog while the gate holds.
                            if shutdown_requested() {
                                break 'run;
                            }
                            let _ = ports.low_cmd.wait(Duration::from_millis(1))?;
                            continue;
                        }
                        GateDecision::GaveUp if bridge.last_answered_ns().is_some_and(|t| t >= answered_at) => {
                            // The state was answered (from an older plan); its command is old in
                            // wall time only because the gate held it, which is no failure.
                            paced = false;
                            break (1, false);
                        }
                        GateDecision::Open | GateDecision::GaveUp => {}
                    }
                    // Before the first answer the watchdog counts from the first wait, not from
                    // start-up: a controller still setting up would otherwise get a load-dependent
                    // number of damped ticks, and a lock-step run would depend on the machine.
                    let stale = if seen && bridge.last_answered_ns().is_none() {
                        now.saturating_duration_since(*first_wait.get_or_insert(now)) > startup
                    } else {
                        bridge.commands_stale(now, liveness)
                    };
                    if stale {
                        // Watchdog: advance in real time, damped.
                        if !paced {
                            pacer.restart();
                            paced = true;
                        }
                        let (due, late) = pacer.wait();
                        lp.jitter.record(late as f64 * 1e-3);
                        break (due, true);
                    }
                    if bridge.last_answered_ns().is_some_and(|t| t >= answered_at) {
                        // No due time in lock-step: nothing goes into the wake-lateness window
                        // (the wait for the answer is the stack's latency, which the judge reports).
                        paced = false;
                        break (1, false);
                    }
                    if shutdown_requested() {
                        break 'run;
                    }
                    let _ = ports.low_cmd.wait(Duration::from_millis(1))?;
                }
            }
        };
        for _ in 0..ticks {
            if let Err(e) = bridge.tick(damp) {
                warn!(error = %e, "simulation step refused; stopping");
                break 'run;
            }
            publish_tick(&mut ports, bridge, &mut lp, damp)?;
            if bridge.ended().is_some() && config.exit_on_end {
                break 'run;
            }
        }
    }
    lp.slipped = pacer.slipped();
    publish_stats(&mut ports, bridge, &mut lp, true)?;
    Ok(RunSummary {
        ticks: lp.ticks,
        robot_time_s: bridge.robot_time_ns() as f64 * 1e-9,
        commands: bridge.accepted(),
        invalid_commands: lp.invalid_total(bridge, &ports),
        damping_ticks: lp.damping_ticks,
        slipped_ticks: lp.slipped,
        success: bridge.ended(),
        gates_passed: lp.gate.counts().0,
        gates_given_up: lp.gate.counts().1,
        gate_wait_s: lp.gate.counts().2.as_secs_f64(),
        verdict: lp.judge.verdict(),
    })
}

struct LoopState {
    ticks: u64,
    damping_ticks: u64,
    jitter: JitterWindow,
    stats_period: Duration,
    last_stats: Instant,
    reported_invalid: u64,
    reported_lost: u64,
    window_start_ticks: u64,
    period_us: f64,
    log_limit: RateLimiter,
    slipped: u64,
    judge: crate::judge::Judge,
    gate: Gate,
    /// Robot time of the last published LowState: the gate holds only a state the stack has
    /// seen (before the first tick nothing was published, so nothing can answer it).
    last_published_ns: Option<u64>,
}

impl LoopState {
    fn new(config: &BridgeConfig) -> Self {
        let period_us = 1e6 / config.rate_hz;
        Self {
            ticks: 0,
            damping_ticks: 0,
            jitter: JitterWindow::new(4096, period_us),
            stats_period: Duration::from_secs_f64(config.stats_period_ms * 1e-3),
            last_stats: Instant::now(),
            reported_invalid: 0,
            reported_lost: 0,
            window_start_ticks: 0,
            period_us,
            log_limit: RateLimiter::new(Duration::from_secs(1)),
            slipped: 0,
            judge: crate::judge::Judge::new(),
            last_published_ns: None,
            gate: Gate::new(config.wait_for_trajectory, config.gate_ms, config.gate_timeout_ms, config.gate_startup_timeout_ms),
        }
    }

    fn invalid_total(&self, bridge: &Bridge, ports: &Ports) -> u64 {
        bridge.rejected() + ports.low_cmd.stats().invalid
    }
}

fn drain(ports: &mut Ports, bridge: &mut Bridge, lp: &mut LoopState) -> Result<(), BusError> {
    loop {
        let limit = &mut lp.log_limit;
        let sample = ports.low_cmd.receive_with(|e| {
            if let Some(n) = limit.check() {
                warn!(error = %e, suppressed = n, "invalid LowCmd rejected");
            }
        })?;
        let Some(sample) = sample else { return Ok(()) };
        lp.judge.answered(sample.payload().robot_time_ns, Instant::now());
        let offered = bridge.offer(sample.payload(), Instant::now());
        if offered.is_ok() {
            lp.gate.observe(sample.payload().plan_final == 1, sample.payload().plan_t0_robot_ns);
        }
        if let Err(e) = offered {
            if let Some(n) = lp.log_limit.check() {
                warn!(error = %e, suppressed = n, "LowCmd refused by the motor-board rules");
            }
        }
    }
}

fn publish_tick(ports: &mut Ports, bridge: &mut Bridge, lp: &mut LoopState, damp: bool) -> Result<(), BusError> {
    let t = bridge.robot_time_ns();
    let sensors = *bridge.sensors();
    let modes = bridge.motor_modes(damp);
    let header = ports.low_state.publish_with(|s| crate::convert::fill_low_state(s, t, &sensors, &modes))?;
    lp.judge.published(t, Instant::now());
    lp.last_published_ns = Some(t);
    let map = *bridge.runner().simulator().motor_map();
    let radius = bridge.foot_radius();
    let feet = bridge.runner().foot_positions().unwrap_or([nalgebra::Vector3::zeros(); robot::NUM_LEGS]);
    let state = bridge.state();
    let contact_points: [nalgebra::Vector3<f64>; robot::NUM_LEGS] = std::array::from_fn(|i| feet[i] - nalgebra::Vector3::z() * radius);
    for (_, e) in bridge.events() {
        lp.judge.event(&e);
    }
    lp.judge.observe(t, state.base_position(), &state.base_rotation(), &contact_points, state.contact_mask);
    lp.judge.observe_body_contact(t, bridge.body_contact_mask(), bridge.drive() == DriveState::Commanded);
    ports.ground_truth.publish_with(|g| crate::convert::fill_ground_truth(&mut g.state, t, header.seq, state, &map, &feet, radius))?;
    let events: [Option<(u64, sim::scenario::FiredEvent)>; crate::bridge::MAX_TICK_EVENTS] = {
        let mut a = [None; crate::bridge::MAX_TICK_EVENTS];
        for (slot, e) in a.iter_mut().zip(bridge.events()) {
            *slot = Some(e);
        }
        a
    };
    for (time, e) in events.iter().flatten() {
        ports.events.publish_with(|ev| crate::convert::fill_event(ev, *time, e))?;
        info!(event = ?e, robot_time_s = *time as f64 * 1e-9, "scenario event");
    }
    lp.ticks += 1;
    if damp {
        lp.damping_ticks += 1;
    }
    if lp.last_stats.elapsed() >= lp.stats_period {
        publish_stats(ports, bridge, lp, false)?;
    }
    Ok(())
}

fn publish_stats(ports: &mut Ports, bridge: &Bridge, lp: &mut LoopState, _final: bool) -> Result<(), BusError> {
    let invalid = lp.invalid_total(bridge, ports);
    let lost = ports.low_cmd.stats().lost;
    let mut stats = LoopStats::default();
    stats.set_process_name("sim_bridge");
    lp.jitter.flush_into(&mut stats);
    stats.iterations = lp.ticks - lp.window_start_ticks;
    stats.period_us = lp.period_us;
    stats.invalid_inputs = invalid - lp.reported_invalid;
    stats.dropped_inputs = lost - lp.reported_lost;
    stats.state_code = bridge.drive() as u32;
    lp.reported_invalid = invalid;
    lp.reported_lost = lost;
    lp.window_start_ticks = lp.ticks;
    lp.last_stats = Instant::now();
    ports.stats.publish(&stats)?;
    if bridge.drive() == DriveState::Damping {
        if let Some(n) = lp.log_limit.check() {
            warn!(suppressed = n, "no valid LowCmd: joints damped");
        }
    }
    Ok(())
}
