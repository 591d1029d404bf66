//! `estimator`: wakes on each `LowState`, publishes `EstimatedState`.
//!
//! Liveness: when no `LowState` arrives for `process.stale-timeout-ms` (wall clock), it keeps
//! publishing constant-velocity predictions flagged `stale input` every `process.predict-period-ms`,
//! so the tracker sees the loss and damps; it says so in the log, and again when input returns.

use std::time::{Duration, Instant};

use clap::Parser;
use estimator::{Estimator, EstimatorConfig};
use msgs::process::{init, load_config_with, shutdown_requested, BusFaults, CommonArgs, JitterWindow, RateLimiter};
use msgs::{monotonic_ns, Bus, EstimatedState, LoopStats, LowState, WaitOutcome};
use tracing::{error, info, warn};

#[derive(Parser)]
#[command(about = "Kalman-filter state estimator (IMU + leg kinematics)")]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Override `process.stale-timeout-ms`: a lock-step simulation that pauses while the
    /// planner solves (the gate) sends no LowState for that long, and must not look lost.
    #[arg(long)]
    stale_timeout_ms: Option<f64>,
}

fn main() {
    let args = Args::parse();
    let cfg: EstimatorConfig = match load_config_with(args.common.config.as_deref(), &args.common.set, args.common.print_config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("estimator: {e}");
            std::process::exit(2);
        }
    };
    if args.common.print_config {
        return;
    }
    let mut cfg = cfg;
    if let Some(t) = args.stale_timeout_ms {
        if !(t.is_finite() && t > 0.0) {
            eprintln!("estimator: --stale-timeout-ms must be > 0");
            std::process::exit(2);
        }
        cfg.process.stale_timeout_ms = t;
    }
    let ctx = init("estimator", &args.common);
    if let Err(e) = run(&ctx.prefix, &cfg, args.common.poll) {
        error!("{e}");
        std::process::exit(1);
    }
}

fn run(prefix: &str, cfg: &EstimatorConfig, poll: bool) -> Result<(), Box<dyn std::error::Error>> {
    // Set-up errors (no bus, bad config) end the process; errors inside the loop never do.
    let mut est = Estimator::new(cfg)?;
    let bus = Bus::new(prefix, "estimator")?;
    let mut input = bus.subscriber::<LowState>(16)?;
    let mut output = bus.publisher::<EstimatedState>()?;
    let mut stats_pub = bus.publisher::<LoopStats>()?;
    let stale_after = Duration::from_secs_f64(cfg.process.stale_timeout_ms * 1e-3);
    let predict_period = Duration::from_secs_f64(cfg.process.predict_period_ms * 1e-3);
    // LoopStats: `jitter_*` is the wake lateness (LowState published → processing starts),
    // `deadline_misses` counts updates whose compute time (start → published) exceeds 500 µs.
    let mut lateness = JitterWindow::new(4096, f64::INFINITY);
    let mut compute = JitterWindow::new(4096, 500.0);
    let mut invalid_log = RateLimiter::new(Duration::from_secs(1));
    let mut time_log = RateLimiter::new(Duration::from_secs(1));
    let mut faults = BusFaults::new();
    let mut reported_resets = 0;
    let mut last_input = Instant::now();
    let mut last_predict = Instant::now();
    let mut stale = false;
    let mut last_stats = Instant::now();
    let (mut reported_lost, mut reported_invalid) = (0, 0);
    info!(prefix, "estimator running");
    // READY once every port is open; the watchdog helper keeps systemd fed while this loop beats.
    let sd = msgs::process::SystemdNotify::ready("estimator: ports open");
    let beat = sd.heartbeat();
    while !shutdown_requested() {
        beat.beat();
        if stale {
            // While stale, pace predictions with a plain sleep (a listener's timed wait can
            // oversleep by several ms) and poll for the input's return.
            std::thread::sleep(predict_period.saturating_sub(last_predict.elapsed()).min(predict_period));
        } else if !poll {
            match faults.check("wait on LowState", "polling in 1 ms", input.wait(stale_after)) {
                Some(WaitOutcome::Interrupted) => continue,
                Some(_) => {}
                None => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        let mut got = false;
        loop {
            let sample = input.receive_with(|e| {
                if let Some(n) = invalid_log.check() {
                    warn!(error = %e, suppressed = n, "rejected LowState");
                }
            });
            // A receive error counts as no input: after `stale-timeout-ms` the output is flagged
            // stale-input (the tracker damps) until receiving works again.
            let ls = match faults.check("receive LowState", "treated as no input", sample) {
                Some(Some(ls)) => ls,
                Some(None) => break,
                None => {
                    // Back off: the wake-up event stays pending, so retrying at once would spin.
                    std::thread::sleep(Duration::from_millis(1));
                    break;
                }
            };
            let woke = monotonic_ns();
            lateness.record(woke.saturating_sub(ls.header.stamp_ns) as f64 / 1e3);
            let _ = faults.check("publish EstimatedState", "estimate dropped", output.publish_with(|out| est.update(&ls, out)));
            compute.record((monotonic_ns() - woke) as f64 / 1e3);
            got = true;
            if est.time_resets() != reported_resets {
                reported_resets = est.time_resets();
                if let (Some(j), Some(n)) = (est.last_time_jump(), time_log.check()) {
                    let step_ms = (j.to_ns as f64 - j.from_ns as f64) * 1e-6;
                    warn!(from_ns = j.from_ns, to_ns = j.to_ns, step_ms, resets = reported_resets, suppressed = n, "robot time jumped: filter reset");
                }
            }
        }
        if got {
            if stale {
                info!(after_ms = last_input.elapsed().as_secs_f64() * 1e3, "LowState is back");
                stale = false;
            }
            last_input = Instant::now();
        } else if last_input.elapsed() > stale_after {
            if !stale {
                warn!(silence_ms = last_input.elapsed().as_secs_f64() * 1e3, "LowState stale: publishing predictions flagged stale-input");
                stale = true;
                last_predict = Instant::now();
            }
            let dt = last_predict.elapsed().as_secs_f64();
            if dt >= predict_period.as_secs_f64() {
                if est.has_input() {
                    let r = output.publish_with(|out| {
                        est.predict_only(dt, out);
                    });
                    let _ = faults.check("publish EstimatedState", "prediction dropped", r);
                }
                // Also without an input yet: this paces the stale loop's sleep (it spun before).
                last_predict = Instant::now();
            }
        }
        if last_stats.elapsed() > Duration::from_secs(1) {
            let s = input.stats();
            let mut c = LoopStats::default();
            compute.flush_into(&mut c);
            let r = stats_pub.publish_with(|l| {
                l.set_process_name("estimator");
                lateness.flush_into(l);
                l.iterations = c.iterations;
                l.deadline_misses = c.deadline_misses;
                l.dropped_inputs = s.lost - reported_lost;
                l.invalid_inputs = s.invalid - reported_invalid;
                l.state_code = stale as u32;
            });
            let _ = faults.check("publish LoopStats", "window dropped", r);
            reported_lost = s.lost;
            reported_invalid = s.invalid;
            last_stats = Instant::now();
        }
    }
    sd.stopping();
    let s = input.stats();
    info!(received = s.received, lost = s.lost, invalid = s.invalid, time_resets = est.time_resets(), bus_errors = faults.total(), "estimator stopping");
    println!(
        "HILQR_SUMMARY {{\"received\":{},\"lost\":{},\"invalid\":{},\"time_resets\":{},\"bus_errors\":{}}}",
        s.received,
        s.lost,
        s.invalid,
        est.time_resets(),
        faults.total()
    );
    Ok(())
}
