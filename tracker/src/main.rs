//! `tracker`: wakes on each `EstimatedState`, publishes `LowCmd`.
//!
//! What it follows, in order of precedence:
//! 1. **Damping** (kp = 0, kd = `damping-kd`, no torque) when the estimator is silent for
//!    `estimator-timeout-ms` of wall clock (its liveness), when the estimate is flagged
//!    `stale input`, on an operator `Damp` or a latched `EStop`. It says so in its log.
//! 2. **The newest valid Trajectory** while its knots cover the estimate's robot time (an invalid
//!    one is rejected, counted and logged; the last good one stays).
//! 3. **The stand reference** otherwise (no plan yet, plan expired, planner silent for
//!    `planner-timeout-ms` of robot time, or an operator `Stand`), re-anchored at the robot's base
//!    x, y and yaw each time it is entered.
//!
//! Each `LowCmd` names the plan it followed (`trajectory_id`, `plan_t0_robot_ns`, `plan_final`).
//! A plan that arrives while no new estimate has come re-answers the last estimate (if it is
//! younger than the estimator timeout): the lock-step gate of `sim_bridge` holds the simulation
//! at a state until a final plan has answered it.
//!
//! A bus error inside the loop is counted, logged at most once a second and survived: the tick
//! degrades (no estimate: damping after the estimator timeout; operator channel unreadable:
//! damping; no plan update: the last good plan) and the next tick retries. Only set-up errors end
//! the process. `LoopStats.jitter_*` is the wake lateness (estimate published → tick started);
//! the exit summary's `compute_*` is the tick's compute time (wake-up → LowCmd sent), and
//! `deadline_misses` counts ticks whose compute time exceeds `deadline-us`.

use std::time::{Duration, Instant};

use clap::Parser;
use msgs::process::{init, load_config_with, shutdown_requested, BusFaults, CommonArgs, JitterWindow, RateLimiter};
use msgs::{monotonic_ns, Bus, EstimatedState, LoopStats, LowCmd, MotorCmd, OperatorCommand, OperatorMode, Trajectory, WaitOutcome, HEALTH_STALE_INPUT};
use serde::{Deserialize, Serialize};
use tracing::{error, info, warn};
use tracker::{Following, StandConfig, StandPlanner, StandReference, TrackingLaw};

#[derive(Parser)]
#[command(about = "Hybrid LQR tracker: follows the planner's trajectories, falls back to standing")]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Track the simulator's GroundTruth instead of the estimator's EstimatedState (debugging, or
    /// before an estimator exists).
    #[arg(long)]
    ground_truth: bool,
    /// Overrides `process.estimator-timeout-ms`. A lock-step stack whose bridge waits for the
    /// planner (`sim_bridge --wait-for-trajectory`) raises it above the planner's solve time: the
    /// estimator is silent then because the simulation is paused, not because it failed.
    #[arg(long)]
    estimator_timeout_ms: Option<f64>,
}

/// The state input: the estimator's, or the simulator's ground truth in the same layout.
enum StateInput {
    Estimate(msgs::TopicSubscriber<EstimatedState>),
    Truth(msgs::TopicSubscriber<msgs::GroundTruth>),
}

impl StateInput {
    fn wake_source(&self) -> &dyn msgs::WakeSource {
        match self {
            StateInput::Estimate(s) => s,
            StateInput::Truth(s) => s,
        }
    }
    fn latest(&mut self, on_invalid: impl FnMut(&msgs::ValidationError)) -> Result<Option<EstimatedState>, msgs::BusError> {
        Ok(match self {
            StateInput::Estimate(s) => s.latest_with(on_invalid)?.map(|x| *x),
            StateInput::Truth(s) => s.latest_with(on_invalid)?.map(|x| x.state),
        })
    }
    fn stats(&self) -> msgs::service::SubscriberStats {
        match self {
            StateInput::Estimate(s) => s.stats(),
            StateInput::Truth(s) => s.stats(),
        }
    }
}

/// Process settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
struct ProcessConfig {
    /// Wall-clock silence of the estimator after which the tracker damps, ms.
    estimator_timeout_ms: f64,
    /// Robot time past the plan's last knot after which the planner counts as silent, ms.
    planner_timeout_ms: f64,
    /// Damping gain while damping, N·m·s/rad.
    damping_kd: f64,
    /// A tick (wake to publish) longer than this counts as a deadline miss, µs.
    deadline_us: f64,
}

impl Default for ProcessConfig {
    fn default() -> Self {
        Self { estimator_timeout_ms: 50.0, planner_timeout_ms: 100.0, damping_kd: 3.0, deadline_us: 500.0 }
    }
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
struct TrackerConfig {
    process: ProcessConfig,
    stand: StandConfig,
    law: LawConfig,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
struct LawConfig {
    /// How far ahead of the estimate the motor boards' targets are taken on the plan, ms (one
    /// tick: the board evaluates its PD after the step; 0 takes the sample's reference).
    board_lookahead_ms: f64,
}

impl Default for LawConfig {
    fn default() -> Self {
        Self { board_lookahead_ms: tracker::law::DEFAULT_BOARD_LOOKAHEAD_S * 1e3 }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Damping = 0,
    Stand = 1,
    Track = 2,
}

fn damping(est: Option<&EstimatedState>, kd: f64) -> [MotorCmd; robot::NUM_MOTORS] {
    std::array::from_fn(|i| MotorCmd {
        q: est.map_or(0.0, |e| e.joint_q[i]),
        dq: 0.0,
        tau: 0.0,
        kp: 0.0,
        kd,
        motor_mode: robot::wire::MODE_SERVO,
        _pad: [0; 7],
    })
}

fn main() {
    let args = Args::parse();
    let cfg: TrackerConfig = match load_config_with(args.common.config.as_deref(), &args.common.set, args.common.print_config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("tracker: {e}");
            std::process::exit(2);
        }
    };
    if args.common.print_config {
        return;
    }
    let mut cfg = cfg;
    if let Some(t) = args.estimator_timeout_ms {
        if !(t.is_finite() && t > 0.0) {
            eprintln!("tracker: --estimator-timeout-ms must be > 0");
            std::process::exit(2);
        }
        cfg.process.estimator_timeout_ms = t;
    }
    let ctx = init("tracker", &args.common);
    if let Err(e) = run(&ctx.prefix, &cfg, args.common.poll, args.ground_truth) {
        error!("{e}");
        std::process::exit(1);
    }
}

fn run(prefix: &str, cfg: &TrackerConfig, poll: bool, ground_truth: bool) -> Result<(), Box<dyn std::error::Error>> {
    let pc = &cfg.process;
    info!("building the stand reference (stance linearisation + Riccati)");
    let stand_planner = StandPlanner::new(&cfg.stand)?;
    let model = dynamics::Model::a1()?;
    let map = dynamics::MotorMap::new(&model)?;
    let mut law = TrackingLaw::new(model, map).with_board_lookahead(cfg.law.board_lookahead_ms * 1e-3);

    let bus = Bus::new(prefix, "tracker")?;
    let mut est_sub = if ground_truth {
        warn!("tracking GroundTruth (simulation only), not the estimator");
        StateInput::Truth(bus.subscriber::<msgs::GroundTruth>(4)?)
    } else {
        StateInput::Estimate(bus.subscriber::<EstimatedState>(4)?)
    };
    let mut plan_sub = bus.subscriber::<Trajectory>(2)?;
    let mut op_sub = bus.subscriber::<OperatorCommand>(8)?;
    let mut cmd_pub = bus.publisher::<LowCmd>()?;
    let mut stats_pub = bus.publisher::<LoopStats>()?;

    let est_timeout = Duration::from_secs_f64(pc.estimator_timeout_ms * 1e-3);
    // The plan followed, and one that waits for its start (tracker::Handover).
    let mut plans: tracker::Handover<msgs::Received<Trajectory>> = tracker::Handover::default();
    let mut incoming: Option<msgs::Received<Trajectory>> = None;
    let mut stand: Option<StandReference> = None;
    let mut mode = Mode::Damping;
    let mut operator = OperatorMode::Track;
    let mut estop = false;
    let mut last_est_wall = Instant::now();
    let mut last_est: Option<EstimatedState> = None;
    // LoopStats: `jitter_*` = wake lateness (estimate published → tick starts), `deadline_misses`
    // = ticks whose compute time (tick start → LowCmd sent) exceeds `deadline-us`.
    let mut lateness = JitterWindow::new(4096, f64::INFINITY);
    let mut compute = JitterWindow::new(4096, pc.deadline_us);
    // The compute_run run, for the exit summary (LoopStats windows are flushed every second).
    let mut run_compute = JitterWindow::new(1 << 17, pc.deadline_us);
    let mut run_lateness = JitterWindow::new(1 << 17, f64::INFINITY);
    let mut faults = BusFaults::new();
    let mut last_stats = Instant::now();
    let mut reject_log = RateLimiter::new(Duration::from_secs(1));
    let (mut ticks, mut plan_ticks, mut damping_ticks, mut reanswers) = (0u64, 0u64, 0u64, 0u64);
    // Plan ticks by what the law followed: nominal, forward ext., backward ext., last matching.
    let mut following = [0u64; 4];
    let (mut reported_lost, mut reported_invalid) = (0u64, 0u64);
    let mut silent_logged = false;
    info!(prefix, "tracker running");
    // READY once every port is open; the watchdog helper keeps systemd fed while this loop beats.
    let sd = msgs::process::SystemdNotify::ready("tracker: ports open");
    let beat = sd.heartbeat();

    while !shutdown_requested() {
        beat.beat();
        // Bus errors inside the loop never end the process: each is counted and logged
        // (rate-limited) and the tick degrades — no estimate: the silent-estimator path (damping
        // after `estimator-timeout-ms`); no operator channel: damping (an e-stop could be
        // missed); no new plan: the last good one; a failed publish: retried next tick.
        let mut op_unreadable = false;
        if !poll {
            // A new plan wakes the tracker as a new estimate does: it re-answers the last state
            // at once (the lock-step gate waits for that answer) instead of at the timeout.
            match faults.check(
                "wait on EstimatedState or Trajectory",
                "polling in 1 ms",
                msgs::wait_any(&[est_sub.wake_source(), &plan_sub], Duration::from_millis(10)),
            ) {
                Some(WaitOutcome::Interrupted) => continue,
                Some(_) => {}
                None => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        let tick_start = monotonic_ns();
        // Operator commands and the newest plan (switched between ticks, never inside one).
        loop {
            let Some(next) = faults.check("receive OperatorCommand", "damping until it works", op_sub.receive()) else {
                op_unreadable = true;
                break;
            };
            let Some(op) = next else { break };
            match op.mode() {
                Some(OperatorMode::EStop) => {
                    estop = true;
                    warn!("operator e-stop: damping (latched until Reset)");
                }
                Some(OperatorMode::Reset) => {
                    estop = false;
                    operator = OperatorMode::Damp;
                    info!("operator reset: damping until told otherwise");
                }
                Some(m) => {
                    operator = m;
                    info!(mode = ?m, "operator command");
                }
                None => {}
            }
        }
        let newest_plan = plan_sub.latest_with(|e| {
            if let Some(n) = reject_log.check() {
                warn!(error = %e, suppressed = n, "rejected Trajectory; keeping the last good one");
            }
        });
        let mut new_plan = false;
        if let Some(Some(p)) = faults.check("receive Trajectory", "keeping the last good plan", newest_plan) {
            incoming = Some(p);
            new_plan = true;
        }

        let newest_est = est_sub.latest(|e| {
            if let Some(n) = reject_log.check() {
                warn!(error = %e, suppressed = n, "rejected EstimatedState");
            }
        });
        let newest_est = faults.check("receive EstimatedState", "treated as no estimate", newest_est);
        if newest_est.is_none() {
            // Back off: the wake-up event stays pending, so retrying at once would spin.
            std::thread::sleep(Duration::from_millis(1));
        }
        // A plan that arrives after its state was answered re-answers that state (the lock-step
        // gate waits for the answer from a final plan; in real time the next estimate would do).
        let fresh = newest_est.flatten();
        let reanswer = fresh.is_none() && new_plan && last_est_wall.elapsed() <= est_timeout;
        let Some(est) = fresh.or(if reanswer { last_est } else { None }) else {
            if last_est_wall.elapsed() > est_timeout {
                if !silent_logged {
                    warn!(silence_ms = last_est_wall.elapsed().as_secs_f64() * 1e3, "estimator silent: damping");
                    silent_logged = true;
                }
                mode = Mode::Damping;
                stand = None;
                let kd = pc.damping_kd;
                let r = cmd_pub.publish_with(|c| {
                    c.motors = damping(last_est.as_ref(), kd);
                    c.estimated_state_seq = last_est.as_ref().map_or(0, |e| e.header.seq);
                    c.robot_time_ns = last_est.as_ref().map_or(0, |e| e.robot_time_ns);
                });
                let _ = faults.check("publish LowCmd", "retrying next tick", r);
            }
            continue;
        };
        if silent_logged {
            info!("estimator back");
            silent_logged = false;
        }
        let e: &EstimatedState = &est;
        if let Some(p) = incoming.take() {
            plans.offer(p, e.robot_time_ns);
        }
        let plan = plans.at(e.robot_time_ns);
        if !reanswer {
            last_est_wall = Instant::now();
            // Wake lateness: the estimate was published at its stamp; this tick started handling it now.
            let late_us = tick_start.saturating_sub(e.header.stamp_ns) as f64 / 1e3;
            lateness.record(late_us);
            run_lateness.record(late_us);
        }

        let want_damping = estop || op_unreadable || operator == OperatorMode::Damp || e.has_health(HEALTH_STALE_INPUT);
        let plan_live = plan.as_ref().is_some_and(|p| e.robot_time_ns < p.end_robot_ns().saturating_add((pc.planner_timeout_ms * 1e6) as u64));
        let mut out = None;
        let mut traj_id = 0;
        let (mut plan_t0, mut plan_final) = (0u64, 0u8);
        let new_mode = if want_damping {
            Mode::Damping
        } else if operator == OperatorMode::Track && plan_live {
            let p = plan.as_ref().expect("live plan");
            out = law.track(p, e);
            traj_id = p.trajectory_id;
            (plan_t0, plan_final) = (p.t0_robot_ns, p.final_plan);
            if out.is_some() {
                Mode::Track
            } else {
                Mode::Stand
            }
        } else {
            Mode::Stand
        };
        if new_mode != mode {
            info!(from = ?mode, to = ?new_mode, "mode change");
            if new_mode == Mode::Stand || stand.is_none() {
                let r = stand_planner.anchored(e.base_position[0], e.base_position[1], robot::attitude::yaw(&e.base_orientation_xyzw));
                stand = Some(r);
            }
            mode = new_mode;
        }
        let motors = match mode {
            Mode::Damping => {
                damping_ticks += 1;
                damping(Some(e), pc.damping_kd)
            }
            Mode::Track => {
                plan_ticks += 1;
                let o = out.expect("tracked");
                following[match o.following {
                    Following::Nominal => 0,
                    Following::ForwardExtension => 1,
                    Following::BackwardExtension => 2,
                    _ => 3,
                }] += 1;
                o.motors
            }
            Mode::Stand => {
                (traj_id, plan_t0, plan_final) = (0, 0, 0);
                let r =
                    stand.get_or_insert_with(|| stand_planner.anchored(e.base_position[0], e.base_position[1], robot::attitude::yaw(&e.base_orientation_xyzw)));
                let o = law.stand(r, e);
                debug_assert_eq!(o.following, Following::Stand);
                o.motors
            }
        };
        let (seq, t) = (e.header.seq, e.robot_time_ns);
        let r = cmd_pub.publish_with(|c| {
            c.motors = motors;
            c.estimated_state_seq = seq;
            c.robot_time_ns = t;
            c.trajectory_id = traj_id;
            c.plan_t0_robot_ns = plan_t0;
            c.plan_final = plan_final;
        });
        let _ = faults.check("publish LowCmd", "retrying next tick", r);
        // Compute time: from the wake-up (before receiving and validating) to the command sent.
        let compute_us = (monotonic_ns() - tick_start) as f64 / 1e3;
        compute.record(compute_us);
        run_compute.record(compute_us);
        ticks += 1;
        reanswers += reanswer as u64;
        last_est = Some(*e);

        if last_stats.elapsed() > Duration::from_secs(1) {
            let s = est_sub.stats();
            let ps = plan_sub.stats();
            let mut c = LoopStats::default();
            compute.flush_into(&mut c);
            let r = stats_pub.publish_with(|l| {
                l.set_process_name("tracker");
                lateness.flush_into(l);
                l.iterations = c.iterations;
                l.deadline_misses = c.deadline_misses;
                l.dropped_inputs = s.lost - reported_lost;
                l.invalid_inputs = s.invalid + ps.invalid - reported_invalid;
                l.state_code = mode as u32;
            });
            let _ = faults.check("publish LoopStats", "window dropped", r);
            reported_lost = s.lost;
            reported_invalid = s.invalid + ps.invalid;
            last_stats = Instant::now();
        }
    }
    sd.stopping();
    let mut compute_run = LoopStats::default();
    run_compute.flush_into(&mut compute_run);
    let mut late = LoopStats::default();
    run_lateness.flush_into(&mut late);
    info!(ticks, plan_ticks, damping_ticks, bus_errors = faults.total(), "tracker stopping");
    println!(
        "HILQR_SUMMARY {{\"ticks\":{ticks},\"plan_ticks\":{plan_ticks},\"damping_ticks\":{damping_ticks},\"reanswers\":{reanswers},\"invalid_trajectories\":{},\"compute_p50_us\":{:.1},\"compute_p99_us\":{:.1},\"compute_max_us\":{:.1},\"deadline_misses\":{},\"jitter_p50_us\":{:.1},\"jitter_p99_us\":{:.1},\"jitter_max_us\":{:.1},\"bus_errors\":{},\"following\":{{\"nominal\":{},\"forward_extension\":{},\"backward_extension\":{},\"last_matching\":{}}}}}",
        plan_sub.stats().invalid,
        compute_run.jitter_p50_us,
        compute_run.jitter_p99_us,
        compute_run.jitter_max_us,
        compute_run.deadline_misses,
        late.jitter_p50_us,
        late.jitter_p99_us,
        late.jitter_max_us,
        faults.total(),
        following[0],
        following[1],
        following[2],
        following[3]
    );
    Ok(())
}
