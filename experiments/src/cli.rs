//! The command line: `experiments table2|table3 [options]`, `experiments report`,
//! `experiments push-times`.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

use crate::trial::Controller;

/// Reproduce the paper's Table II (lateral pushes while walking) and Table III (motor block)
/// with the real processes of the stack.
#[derive(Parser, Debug)]
#[command(name = "experiments", about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub cmd: Cmd,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Table II: each controller × push speed × push time, one trial each (lateral push, world +y).
    Table2(SweepArgs),
    /// Table III: all torque commands blocked for --block-ms at --block-at, --trials seeds per controller.
    Table3(SweepArgs),
    /// Write RESULTS.md from finished sweeps.
    Report(ReportArgs),
    /// Print the paper's push times read from the gait reference.
    PushTimes(PushTimesArgs),
}

/// Options of a sweep.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Controllers, comma-separated: hilqr, convex_mpc, instant_qp.
    #[arg(long, value_delimiter = ',', default_value = "hilqr,convex_mpc,instant_qp", value_parser = Controller::parse)]
    pub controllers: Vec<Controller>,
    /// Table II: lateral push speeds, m/s, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1.0,1.5")]
    pub pushes: Vec<f64>,
    /// Table II: push times, robot s, comma-separated, or `paper` (each foot's mid-swing, four
    /// while accelerating and four steady, from the gait reference; `experiments push-times`).
    #[arg(long, default_value = "paper")]
    pub push_times: String,
    /// Trials per cell (different seeds: --seed, --seed + 1, …). Default 1 for Table II, 5 for III.
    #[arg(long)]
    pub trials: Option<usize>,
    /// lockstep (deterministic, the default) or realtime.
    #[arg(long, default_value = "lockstep", value_parser = parse_clock)]
    pub clock: String,
    /// Ground friction μ (default: the scenario's, 0.8).
    #[arg(long)]
    pub friction: Option<f64>,
    /// Body masses and inertias × U[1 − S, 1 + S], drawn from the seed (`[randomize] mass-scale`).
    #[arg(long)]
    pub mass_scale: Option<f64>,
    /// Input delay, ms (`input-delay-s`; the real A1 has about 10).
    #[arg(long, default_value_t = 0.0)]
    pub delay_ms: f64,
    /// Override a setting of the stacks' processes, PROCESS.KEY=VALUE (repeatable; `launch --set`),
    /// e.g. `--controllers hilqr --set planner.real-time-iterations=2`. Part of each trial's identity.
    #[arg(long = "set", value_name = "PROCESS.KEY=VALUE")]
    pub sets: Vec<String>,
    /// Table III: length of the motor block, ms.
    #[arg(long, default_value_t = 150.0)]
    pub block_ms: f64,
    /// Table III: start of the motor block, robot s ("shortly after walking starts": the trot starts
    /// at 0.5 s, so 1.0 s is in its second stride).
    #[arg(long, default_value_t = 1.0)]
    pub block_at: f64,
    /// First seed (sensor noise, and Table III's initial joint perturbation); walk_10s's is 4.
    #[arg(long, default_value_t = 4)]
    pub seed: u64,
    /// Amplitude of the seeded initial joint perturbation, rad (default 0 for Table II, 0.02 for III).
    #[arg(long)]
    pub joint_perturbation: Option<f64>,
    /// Scenario length, s (default: walk_10s's 10 s; the forward-speed window is its last half).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Run only shard i of n (trials whose index k has k mod n = i − 1), e.g. 1/2 and 2/2.
    #[arg(long, default_value = "1/1", value_parser = crate::store::Shard::parse)]
    pub shard: crate::store::Shard,
    /// Merge these trials.jsonl files (comma-separated) into --out's and report; runs nothing.
    #[arg(long, value_delimiter = ',')]
    pub merge: Vec<PathBuf>,
    /// Results directory (default out/experiments/<table>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Trials at once (default 2 on the lock-step clock, 1 in real time; lock-step results do
    /// not depend on it).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print one JSON object on the last stdout line.
    #[arg(long)]
    pub json: bool,
    /// Do not build the stacks' binaries first.
    #[arg(long)]
    pub no_build: bool,
    /// Do not draw the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Gait reference for the paper's push times (default: the checkout's gait_reference/refs/trot_0p2.json).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Wall-clock limit of one trial's launch, s.
    #[arg(long, default_value_t = 1200.0)]
    pub trial_timeout_s: f64,
}

/// `experiments report`.
#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Sweep directories (comma-separated or repeated), e.g. out/experiments/table2,out/experiments/table3.
    #[arg(long, value_delimiter = ',', required = true)]
    pub from: Vec<PathBuf>,
    /// The report (its plots are copied into plots/ beside it).
    #[arg(long, default_value = "experiments/RESULTS.md")]
    pub out: PathBuf,
    /// Markdown file with notes on these runs, put after the introduction.
    #[arg(long)]
    pub notes: Option<PathBuf>,
}

/// `experiments push-times`.
#[derive(Args, Debug, Clone)]
pub struct PushTimesArgs {
    /// Gait reference (default: the checkout's).
    #[arg(long)]
    pub reference: Option<PathBuf>,
}

/// `lockstep`/`lock-step` → `lock-step`, `realtime`/`real-time` → `real-time` (launch's spelling).
pub fn parse_clock(s: &str) -> Result<String, String> {
    match s {
        "lockstep" | "lock-step" => Ok("lock-step".into()),
        "realtime" | "real-time" => Ok("real-time".into()),
        o => Err(format!("--clock lockstep|realtime, not `{o}`")),
    }
}

/// `paper` or a comma list of times.
#[derive(Debug, Clone, PartialEq)]
pub enum PushTimesChoice {
    /// The paper's rule.
    Paper,
    /// These times, robot s.
    Given(Vec<f64>),
}

/// Parses `--push-times`.
pub fn parse_push_times(s: &str) -> Result<PushTimesChoice, String> {
    if s.trim() == "paper" {
        return Ok(PushTimesChoice::Paper);
    }
    let times: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match times {
        Ok(t) if !t.is_empty() && t.iter().all(|x| x.is_finite() && *x >= 0.0) => Ok(PushTimesChoice::Given(t)),
        _ => Err(format!("--push-times paper or a comma list of times ≥ 0 s, not `{s}`")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_options_parse_as_documented() {
        let c = Cli::try_parse_from([
            "experiments",
            "table2",
            "--controllers",
            "convex_mpc,instant_qp",
            "--pushes",
            "1.5",
            "--shard",
            "2/3",
            "--clock",
            "realtime",
        ])
        .unwrap();
        let Cmd::Table2(a) = c.cmd else { panic!() };
        assert_eq!(a.controllers, [Controller::ConvexMpc, Controller::InstantQp]);
        assert_eq!((a.pushes, a.clock.as_str(), a.shard.index, a.shard.count), (vec![1.5], "real-time", 2, 3));
        assert_eq!(parse_push_times("paper").unwrap(), PushTimesChoice::Paper);
        assert_eq!(parse_push_times("0.6, 3.2").unwrap(), PushTimesChoice::Given(vec![0.6, 3.2]));
        assert!(parse_push_times("0.6,x").is_err() && parse_push_times("-1").is_err());
        assert!(Cli::try_parse_from(["experiments", "table3", "--controllers", "lqr"]).is_err());
        assert!(Cli::try_parse_from(["experiments", "table3", "--clock", "fast"]).is_err());
    }
}
