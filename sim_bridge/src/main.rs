//! `sim_bridge`: the simulated A1 on the bus. See the library docs for what it does.

use clap::Parser;
use msgs::process::{init, load_config_with, CommonArgs};
use msgs::Bus;
use sim_bridge::bridge::Bridge;
use sim_bridge::config::{BridgeConfig, ClockMode};
use tracing::error;

#[derive(Parser)]
#[command(about = "The simulated A1: LowCmd in; LowState, GroundTruth, ScenarioEvent, LoopStats out.")]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Scenario file (overrides the config's `scenario`).
    #[arg(long)]
    scenario: Option<std::path::PathBuf>,
    /// Clock (overrides the config's `clock`).
    #[arg(long, value_enum)]
    clock: Option<ClockMode>,
    /// LowState rate, Hz (overrides the config's `rate-hz`).
    #[arg(long)]
    rate_hz: Option<f64>,
    /// Lock-step: hold each gate state until a final plan answers it (sets `wait-for-trajectory`).
    #[arg(long)]
    wait_for_trajectory: bool,
    /// Gate period, ms (overrides `gate-ms`).
    #[arg(long)]
    gate_ms: Option<f64>,
}

fn main() {
    let args = Args::parse();
    let mut config: BridgeConfig = match load_config_with(args.common.config.as_deref(), &args.common.set, false) {
        Ok(c) => c,
        Err(e) => fail(&e.to_string()),
    };
    if let Some(s) = args.scenario {
        config.scenario = Some(s);
    }
    if let Some(c) = args.clock {
        config.clock = c;
    }
    if let Some(r) = args.rate_hz {
        config.rate_hz = r;
    }
    config.wait_for_trajectory |= args.wait_for_trajectory;
    if let Some(g) = args.gate_ms {
        config.gate_ms = g;
    }
    if args.common.print_config {
        print!("{}", toml::to_string_pretty(&config).unwrap_or_default());
        return;
    }
    let ctx = init("sim_bridge", &args.common);
    let scenario = match &config.scenario {
        Some(p) => sim_bridge::load_scenario(p).unwrap_or_else(|e| fail(&e)),
        None => sim::Scenario::default(),
    };
    let mut bridge = Bridge::new(&config, &scenario).unwrap_or_else(|e| fail(&e.to_string()));
    let bus = Bus::new(&ctx.prefix, "sim_bridge").unwrap_or_else(|e| fail(&e.to_string()));
    match sim_bridge::run::run(&bus, &config, &mut bridge) {
        Ok(summary) => println!("HILQR_SUMMARY {}", serde_json::to_string(&summary).unwrap_or_default()),
        Err(e) => {
            error!(error = %e, "bus failure");
            fail(&e.to_string());
        }
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("sim_bridge: {msg}");
    std::process::exit(2);
}
