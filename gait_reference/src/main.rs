//! `gait_reference generate --out FILE [--duration S]` and `gait_reference check FILE [--json]`.

use clap::{Parser, Subcommand};
use gait_reference::{check, generate, GaitReference};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Parser)]
#[command(about = "The walking reference for HiLQR MPC: the Convex MPC trot at 10 ms knots")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the unperturbed Convex MPC trot in-process and write the reference (deterministic).
    Generate {
        /// Output file (JSON).
        #[arg(long)]
        out: PathBuf,
        /// Recorded duration, s (a multiple of 10 ms).
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
        /// Print one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
    /// Validate a reference file and run its checks; exit status 1 when a check fails.
    Check {
        /// The reference file.
        file: PathBuf,
        /// Print one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
}

fn main() {
    let cli = Cli::parse();
    let code = match run(cli.cmd) {
        Ok(true) => 0,
        Ok(false) => 1,
        Err(e) => {
            eprintln!("gait_reference: {e}");
            2
        }
    };
    std::process::exit(code);
}

fn run(cmd: Cmd) -> Result<bool, Box<dyn std::error::Error>> {
    match cmd {
        Cmd::Generate { out, duration, json } => {
            let t0 = Instant::now();
            let r = generate(duration)?;
            let text = r.to_json();
            if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)?;
            }
            std::fs::write(&out, &text)?;
            let secs = t0.elapsed().as_secs_f64();
            let events = r.events().count();
            println!("wrote {} ({} bytes): {} knots, {:.2} s, {} contact events, in {:.2} s wall", out.display(), text.len(), r.knots.len(), r.meta.duration_s, events, secs);
            if json {
                let j = serde_json::json!({"file": out.display().to_string(), "bytes": text.len(), "fnv1a64": format!("{:016x}", gait_reference::format::fnv1a64(text.as_bytes())), "knots": r.knots.len(), "duration_s": r.meta.duration_s, "events": events, "wall_s": secs});
                println!("{j}");
            }
            Ok(true)
        }
        Cmd::Check { file, json } => {
            let text = std::fs::read_to_string(&file)?;
            let r = match GaitReference::from_json(&text) {
                Ok(r) => r,
                Err(e) => {
                    println!("{}: INVALID: {e}", file.display());
                    if json {
                        println!("{}", serde_json::json!({"file": file.display().to_string(), "valid": false, "error": e.to_string(), "pass": false}));
                    }
                    return Ok(false);
                }
            };
            let c = check(&r)?;
            let mark = |b: bool| if b { "ok  " } else { "FAIL" };
            println!("{}: schema v{}, {} knots, {:.2} s, valid", file.display(), c.schema_version, c.knots, c.duration_s);
            let x = &c.one_knot_residual;
            println!("  {} one-knot residual (u_k feed-forward, 10 ms): |dv| median {:.4}, p95 {:.4}, max {:.4} (knot {}); |dq| median {:.2e}, max {:.2e}", mark(x.pass), x.median_dv, x.p95_dv, x.max_dv, x.max_dv_knot, x.median_dq, x.max_dq);
            let e = &c.events_per_stride;
            println!("  {} events per foot per stride: {}/{} foot-strides with one touchdown and one liftoff, from {:.2} s ({} strides; {}..{} events)", mark(e.pass), e.foot_strides_ok, e.strides * 4, e.steady_from_s, e.strides, e.min_events, e.max_events);
            let g = &c.grf_over_strides;
            println!("  {} sum GRF_z / m g over {} strides: {:.4} (strides {:.4}..{:.4}, m = {:.3} kg)", mark(g.pass), g.strides, g.ratio, g.min_stride_ratio, g.max_stride_ratio, g.mass_kg);
            let line = |name: &str, o: &gait_reference::check::Rollout| {
                println!("  {} {name}: {:.3} s, fell {}, max base error {:.4} m, x {:.3} m (reference {:.3} m)", mark(o.pass), o.duration_s, o.fell, o.max_base_position_error_m, o.distance_x_m, o.reference_distance_x_m)
            };
            line("TV-LQR rollout from x0", &c.tvlqr_rollout_6s);
            println!("  figures (not in the overall result):");
            line("TV-LQR with a 0.5 m/s lateral push at 3 s", &c.tvlqr_push_rollout_6s);
            line("open-loop replay of u (no feedback)", &c.open_loop_replay);
            line("joint PD + u feed-forward", &c.pd_feedforward_rollout_6s);
            println!("  note: {}", c.notes);
            println!("{}", if c.pass { "PASS" } else { "FAIL" });
            if json {
                let mut v = serde_json::to_value(&c)?;
                v["file"] = serde_json::Value::String(file.display().to_string());
                v["valid"] = serde_json::Value::Bool(true);
                println!("{}", serde_json::to_string(&v)?);
            }
            Ok(c.pass)
        }
    }
}
