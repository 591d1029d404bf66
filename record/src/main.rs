//! `record`: capture a stack's topics to MCAP, replay, export CSV, plot, inspect.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use msgs::process::{init, shutdown_requested, CommonArgs};
use msgs::Bus;
use record::writer::BackgroundWriter;
use record::{plan_knots_csv, plot_recording, read_recording, replay, topic_csv, Capture, McapRecorder, Pace, TopicKind};
use tracing::{info, warn};

#[derive(Parser)]
#[command(about = "Record, replay, export and plot hilqr topics (MCAP)")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Record topics of a prefix until SIGINT/SIGTERM (or --duration-s).
    Capture {
        #[command(flatten)]
        common: CommonArgs,
        /// Output file.
        #[arg(long, default_value = "run.mcap")]
        out: PathBuf,
        /// Comma-separated topics (short names, e.g. low_state,estimated_state); all by default.
        #[arg(long, value_delimiter = ',')]
        topics: Vec<String>,
        /// Stop after this many seconds (0: until signalled).
        #[arg(long, default_value_t = 0.0)]
        duration_s: f64,
        /// MCAP chunk size, bytes (a killed recorder loses at most the open chunk).
        #[arg(long, default_value_t = 1 << 20)]
        chunk_bytes: u64,
        /// Print one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
    /// Publish a recording onto a prefix.
    Replay {
        #[command(flatten)]
        common: CommonArgs,
        /// Recording.
        file: PathBuf,
        /// Topics to publish (default: all recorded).
        #[arg(long, value_delimiter = ',')]
        topics: Vec<String>,
        /// Speed factor (1: real time); 0 publishes as fast as possible.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Stepped: after each sample of this topic wait for a new sample of --await-topic.
        #[arg(long)]
        step_topic: Option<String>,
        /// See --step-topic.
        #[arg(long, default_value = "estimated_state")]
        await_topic: String,
        /// Longest wait per step, ms.
        #[arg(long, default_value_t = 1000)]
        step_timeout_ms: u64,
    },
    /// Write one CSV file per topic, and `trajectory_knots.csv` (every plan's knots: time, contact mask, base position).
    Export {
        /// Recording.
        file: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "csv")]
        out: PathBuf,
    },
    /// Write SVG plots of a run.
    Plot {
        /// Recording.
        file: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "plots")]
        out: PathBuf,
    },
    /// Print per-topic counts (and where a truncated file stops).
    Info {
        /// Recording.
        file: PathBuf,
        /// Print one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
}

fn parse_topics(names: &[String]) -> Vec<TopicKind> {
    if names.is_empty() {
        return TopicKind::ALL.to_vec();
    }
    names
        .iter()
        .map(|n| TopicKind::parse(n).unwrap_or_else(|| fail(&format!("unknown topic `{n}` (known: {})", known_topics()))))
        .collect()
}

fn known_topics() -> String {
    TopicKind::ALL.iter().map(|k| k.short_name()).collect::<Vec<_>>().join(", ")
}

fn fail(msg: &str) -> ! {
    eprintln!("record: {msg}");
    std::process::exit(2);
}

fn main() {
    match Cli::parse().cmd {
        Cmd::Capture { common, out, topics, duration_s, chunk_bytes, json } => {
            let ctx = init("record", &common);
            let topics = parse_topics(&topics);
            let bus = Bus::new(&ctx.prefix, "record").unwrap_or_else(|e| fail(&e.to_string()));
            let mut capture = Capture::new(&bus, &topics).unwrap_or_else(|e| fail(&e.to_string()));
            let rec = McapRecorder::create(&out, &topics, chunk_bytes).unwrap_or_else(|e| fail(&e.to_string()));
            // Compression and the disk on their own thread: this loop only copies samples out of
            // the subscriber buffers, so a zstd chunk or a flush never lets them overflow.
            let mut rec = BackgroundWriter::spawn(rec, Duration::from_millis(200));
            info!(file = %out.display(), prefix = %ctx.prefix, "recording");
            let start = Instant::now();
            // READY once every subscriber is open; the watchdog helper runs while this loop beats.
            let sd = msgs::process::SystemdNotify::ready("record: subscribed");
            let beat = sd.heartbeat();
            while !shutdown_requested() && (duration_s <= 0.0 || start.elapsed().as_secs_f64() < duration_s) {
                beat.beat();
                match capture.drain(&mut rec) {
                    Err(e) => {
                        warn!(error = %e, "recording stopped");
                        break;
                    }
                    // Idle: sleep briefly (a busy stack is drained back to back).
                    Ok(0) => std::thread::sleep(Duration::from_micros(200)),
                    Ok(_) => {}
                }
            }
            let _ = capture.drain(&mut rec);
            let lost = capture.lost();
            let counts = rec.finish().unwrap_or_else(|e| fail(&e.to_string()));
            let secs = start.elapsed().as_secs_f64();
            let size = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
            println!("recorded {} in {secs:.1} s: {:.2} MB on disk", out.display(), size as f64 / 1e6);
            let mut per_topic = serde_json::Map::new();
            for (k, c) in &counts {
                let span = (c.last_ns.saturating_sub(c.first_ns)) as f64 * 1e-9;
                let rate = if span > 0.0 { (c.messages.saturating_sub(1)) as f64 / span } else { 0.0 };
                let l = lost.iter().find(|(kk, _)| kk == k).map_or(0, |x| x.1);
                println!("  {:<18} {:>8} msgs {:>9.1} Hz {:>10.2} MB raw  lost {l}", k.short_name(), c.messages, rate, c.bytes as f64 / 1e6);
                per_topic.insert(k.short_name().into(), serde_json::json!({"messages": c.messages, "rate_hz": rate, "raw_bytes": c.bytes, "lost": l}));
            }
            let messages: u64 = counts.iter().map(|(_, c)| c.messages).sum();
            let lost_total: u64 = lost.iter().map(|(_, l)| l).sum();
            if lost_total > 0 {
                warn!(lost = lost_total, "the recording is missing samples (subscriber buffers overflowed)");
            }
            println!("  {:<18} {:>8} msgs, lost {lost_total}", "total", messages);
            if json {
                println!("{}", serde_json::json!({"file": out.display().to_string(), "seconds": secs, "file_bytes": size, "messages": messages, "lost": lost_total, "topics": per_topic}));
            }
            let lost_by_topic: serde_json::Map<String, serde_json::Value> = lost.iter().map(|(k, l)| (k.short_name().to_string(), (*l).into())).collect();
            let messages_by_topic: serde_json::Map<String, serde_json::Value> = counts.iter().map(|(k, c)| (k.short_name().to_string(), c.messages.into())).collect();
            println!(
                "HILQR_SUMMARY {}",
                serde_json::json!({
                    "file": out.display().to_string(), "file_bytes": size, "messages": messages, "lost": lost_total,
                    "messages_by_topic": messages_by_topic, "lost_by_topic": lost_by_topic,
                })
            );
        }
        Cmd::Replay { common, file, topics, speed, step_topic, await_topic, step_timeout_ms } => {
            let ctx = init("replay", &common);
            let rec = read_recording(&file).unwrap_or_else(|e| fail(&e.to_string()));
            if let Some(why) = &rec.stopped_early {
                warn!(%why, "recording is truncated; replaying what is there");
            }
            let topics = if topics.is_empty() { Vec::new() } else { parse_topics(&topics) };
            let pace = match step_topic {
                Some(s) => Pace::Stepped {
                    step_topic: TopicKind::parse(&s).unwrap_or_else(|| fail(&format!("unknown topic `{s}`"))),
                    await_topic: TopicKind::parse(&await_topic).unwrap_or_else(|| fail(&format!("unknown topic `{await_topic}`"))),
                    timeout: Duration::from_millis(step_timeout_ms),
                },
                None if speed <= 0.0 => Pace::AsFastAsPossible,
                None => Pace::Scaled(speed),
            };
            let bus = Bus::new(&ctx.prefix, "replay").unwrap_or_else(|e| fail(&e.to_string()));
            let report = replay(&bus, &rec, &topics, pace).unwrap_or_else(|e| fail(&e.to_string()));
            for (k, n) in &report.published {
                println!("  {:<18} {n} published", k.short_name());
            }
            if report.step_timeouts > 0 {
                println!("  {} steps timed out waiting for an answer", report.step_timeouts);
            }
        }
        Cmd::Export { file, out } => {
            let rec = read_recording(&file).unwrap_or_else(|e| fail(&e.to_string()));
            std::fs::create_dir_all(&out).unwrap_or_else(|e| fail(&e.to_string()));
            for k in TopicKind::ALL {
                if let Some(text) = topic_csv(&rec, k) {
                    let p = out.join(format!("{}.csv", k.short_name()));
                    std::fs::write(&p, text).unwrap_or_else(|e| fail(&e.to_string()));
                    println!("wrote {}", p.display());
                }
            }
            if let Some(text) = plan_knots_csv(&rec) {
                let p = out.join("trajectory_knots.csv");
                std::fs::write(&p, text).unwrap_or_else(|e| fail(&e.to_string()));
                println!("wrote {}", p.display());
            }
            if let Some(why) = &rec.stopped_early {
                println!("note: {why}");
            }
        }
        Cmd::Plot { file, out } => {
            let rec = read_recording(&file).unwrap_or_else(|e| fail(&e.to_string()));
            let files = plot_recording(&rec, &out).unwrap_or_else(|e| fail(&e.to_string()));
            for f in files {
                println!("wrote {}", f.display());
            }
        }
        Cmd::Info { file, json } => {
            let rec = read_recording(&file).unwrap_or_else(|e| fail(&e.to_string()));
            let counts = rec.counts();
            for (k, n) in &counts {
                println!("  {:<18} {n}", k.short_name());
            }
            for c in &rec.unknown_channels {
                println!("  (unknown channel {c} skipped)");
            }
            match &rec.stopped_early {
                Some(why) => println!("truncated: {why}"),
                None => println!("complete"),
            }
            if json {
                let m: serde_json::Map<String, serde_json::Value> = counts.iter().map(|(k, n)| (k.short_name().to_string(), (*n).into())).collect();
                println!("{}", serde_json::json!({"counts": m, "truncated": rec.stopped_early.is_some(), "stopped_early": rec.stopped_early}));
            }
        }
    }
}
