//! `planner`: HiLQR MPC on the A1 (paper IV) as a process of the stack.
//!
//! Wakes on `EstimatedState`; plans from the estimates [`planner_process::admit`] admits (one
//! solve at a time on the solver thread; in real time the newest estimate waits for the next
//! solve and a contact-mask change cancels the solve in progress); publishes every plan the
//! solver thread hands back (improved iterates in real time, and each solve's final plan).
//! Bad input — a rejected, stale or too old estimate — stops publication until a good estimate
//! arrives, and the log says so; the tracker then holds the last plan and stands when it runs
//! out. The process never commands motors, so it has no damping of its own to fall back to.
//!
//! At exit a `HILQR_SUMMARY {json}` line: solves, plans, iterations and solve times
//! (p50/p99/max), warm starts, replan rate, skipped and withheld counts.

use std::time::{Duration, Instant};

use clap::Parser;
use dynamics::StanceSet;
use hilqr::SolveStatus;
use msgs::process::{init, load_config_with, shutdown_requested, BusFaults, CommonArgs, JitterWindow, RateLimiter, SystemdNotify};
use msgs::{monotonic_ns, Bus, EstimatedState, LoopStats, Trajectory, WaitOutcome};
use planner::A1;
use planner_process::worker::{self, FromWorker, Job, SolveSummary};
use planner_process::{Admission, Clock, PlannerConfig, Skip};
use tracing::{error, info, warn};

#[derive(Parser)]
#[command(about = "HiLQR MPC planner: EstimatedState in, Trajectory out")]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// lock-step: solve on the gate grid with an iteration cap (deterministic); real-time: the
    /// newest state, the 0.25 s budget, intermediate iterates.
    #[arg(long, value_enum, default_value = "real-time")]
    clock: Clock,
    /// Track this recorded gait (a `gait_reference` file) instead of the stand; overrides the
    /// settings file's `gait-reference`.
    #[arg(long)]
    gait_reference: Option<std::path::PathBuf>,
}

fn main() {
    let args = Args::parse();
    let cfg: PlannerConfig = match load_config_with::<PlannerConfig>(args.common.config.as_deref(), &args.common.set, args.common.print_config) {
        Ok(c) => PlannerConfig { gait_reference: args.gait_reference.clone().or(c.gait_reference), ..c },
        Err(e) => {
            eprintln!("planner: {e}");
            std::process::exit(2);
        }
    };
    if args.common.print_config {
        return;
    }
    let settings = match cfg.mpc_settings(args.clock) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("planner: {e}");
            std::process::exit(2);
        }
    };
    let ctx = init("planner", &args.common);
    if let Err(e) = run(&ctx.prefix, &cfg, args.clock, settings) {
        error!("{e}");
        std::process::exit(1);
    }
}

#[derive(Default)]
struct Counters {
    solves: u64,
    warm: u64,
    finals: u64,
    intermediates: u64,
    skipped_intermediates: u64,
    withheld: u64,
    failed: u64,
    cancelled: u64,
    converged: u64,
    stale: u64,
    too_old: u64,
    rejected: u64,
    first_final_robot_ns: Option<u64>,
    last_final_robot_ns: u64,
    first_solve_ms: Option<f64>,
}

fn run(prefix: &str, cfg: &PlannerConfig, clock: Clock, settings: planner::MpcSettings) -> Result<(), Box<dyn std::error::Error>> {
    let a1 = A1::a1()?;
    let pool = worker::thread_pool(cfg.threads, &cfg.cores)?;
    // Ports first, then the target's gain schedule (about 1 s for a 10 s gait, more on a loaded
    // machine): a lock-step simulation that starts meanwhile sends the state of its first gate
    // once and then waits for a plan that answers it; a subscriber opened after the build would
    // never see that state, and the stack would stall until the gate gives up.
    let bus = Bus::new(prefix, "planner")?;
    let mut est_sub = bus.subscriber::<EstimatedState>(8)?;
    let mut plan_pub = bus.publisher::<Trajectory>()?;
    let mut stats_pub = bus.publisher::<LoopStats>()?;
    let built = Instant::now();
    let publish_intermediate = clock == Clock::RealTime && cfg.publish_intermediate;
    let gait = match &cfg.gait_reference {
        Some(path) => {
            let g = planner_process::gait::load(path, settings.problem.dt)?;
            info!(file = %path.display(), knots = g.knots.len(), events = g.events.len(), gait_start_s = ?cfg.gait_start_s, "target: recorded gait");
            Some(g)
        }
        None => None,
    };
    let w = worker::spawn(&a1, settings, gait.as_ref(), cfg.gait_start_s, pool, publish_intermediate)?;
    let build_ms = built.elapsed().as_secs_f64() * 1e3;
    info!(build_ms, horizon = settings.problem.horizon, clock = ?clock, "target gain schedule computed");

    let sd = SystemdNotify::ready("planner: ports open, target ready");
    let beat = sd.heartbeat();
    info!(prefix, "planner running");

    let mut admission = Admission::new(cfg, clock);
    let mut faults = BusFaults::new();
    let mut skip_log = RateLimiter::new(Duration::from_secs(1));
    let mut reject_log = RateLimiter::new(Duration::from_secs(1));
    let mut hold_logged = false;
    let mut c = Counters::default();
    let mut solve_ms = JitterWindow::new(1 << 16, f64::INFINITY);
    let mut iterations = JitterWindow::new(1 << 16, f64::INFINITY);
    let mut window = JitterWindow::new(4096, f64::INFINITY);
    let (mut busy, mut pending): (Option<Job>, Option<Job>) = (None, None);
    let mut cancelled_this = false;
    let mut last_seq = None;
    let mut last_input = Instant::now();
    let mut input_lost_logged = false;
    let mut last_stats = Instant::now();
    let mut reported_lost = 0;

    while !shutdown_requested() {
        beat.beat();
        // 1. What the solver thread handed back.
        while let Ok(msg) = w.out.try_recv() {
            match msg {
                FromWorker::Plan(buf) => {
                    let is_final = buf.final_plan == 1;
                    if admission.held() {
                        c.withheld += 1;
                    } else {
                        let r = plan_pub.publish_with(|p| *p = *buf);
                        if faults.check("publish Trajectory", "the tracker keeps the last plan", r).is_some() {
                            if is_final {
                                c.finals += 1;
                                c.first_final_robot_ns.get_or_insert(buf.t0_robot_ns);
                                c.last_final_robot_ns = buf.t0_robot_ns;
                            } else {
                                c.intermediates += 1;
                            }
                        }
                    }
                    let _ = w.free.send(buf);
                }
                FromWorker::Done(s) => {
                    busy = None;
                    cancelled_this = false;
                    record_solve(&s, &mut c, &mut solve_ms, &mut iterations, &mut window);
                }
            }
        }
        // 2. The newest estimate.
        match faults.check("wait on EstimatedState", "polling in 1 ms", est_sub.wait(Duration::from_millis(1))) {
            Some(WaitOutcome::Interrupted) => continue,
            Some(_) => {}
            None => std::thread::sleep(Duration::from_millis(1)),
        }
        let mut rejected = false;
        let received = est_sub.latest_with(|e| {
            rejected = true;
            if let Some(n) = reject_log.check() {
                warn!(error = %e, suppressed = n, "rejected EstimatedState: no plans are published until a valid one arrives");
            }
        });
        if rejected {
            c.rejected += 1;
            admission.rejected();
            w.cancel.cancel(hilqr::solver::CancelReason::StateJump);
        }
        let sample = faults.check("receive EstimatedState", "no plan this cycle", received).flatten();
        if let Some(sample) = sample {
            let est: EstimatedState = *sample;
            if last_seq != Some(est.header.seq) {
                last_seq = Some(est.header.seq);
                last_input = Instant::now();
                input_lost_logged = false;
                consider(&est, &a1, clock, cfg, &mut admission, &mut c, &mut skip_log, &mut busy, &mut pending, &mut cancelled_this, &w.cancel);
            }
        } else if last_input.elapsed() > Duration::from_secs(1) && !input_lost_logged {
            warn!("no EstimatedState for 1 s: not planning (the tracker stands once the last plan runs out)");
            input_lost_logged = true;
        }
        if admission.held() != hold_logged {
            hold_logged = admission.held();
            if hold_logged {
                warn!("bad input: plans are withheld");
                pending = None;
            } else {
                info!("a valid estimate arrived: publishing again");
            }
        }
        // 3. Start the next solve.
        // With a lead, a solve starts only from an estimate at or after the last plan's start
        // (before it the robot follows the previous plan, which the prediction cannot roll out).
        let lead_wait = |j: &Job| settings.lead_knots > 0 && c.finals > 0 && j.t0_robot_ns < c.last_final_robot_ns;
        if busy.is_none() && !admission.held() && !pending.as_ref().is_some_and(lead_wait) {
            if let Some(job) = pending.take() {
                if w.jobs.try_send(job).is_ok() {
                    busy = Some(job);
                }
            }
        }
        if last_stats.elapsed() > Duration::from_secs(1) {
            let lost = est_sub.stats().lost;
            let r = stats_pub.publish_with(|l| {
                l.set_process_name("planner");
                window.flush_into(l);
                l.dropped_inputs = lost - reported_lost;
                l.invalid_inputs = est_sub.stats().invalid;
                l.state_code = admission.held() as u32;
            });
            let _ = faults.check("publish LoopStats", "window dropped", r);
            reported_lost = lost;
            last_stats = Instant::now();
        }
    }
    sd.stopping();
    drop(w.jobs);
    let (s50, s99, smax) = solve_ms.percentiles();
    let (i50, _, imax) = iterations.percentiles();
    let span_s = c.first_final_robot_ns.map_or(0.0, |f| (c.last_final_robot_ns - f) as f64 * 1e-9);
    let replan_hz = if span_s > 0.0 { (c.finals.saturating_sub(1)) as f64 / span_s } else { 0.0 };
    info!(solves = c.solves, finals = c.finals, "planner stopping");
    println!(
        "HILQR_SUMMARY {}",
        serde_json::json!({
            "planner": "hilqr",
            "clock": match clock { Clock::LockStep => "lock-step", Clock::RealTime => "real-time" },
            "solves": c.solves,
            "warm_starts": c.warm,
            "final_plans": c.finals,
            "intermediate_plans": c.intermediates,
            "skipped_intermediates": c.skipped_intermediates,
            "withheld_plans": c.withheld,
            "failed_solves": c.failed,
            "cancelled_solves": c.cancelled,
            "converged_solves": c.converged,
            "iterations_p50": i50,
            "iterations_max": imax,
            "solve_ms_p50": s50, "solve_ms_p99": s99, "solve_ms_max": smax,
            "first_solve_ms": c.first_solve_ms,
            "build_ms": build_ms,
            // Final plans per second of robot time (lock-step: the gate rate when every gate is answered).
            "replan_hz": replan_hz,
            "skipped_stale": c.stale,
            "skipped_too_old": c.too_old,
            "rejected_estimates": c.rejected,
            "invalid_estimates": est_sub.stats().invalid,
            "lost_estimates": est_sub.stats().lost,
            "bus_errors": faults.total(),
        })
    );
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn consider(
    est: &EstimatedState,
    a1: &A1,
    clock: Clock,
    cfg: &PlannerConfig,
    admission: &mut Admission,
    c: &mut Counters,
    skip_log: &mut RateLimiter,
    busy: &mut Option<Job>,
    pending: &mut Option<Job>,
    cancelled_this: &mut bool,
    cancel: &hilqr::solver::CancelToken,
) {
    match admission.consider(est, monotonic_ns()) {
        Ok(()) => {
            let (q, v) = est.to_qv();
            let job = Job {
                t0_robot_ns: est.robot_time_ns,
                estimated_state_seq: est.header.seq,
                x: a1.chart().state_to_model(&q, &v),
                mode: StanceSet(est.contact_mask as u32 & 0b1111),
                created_ns: monotonic_ns(),
            };
            if let Some(b) = busy {
                if clock == Clock::RealTime && cfg.cancel_on_contact_change && b.mode != job.mode && !*cancelled_this {
                    cancel.cancel(hilqr::solver::CancelReason::ContactChange);
                    *cancelled_this = true;
                }
            }
            // Real time: the newest state waits for the solver. Lock-step: the gate's state.
            *pending = Some(job);
        }
        Err(s) => {
            match s {
                Skip::Stale => c.stale += 1,
                Skip::TooOld => c.too_old += 1,
                Skip::NotNewer | Skip::OffGrid => return,
            }
            if let Some(n) = skip_log.check() {
                warn!(reason = %s, robot_time_s = est.robot_time_ns as f64 * 1e-9, suppressed = n, "no plan from this estimate; plans withheld");
            }
            cancel.cancel(hilqr::solver::CancelReason::StateJump);
        }
    }
}

fn record_solve(s: &SolveSummary, c: &mut Counters, solve_ms: &mut JitterWindow, iterations: &mut JitterWindow, window: &mut JitterWindow) {
    c.solves += 1;
    c.warm += s.warm as u64;
    c.skipped_intermediates += s.skipped as u64;
    match &s.status {
        Ok(st) => {
            let ms = s.solve_ns as f64 * 1e-6;
            if s.solve_ns > 0 {
                solve_ms.record(ms);
                window.record(ms * 1e3);
                c.first_solve_ms.get_or_insert(ms);
            }
            iterations.record(s.iterations as f64);
            match st {
                SolveStatus::Converged => c.converged += 1,
                SolveStatus::Cancelled => c.cancelled += 1,
                SolveStatus::NumericalFailure => {
                    c.failed += 1;
                    warn!(t = s.t0_robot_ns as f64 * 1e-9, "solve failed numerically: no plan, the next solve starts from the target");
                }
                _ => {}
            }
            if let Some(e) = &s.pack_error {
                c.failed += 1;
                warn!(error = %e, "final plan not publishable");
            }
        }
        Err(e) => {
            c.failed += 1;
            warn!(error = %e, t = s.t0_robot_ns as f64 * 1e-9, "solve did not run");
        }
    }
}
