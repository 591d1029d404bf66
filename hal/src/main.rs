//! `hal`: the A1 low-level UDP bridge. `hal [run]` runs the loop; `hal decode` / `hal encode`
//! convert captured datagrams to and from JSON.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use hal::HalConfig;
use msgs::process::{init, load_config_with, CommonArgs};

#[derive(Parser)]
#[command(name = "hal", about = "Unitree A1 low-level UDP bridge with a safety layer", args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Run the bridge (the default).
    Run(RunArgs),
    /// Print one raw datagram (file or stdin) as one JSON object.
    Decode(DecodeArgs),
    /// Encode a LowCmd given as JSON (file or stdin) into a 610-byte datagram.
    Encode(EncodeArgs),
}

#[derive(clap::Args)]
struct RunArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Robot address (overrides the config's robot-addr).
    #[arg(long)]
    robot_addr: Option<String>,
    /// Local bind address (overrides local-addr).
    #[arg(long)]
    local_addr: Option<String>,
    /// Loop rate, Hz (overrides rate-hz).
    #[arg(long)]
    rate_hz: Option<f64>,
    /// Encode and log commands but never send them.
    #[arg(long)]
    dry_run: bool,
    /// Print the bound local address on stdout once running (for tests and scripts).
    #[arg(long)]
    print_local_addr: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    /// 771-byte LowState.
    State,
    /// 610-byte LowCmd.
    Cmd,
}

#[derive(clap::Args)]
struct DecodeArgs {
    /// Raw datagram file (default: stdin).
    file: Option<PathBuf>,
    /// Datagram kind.
    #[arg(long, value_enum, default_value = "state")]
    kind: Kind,
    /// Print a datagram with a CRC mismatch instead of refusing it (`crc_ok: false`).
    #[arg(long)]
    ignore_crc: bool,
}

#[derive(clap::Args)]
struct EncodeArgs {
    /// LowCmd JSON file (default: stdin).
    file: Option<PathBuf>,
    /// Output file (default: stdout).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Fail if any value had to be saturated.
    #[arg(long)]
    strict: bool,
}

fn read_input(file: &Option<PathBuf>) -> Result<Vec<u8>, String> {
    match file {
        Some(p) => std::fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display())),
        None => {
            let mut v = Vec::new();
            std::io::stdin().read_to_end(&mut v).map_err(|e| format!("cannot read stdin: {e}"))?;
            Ok(v)
        }
    }
}

fn decode(a: DecodeArgs) -> Result<(), String> {
    let bytes = read_input(&a.file)?;
    let json = match a.kind {
        Kind::State => hal::tools::decode_state(&bytes, a.ignore_crc),
        Kind::Cmd => hal::tools::decode_cmd(&bytes, a.ignore_crc),
    }
    .map_err(|e| e.to_string())?;
    println!("{json}");
    Ok(())
}

fn encode(a: EncodeArgs) -> Result<(), String> {
    let text = String::from_utf8(read_input(&a.file)?).map_err(|_| "input is not UTF-8 JSON".to_string())?;
    let (bytes, sat) = hal::tools::encode_cmd(&text).map_err(|e| e.to_string())?;
    if sat.any() {
        eprintln!("warning: values saturated to the wire range (bit i = motor i): {sat:?}");
        if a.strict {
            return Err("refusing to write a saturated command (--strict)".into());
        }
    }
    match a.out {
        Some(p) => std::fs::write(&p, bytes).map_err(|e| format!("cannot write {}: {e}", p.display())),
        None => std::io::stdout().write_all(&bytes).map_err(|e| format!("cannot write stdout: {e}")),
    }
}

/// Why `run` stopped: a configuration error (exit [`msgs::process::EXIT_CONFIG`], not restarted
/// by its unit) or anything else (exit 1).
enum Failure {
    Config(String),
    Other(String),
}

impl From<String> for Failure {
    fn from(e: String) -> Self {
        Failure::Other(e)
    }
}

fn run(a: RunArgs) -> Result<(), Failure> {
    let mut cfg: HalConfig = load_config_with(a.common.config.as_deref(), &a.common.set, false).map_err(|e| Failure::Config(e.to_string()))?;
    if let Some(v) = a.robot_addr {
        cfg.robot_addr = v;
    }
    if let Some(v) = a.local_addr {
        cfg.local_addr = v;
    }
    if let Some(v) = a.rate_hz {
        cfg.rate_hz = v;
    }
    cfg.dry_run |= a.dry_run;
    if a.common.print_config {
        print!("{}", toml::to_string_pretty(&cfg).map_err(|e| Failure::Other(e.to_string()))?);
        return Ok(());
    }
    cfg.check().map_err(|e| Failure::Config(e.to_string()))?;
    let ctx = init("hal", &a.common);
    let print_addr = a.print_local_addr;
    let report = hal::runtime::run(&cfg, &ctx.prefix, |addr| {
        if print_addr {
            println!("{{\"local_addr\":\"{addr}\"}}");
            let _ = std::io::stdout().flush();
        }
    })
    .map_err(|e| Failure::Other(e.to_string()))?;
    let summary = serde_json::json!({ "event": "hal_exit", "counters": report.counters, "lateness": report.lateness });
    println!("{summary}");
    drop(ctx);
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(a)) => run(a),
        Some(Command::Decode(a)) => decode(a).map_err(Failure::Other),
        Some(Command::Encode(a)) => encode(a).map_err(Failure::Other),
        None => run(cli.run),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Config(e)) => {
            eprintln!("hal: configuration error: {e}");
            ExitCode::from(msgs::process::EXIT_CONFIG)
        }
        Err(Failure::Other(e)) => {
            eprintln!("hal: {e}");
            ExitCode::FAILURE
        }
    }
}
