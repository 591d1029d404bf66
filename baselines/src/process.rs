//! The planner process shared by `convex_mpc` and `instant_qp`: wakes on each `EstimatedState`,
//! runs the controller's tick at it and publishes the tick as a `Trajectory` (knot 0 starts at the
//! estimate's robot time), one plan per estimate. The tracker stays the only writer of `LowCmd`.
//!
//! Bad data never ends the process: a stale estimate (`HEALTH_STALE_INPUT`) gets no plan, which
//! is logged (rate-limited); the tracker stands once the last plan runs out. Bus errors are
//! counted and survived. At the exit a `HILQR_SUMMARY {json}` line: plans, skipped estimates,
//! solves and failures, whether the stand fallback latched, and the solve and tick times.

use std::time::{Duration, Instant};

use centroidal::PlannerKind;
use clap::Parser;
use msgs::process::{init, load_config_with, shutdown_requested, BusFaults, CommonArgs, JitterWindow, RateLimiter, SystemdNotify};
use msgs::{monotonic_ns, Bus, EstimatedState, LoopStats, Trajectory, WaitOutcome, HEALTH_STALE_INPUT};
use tracing::{error, info, warn};

use crate::planner::{BaselinePlanner, PlannerConfig, Skip, SolveTiming};

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

/// Runs the process for `kind` (its `main`).
pub fn main(kind: PlannerKind) {
    let name = match kind {
        PlannerKind::ConvexMpc => "convex_mpc",
        PlannerKind::InstantQp => "instant_qp",
    };
    let args = Args::parse();
    let cfg: PlannerConfig = match load_config_with(args.common.config.as_deref(), &args.common.set, args.common.print_config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{name}: {e}");
            std::process::exit(2);
        }
    };
    if args.common.print_config {
        return;
    }
    let planner = match BaselinePlanner::new(kind, &cfg) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{name}: {e}");
            std::process::exit(2);
        }
    };
    let ctx = init(name, &args.common);
    if let Err(e) = run(name, &ctx.prefix, planner, args.common.poll) {
        error!("{e}");
        std::process::exit(1);
    }
}

fn run(name: &str, prefix: &str, mut planner: BaselinePlanner, poll: bool) -> Result<(), Box<dyn std::error::Error>> {
    let bus = Bus::new(prefix, name)?;
    let mut est_sub = bus.subscriber::<EstimatedState>(4)?;
    let mut plan_pub = bus.publisher::<Trajectory>()?;
    let mut stats_pub = bus.publisher::<LoopStats>()?;
    let sd = SystemdNotify::ready(&format!("{name}: ports open"));
    let beat = sd.heartbeat();
    info!(prefix, planner = name, "planner running");

    let mut faults = BusFaults::new();
    let mut skip_log = RateLimiter::new(Duration::from_secs(1));
    let mut reject_log = RateLimiter::new(Duration::from_secs(1));
    // Tick = estimate received → plan published; solve = the controller's step alone.
    let mut tick_window = JitterWindow::new(4096, f64::INFINITY);
    let mut run_tick = JitterWindow::new(1 << 17, f64::INFINITY);
    let mut run_solve = JitterWindow::new(1 << 17, f64::INFINITY);
    let mut run_qp = JitterWindow::new(1 << 16, f64::INFINITY);
    let (mut plans, mut skipped_stale, mut skipped_other) = (0u64, 0u64, 0u64);
    let mut last_seq = None;
    let mut last_stats = Instant::now();
    let mut reported_lost = 0;
    let mut fallback_logged = false;

    while !shutdown_requested() {
        beat.beat();
        if !poll {
            match faults.check("wait on EstimatedState", "polling in 1 ms", est_sub.wait(Duration::from_millis(10))) {
                Some(WaitOutcome::Interrupted) => continue,
                Some(_) => {}
                None => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        // Drain the buffer and answer the newest estimate that is not a stale-input prediction: a
        // planner woken late (a loaded machine) can find the estimator's predictions queued behind
        // the real estimate of a state the lock-step simulation is holding for this very plan;
        // answering only the newest sample would skip that estimate and leave the state unanswered.
        let mut newest_fresh: Option<EstimatedState> = None;
        let mut newest_any: Option<EstimatedState> = None;
        loop {
            let received = est_sub.receive_with(|e| {
                if let Some(n) = reject_log.check() {
                    warn!(error = %e, suppressed = n, "rejected EstimatedState (no plan for it)");
                }
            });
            let Some(Some(sample)) = faults.check("receive EstimatedState", "no plan this tick", received) else {
                break;
            };
            let e: EstimatedState = *sample;
            if !e.has_health(HEALTH_STALE_INPUT) {
                newest_fresh = Some(e);
            }
            newest_any = Some(e);
        }
        let Some(est) = newest_fresh.or(newest_any) else {
            continue;
        };
        if last_seq == Some(est.header.seq) {
            continue;
        }
        last_seq = Some(est.header.seq);
        let start = monotonic_ns();
        let cmd = match planner.step(&est) {
            Ok(c) => c,
            Err(s) => {
                if s == Skip::Stale {
                    skipped_stale += 1;
                } else {
                    skipped_other += 1;
                }
                if let Some(n) = skip_log.check() {
                    warn!(reason = %s, robot_time_s = est.robot_time_ns as f64 * 1e-9, suppressed = n, "no plan for this estimate");
                }
                continue;
            }
        };
        let solved = monotonic_ns();
        if cmd.fallback && !fallback_logged {
            warn!(error = ?planner.loco.last_error, "controller latched its stand fallback: plans hold the stand pose");
            fallback_logged = true;
        }
        let timing = SolveTiming { start_ns: start, duration_ns: solved - start };
        let r = plan_pub.publish_with(|p| planner.fill(p, &est, &cmd, timing));
        if faults.check("publish Trajectory", "the tracker keeps the last plan", r).is_some() {
            plans += 1;
        }
        let tick_us = (monotonic_ns() - start) as f64 / 1e3;
        tick_window.record(tick_us);
        run_tick.record(tick_us);
        run_solve.record((solved - start) as f64 / 1e3);
        let st = planner.loco.stats;
        if st.last_qp_ns > 0 {
            run_qp.record((st.last_build_ns + st.last_qp_ns) as f64 / 1e3);
        }
        if last_stats.elapsed() > Duration::from_secs(1) {
            let lost = est_sub.stats().lost;
            let r = stats_pub.publish_with(|l| {
                l.set_process_name(name);
                tick_window.flush_into(l);
                l.dropped_inputs = lost - reported_lost;
                l.state_code = planner.loco.stats.fallback as u32;
            });
            let _ = faults.check("publish LoopStats", "window dropped", r);
            reported_lost = lost;
            last_stats = Instant::now();
        }
    }
    sd.stopping();
    let st = planner.loco.stats;
    let (t50, t99, tmax) = run_tick.percentiles();
    let (q50, q99, qmax) = run_qp.percentiles();
    info!(plans, solves = st.solves, failures = st.failures, "planner stopping");
    println!(
        "HILQR_SUMMARY {}",
        serde_json::json!({
            "planner": name,
            "plans": plans,
            "skipped_stale": skipped_stale,
            "skipped_other": skipped_other,
            "invalid_estimates": est_sub.stats().invalid,
            "lost_estimates": est_sub.stats().lost,
            "solves": st.solves,
            "solve_failures": st.failures,
            "fallback": st.fallback,
            "restarts": planner.restarts,
            "qp_solves_timed": run_qp.iterations(),
            "qp_p50_us": q50, "qp_p99_us": q99, "qp_max_us": qmax,
            "tick_p50_us": t50, "tick_p99_us": t99, "tick_max_us": tmax,
            "bus_errors": faults.total(),
        })
    );
    Ok(())
}
