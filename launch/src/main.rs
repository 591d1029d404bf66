//! `launch [STACK.toml]`: run a stack; with no file, the embedded default stack (the main job).
//! `launch systemd --stack NAME --out DIR`: write the stack's systemd units instead.
//! `launch damp`: send the hal's damping datagrams to the robot (the hal unit's ExecStopPost=).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Parser;
use launch::supervisor::LineSink;
use launch::{binaries, Outcome, StackSpec, Supervisor, DEFAULT_STACK};
use msgs::process::{install_shutdown_handler, shutdown_requested};
use msgs::{Bus, ScenarioEvent, ScenarioEventKind};

#[derive(Parser, Debug)]
#[command(about = "Start, supervise and summarise a stack of hilqr processes")]
struct Args {
    /// Stack file (TOML); the embedded default stack when absent.
    stack: Option<PathBuf>,
    /// Prefix for the stack's services (default: the stack's, else unique to this run).
    #[arg(long)]
    prefix: Option<String>,
    /// Do not run `cargo build` for the stack's packages first.
    #[arg(long)]
    no_build: bool,
    /// Print the default stack file and exit.
    #[arg(long)]
    print_default_stack: bool,
    /// Run the IPC demo stack (talker and listener) instead of the default.
    #[arg(long)]
    demo: bool,
    /// Print one JSON summary object on the last line.
    #[arg(long)]
    json: bool,
    /// Output directory of this run (recordings, plots): `{out}` in the stack file.
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Control socket (Unix datagram) for live changes of the running stack: `swap FROM TO`
    /// (replace a process by an alternative entry of the stack file) or `restart NAME`; each
    /// command is answered with one JSON datagram to the sender's address.
    #[arg(long)]
    control: Option<PathBuf>,
    /// Lateral push speed, m/s (world +y): replaces the scenario's pushes by one.
    #[arg(long)]
    push: Option<f64>,
    /// Time of the push, s (default: the scenario's).
    #[arg(long)]
    push_at: Option<f64>,
    /// lockstep (deterministic, the default) or realtime.
    #[arg(long, value_parser = launch::StackClock::parse)]
    clock: Option<launch::StackClock>,
    /// SCHED_FIFO for the 1 kHz loops (the processes with an `rt_priority`, as the robot's units
    /// run them): auto (real-time clock only), on, off. Refused by the kernel: a warning, and
    /// they run at normal priority.
    #[arg(long, default_value = "auto", value_parser = launch::FifoMode::parse)]
    fifo: launch::FifoMode,
    /// Override a process's setting, PROCESS.KEY=VALUE (repeatable): `--set KEY=VALUE` for that
    /// process, on top of its --config file, e.g. `--set planner.real-time-iterations=2`.
    #[arg(long = "set", value_name = "PROCESS.KEY=VALUE")]
    sets: Vec<String>,
    /// Run without the stack's planner (the tracker's stand LQR alone, for comparison).
    #[arg(long)]
    no_planner: bool,
    /// Scenario file to run instead of the stack's `[scenario] file` (`--push`/`--push-at` apply
    /// on top of it).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Wall-clock timeout of the run, s (overrides the stack's `[scenario] timeout_s`; 0: none).
    /// Lock-step runs take as long as the machine needs, e.g. several at once on 2 cores.
    #[arg(long)]
    timeout_s: Option<f64>,
}

/// `launch systemd`: systemd units for the robot computer from a stack file.
#[derive(Parser, Debug)]
#[command(name = "launch systemd", about = "Write one systemd unit per process of a stack, its target, tmpfiles.d/sysusers.d lines and the iceoryx2 config")]
struct SystemdArgs {
    /// A shipped stack (stand_push, stand_10s, demo, robot) or a stack file path.
    #[arg(long, default_value = "stand_push")]
    stack: String,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Override the stack's binary directory (ExecStart= paths), e.g. for checking the units
    /// against a build directory.
    #[arg(long)]
    bin_dir: Option<String>,
}

/// `launch damp`: what the hal unit runs after any stop or crash.
#[derive(Parser, Debug)]
#[command(name = "launch damp", about = "Send damping commands (kp 0, kd > 0, no torque) to the A1 over UDP for a while")]
struct DampArgs {
    /// Robot address.
    #[arg(long, default_value = robot::wire::ROBOT_ADDR)]
    robot_addr: String,
    /// Local address to send from (the hal's; an ephemeral port if it is taken).
    #[arg(long, default_value_t = format!("0.0.0.0:{}", robot::wire::LOCAL_PORT))]
    local_addr: String,
    /// How long, s.
    #[arg(long, default_value_t = 1.0)]
    for_s: f64,
    /// Damping gain, N·m·s/rad.
    #[arg(long, default_value_t = 3.0)]
    kd: f64,
    /// Ignored (the unit appends nothing, but `--prefix` is accepted for symmetry).
    #[arg(long)]
    prefix: Option<String>,
}

fn systemd_main(argv: Vec<String>) {
    let a = SystemdArgs::parse_from(argv);
    let (text, source) = match StackSpec::shipped(&a.stack) {
        Some(t) => (t.to_string(), format!("launch/stacks/{}.toml", a.stack)),
        None => (
            std::fs::read_to_string(&a.stack).unwrap_or_else(|e| fail(&format!("`{}` is neither a shipped stack nor a readable file: {e}", a.stack))),
            a.stack.clone(),
        ),
    };
    let mut stack = StackSpec::parse(&text).unwrap_or_else(|e| fail(&format!("invalid stack file: {e}")));
    if let Some(b) = a.bin_dir {
        stack.systemd.bin_dir = b;
    }
    let files = launch::systemd::generate(&stack, &source);
    launch::systemd::write(&a.out, &files).unwrap_or_else(|e| fail(&format!("cannot write {}: {e}", a.out.display())));
    for f in &files {
        println!("{}", a.out.join(&f.name).display());
    }
}

fn damp_main(argv: Vec<String>) {
    let a = DampArgs::parse_from(argv);
    let robot: std::net::SocketAddr = a.robot_addr.parse().unwrap_or_else(|e| fail(&format!("robot address `{}`: {e}", a.robot_addr)));
    let sock =
        std::net::UdpSocket::bind(&a.local_addr).or_else(|_| std::net::UdpSocket::bind("0.0.0.0:0")).unwrap_or_else(|e| fail(&format!("cannot bind: {e}")));
    let datagram = hal::safety::damping_datagram(a.kd).to_bytes();
    let period = Duration::from_millis(2);
    let end = Instant::now() + Duration::from_secs_f64(a.for_s);
    let mut sent = 0u64;
    while Instant::now() < end {
        if sock.send_to(&datagram, robot).is_ok() {
            sent += 1;
        }
        std::thread::sleep(period);
    }
    eprintln!("[launch damp] sent {sent} damping datagrams (kd {}) to {robot} over {:.1} s", a.kd, a.for_s);
}

/// `launch soak`: a stack in real time, sampled for growth.
#[derive(Parser, Debug)]
#[command(
    name = "launch soak",
    about = "Run a stack in real time and report the growth of every process's RSS and fds, the prefix's shared-memory segments and lost samples"
)]
struct SoakArgs {
    /// How long, minutes.
    #[arg(long, default_value_t = 1.0)]
    minutes: f64,
    /// A shipped stack or a stack file (`{soak_scenario}` in arguments: a stand scenario as long as the soak).
    #[arg(long, default_value = "soak")]
    stack: String,
    /// Sampling period, s.
    #[arg(long, default_value_t = 2.0)]
    sample_s: f64,
    /// Prefix (default: unique to this run).
    #[arg(long)]
    prefix: Option<String>,
    /// Do not run `cargo build` for the stack's packages first.
    #[arg(long)]
    no_build: bool,
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
}

fn soak_main(argv: Vec<String>) {
    use std::collections::BTreeMap;
    let a = SoakArgs::parse_from(argv);
    let text = match StackSpec::shipped(&a.stack) {
        Some(t) => t.to_string(),
        None => std::fs::read_to_string(&a.stack).unwrap_or_else(|e| fail(&format!("`{}`: {e}", a.stack))),
    };
    let mut stack = StackSpec::parse(&text).unwrap_or_else(|e| fail(&format!("invalid stack file: {e}")));
    stack.processes = stack.launched();
    let prefix = a.prefix.clone().unwrap_or_else(|| format!("hq_soak_{}", std::process::id()));
    let out_dir = PathBuf::from("out").join("soak");
    std::fs::create_dir_all(&out_dir).unwrap_or_else(|e| fail(&format!("cannot create {}: {e}", out_dir.display())));
    let root = binaries::workspace_root().unwrap_or_else(|| fail("launch soak needs the source checkout (its stand scenario)"));
    let stand = std::fs::read_to_string(root.join("sim_bridge/scenarios/stand.toml")).unwrap_or_else(|e| fail(&format!("stand scenario: {e}")));
    let scenario = out_dir.join(format!("soak_{prefix}.toml"));
    std::fs::write(&scenario, stand.replace("duration-s = 10.0", &format!("duration-s = {:.1}", a.minutes * 60.0 + 60.0)))
        .unwrap_or_else(|e| fail(&e.to_string()));
    for p in &mut stack.processes {
        for arg in &mut p.args {
            *arg = arg.replace("{soak_scenario}", &scenario.display().to_string());
        }
    }
    if !a.no_build {
        let mut pkgs: Vec<&str> = stack.processes.iter().map(|p| p.package.as_str()).collect();
        pkgs.sort_unstable();
        pkgs.dedup();
        binaries::build(&pkgs).unwrap_or_else(|e| fail(&e));
    }
    let paths: Vec<PathBuf> = stack.processes.iter().map(|p| binaries::locate(&p.bin).unwrap_or_else(|e| fail(&e))).collect();
    install_shutdown_handler();
    let shm = std::path::Path::new("/dev/shm");
    let mut series: BTreeMap<String, launch::soak::Series> = BTreeMap::new();
    let (mut seg_t, mut seg_n) = (Vec::new(), Vec::new());
    let mut lost: BTreeMap<String, u64> = BTreeMap::new();
    let mut outcome = "completed";
    let start = Instant::now();
    let mut sup = Supervisor::new(&stack, paths, &prefix, &out_dir.display().to_string());
    {
        let bus = Bus::new(&prefix, "launch_soak").unwrap_or_else(|e| fail(&e.to_string()));
        let mut stats = bus.subscriber::<msgs::LoopStats>(64).unwrap_or_else(|e| fail(&e.to_string()));
        let mut sink = LineSink::default();
        let mut next_sample = start + Duration::from_secs_f64(a.sample_s);
        eprintln!("[launch soak] stack `{}` on prefix `{prefix}` for {} min, sampling every {} s", stack.name, a.minutes, a.sample_s);
        loop {
            while let Ok(l) = sup.lines.try_recv() {
                sink.handle(l);
            }
            if shutdown_requested() {
                outcome = "interrupted";
                break;
            }
            if sup.poll().is_some() {
                outcome = "process_failed";
                break;
            }
            while let Ok(Some(s)) = stats.receive() {
                *lost.entry(s.process_name()).or_default() += s.dropped_inputs;
            }
            let now = Instant::now();
            if now >= next_sample {
                next_sample += Duration::from_secs_f64(a.sample_s);
                let t = start.elapsed().as_secs_f64();
                for (name, pid) in sup.pids() {
                    if let Some(ps) = launch::soak::sample_pid(pid) {
                        series.entry(name).or_default().push(t, &ps);
                    }
                }
                seg_t.push(t);
                seg_n.push(launch::soak::shm_segments(shm, &prefix, true).len() as f64);
            }
            if start.elapsed().as_secs_f64() >= a.minutes * 60.0 {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        sup.stop(Duration::from_secs(3));
        while let Ok(l) = sup.lines.try_recv() {
            sink.handle(l);
        }
    }
    // The launcher's own node is gone too: what is left belongs to nobody.
    std::thread::sleep(Duration::from_millis(200));
    let left = launch::soak::shm_segments(shm, &prefix, false);
    let global_left = launch::soak::shm_segments(shm, &prefix, true).len() - left.len();
    let _ = std::fs::remove_file(&scenario);
    const WARMUP: f64 = 0.2;
    let mut procs = serde_json::Map::new();
    for (name, s) in &series {
        procs.insert(name.clone(), s.summary(WARMUP, lost.get(name).copied().unwrap_or(0)));
    }
    let (seg_growth, seg_slope) = launch::soak::growth(&seg_t, &seg_n, WARMUP);
    let restarts: u32 = sup.reports().iter().map(|r| r.restarts).sum();
    let summary = serde_json::json!({
        "stack": stack.name, "prefix": prefix, "outcome": outcome, "minutes": start.elapsed().as_secs_f64() / 60.0, "sample_s": a.sample_s, "warmup_fraction": WARMUP,
        "processes": procs, "shm_segments_first": seg_n.first(), "shm_segments_last": seg_n.last(), "shm_segments_growth": seg_growth, "shm_segments_slope_per_h": seg_slope,
        "shm_segments_left_after_stop": left, "global_mgmt_left_after_stop": global_left, "restarts": restarts,
    });
    println!("soak `{}`: {outcome} after {:.1} min, {} shm segments left after stop", stack.name, start.elapsed().as_secs_f64() / 60.0, left.len());
    for (name, v) in &procs {
        println!(
            "  {name:<12} rss {} -> {} kB (after warm-up: anonymous {}, shared memory {} kB)  fds {} -> {}  lost {}",
            v["rss_kb_first"], v["rss_kb_last"], v["rss_anon_growth_kb"], v["rss_shmem_growth_kb"], v["fds_first"], v["fds_last"], v["lost_samples"]
        );
    }
    if a.json {
        println!("{summary}");
    }
    std::process::exit(if outcome == "completed" && left.is_empty() { 0 } else { 1 });
}

/// `launch ctl --socket PATH swap FROM TO | restart NAME`: one command to a running launcher.
fn ctl_main(argv: Vec<String>) {
    let (Some(i), true) = (argv.iter().position(|a| a == "--socket"), argv.len() > 3) else {
        fail("usage: launch ctl --socket PATH swap FROM TO | restart NAME");
    };
    let path = PathBuf::from(argv.get(i + 1).unwrap_or_else(|| fail("--socket needs a path")));
    let cmd: Vec<&str> = argv.iter().enumerate().filter(|(k, _)| *k != 0 && *k != i && *k != i + 1).map(|(_, a)| a.as_str()).collect();
    let me = std::env::temp_dir().join(format!("hilqr_ctl_{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&me);
    let sock = std::os::unix::net::UnixDatagram::bind(&me).unwrap_or_else(|e| fail(&format!("cannot bind {}: {e}", me.display())));
    sock.set_read_timeout(Some(Duration::from_secs(10))).expect("timeout");
    sock.send_to(cmd.join(" ").as_bytes(), &path).unwrap_or_else(|e| fail(&format!("cannot send to {}: {e}", path.display())));
    let mut buf = [0u8; 2048];
    let n = sock.recv(&mut buf).unwrap_or_else(|e| fail(&format!("no answer: {e}")));
    let _ = std::fs::remove_file(&me);
    let reply = String::from_utf8_lossy(&buf[..n]).into_owned();
    println!("{reply}");
    let ok = serde_json::from_str::<serde_json::Value>(&reply).ok().is_some_and(|v| v["ok"] == true);
    std::process::exit(if ok { 0 } else { 1 });
}

fn main() {
    let argv: Vec<String> = std::env::args().collect();
    match argv.get(1).map(String::as_str) {
        Some("ctl") => return ctl_main(argv[1..].to_vec()),
        Some("soak") => return soak_main(argv[1..].to_vec()),
        Some("systemd") => return systemd_main(argv[1..].to_vec()),
        Some("damp") => return damp_main(argv[1..].to_vec()),
        _ => {}
    }
    let args = Args::parse();
    if args.print_default_stack {
        print!("{DEFAULT_STACK}");
        return;
    }
    let text = match &args.stack {
        Some(p) => std::fs::read_to_string(p).unwrap_or_else(|e| fail(&format!("cannot read {}: {e}", p.display()))),
        None if args.demo => launch::DEMO_STACK.to_string(),
        None => DEFAULT_STACK.to_string(),
    };
    let mut stack = StackSpec::parse(&text).unwrap_or_else(|e| fail(&format!("invalid stack file: {e}")));
    let out_dir = args.out_dir.clone().unwrap_or_else(|| PathBuf::from("out").join(&stack.name));
    std::fs::create_dir_all(&out_dir).unwrap_or_else(|e| fail(&format!("cannot create {}: {e}", out_dir.display())));
    if let Some(t) = args.timeout_s {
        if !(t.is_finite() && t >= 0.0) {
            fail(&format!("--timeout-s {t}: must be ≥ 0"));
        }
        stack.scenario.timeout_s = t;
    }
    let opts = launch::RunOptions {
        push: args.push,
        push_at: args.push_at,
        clock: args.clock,
        no_planner: args.no_planner,
        scenario: args.scenario.clone(),
        fifo: args.fifo,
        sets: args.sets.clone(),
    };
    let root = binaries::workspace_root().unwrap_or_else(|| PathBuf::from("."));
    let resolved = stack.resolve(&opts, &root, &out_dir).unwrap_or_else(|e| fail(&e));
    // Alternatives (`alternative_to`) are swapped in, never started with their primary.
    let alternatives: Vec<launch::ProcessSpec> = stack.processes.iter().filter(|p| p.alternative_to.is_some()).cloned().collect();
    stack.processes = stack.launched();
    let fifo = match stack.processes.iter().filter_map(|p| p.rt_priority).max().filter(|_| resolved.fifo) {
        None => "off".to_string(),
        Some(prio) => match launch::FifoMode::permitted(prio) {
            Ok(()) => "granted".to_string(),
            Err(e) => {
                eprintln!("[launch] the 1 kHz loops ask for SCHED_FIFO but this user may not have it ({e}): they run at normal priority");
                format!("refused: {e}")
            }
        },
    };
    let prefix = args.prefix.clone().or(stack.prefix.clone()).unwrap_or_else(|| format!("hq_{}_{}", stack.name, std::process::id()));

    let out = out_dir.display().to_string();
    if !args.no_build {
        let mut pkgs: Vec<&str> =
            stack.processes.iter().chain(&alternatives).map(|p| p.package.as_str()).chain(stack.post.iter().map(|p| p.package.as_str())).collect();
        pkgs.sort_unstable();
        pkgs.dedup();
        binaries::build(&pkgs).unwrap_or_else(|e| fail(&e));
    }
    let paths: Vec<PathBuf> = stack.processes.iter().map(|p| binaries::locate(&p.bin).unwrap_or_else(|e| fail(&e))).collect();
    let alternatives: Vec<(launch::ProcessSpec, PathBuf)> = alternatives
        .into_iter()
        .map(|p| {
            let path = binaries::locate(&p.bin).unwrap_or_else(|e| fail(&e));
            (p, path)
        })
        .collect();
    let post_paths: Vec<PathBuf> = stack.post.iter().map(|p| binaries::locate(&p.bin).unwrap_or_else(|e| fail(&e))).collect();

    install_shutdown_handler();
    // The launcher listens for the scenario's end on the stack's prefix.
    let bus = Bus::new(&prefix, "launch").unwrap_or_else(|e| fail(&e.to_string()));
    let mut events = bus.subscriber::<ScenarioEvent>(16).unwrap_or_else(|e| fail(&e.to_string()));

    eprintln!(
        "[launch] stack `{}` on prefix `{prefix}`: {} processes, {} clock{}{}",
        stack.name,
        stack.processes.len(),
        resolved.clock.as_arg(),
        if resolved.planner { "" } else { ", no planner" },
        resolved.scenario.as_ref().map(|s| format!(", scenario {}", s.display())).unwrap_or_default()
    );
    let start = Instant::now();
    let mut sup = Supervisor::new(&stack, paths, &prefix, &out).with_alternatives(alternatives);
    let control = args.control.as_ref().map(|p| {
        let _ = std::fs::remove_file(p);
        let s = std::os::unix::net::UnixDatagram::bind(p).unwrap_or_else(|e| fail(&format!("cannot bind the control socket {}: {e}", p.display())));
        s.set_nonblocking(true).expect("non-blocking control socket");
        s
    });
    let mut sink = LineSink::default();
    let mut scenario_value = None;
    let outcome = loop {
        while let Ok(l) = sup.lines.try_recv() {
            sink.handle(l);
        }
        if shutdown_requested() {
            break Outcome::Interrupted;
        }
        if let Some(o) = sup.poll() {
            break o;
        }
        if let Some(c) = &control {
            let mut buf = [0u8; 512];
            while let Ok((n, from)) = c.recv_from(&mut buf) {
                let reply = sup.command(String::from_utf8_lossy(&buf[..n]).trim());
                if let Some(path) = from.as_pathname() {
                    let _ = c.send_to(reply.to_string().as_bytes(), path);
                }
            }
        }
        if let Ok(Some(e)) = events.receive() {
            if stack.scenario.end_on_event && e.kind() == Some(ScenarioEventKind::End) {
                scenario_value = Some(e.value);
                break Outcome::ScenarioEnd;
            }
        }
        if stack.scenario.timeout_s > 0.0 && start.elapsed().as_secs_f64() > stack.scenario.timeout_s {
            break Outcome::Timeout;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    eprintln!("[launch] stopping ({})", outcome.as_str());
    sup.stop(Duration::from_secs(3));
    // The launcher's own node: dropped here, since `exit` below runs no destructors (it would leave
    // its segments in /dev/shm under a prefix nobody opens again).
    drop(events);
    drop(bus);
    while let Ok(l) = sup.lines.try_recv() {
        sink.handle(l);
    }
    let mut post_ok = true;
    for (p, path) in stack.post.iter().zip(&post_paths) {
        let res = std::process::Command::new(path).args(launch::stack::expand_args(&p.args, &out, &prefix)).output();
        match res {
            Ok(o) => {
                for line in String::from_utf8_lossy(&o.stdout).lines() {
                    println!("[{}] {line}", p.name);
                }
                for line in String::from_utf8_lossy(&o.stderr).lines() {
                    eprintln!("[{}] {line}", p.name);
                }
                post_ok &= o.status.success();
            }
            Err(e) => {
                eprintln!("[launch] cannot run {}: {e}", p.name);
                post_ok = false;
            }
        }
    }
    if let Some(p) = &args.control {
        let _ = std::fs::remove_file(p);
    }
    let reports = sup.reports();
    let ok = matches!(outcome, Outcome::ScenarioEnd | Outcome::AllExited) && reports.iter().all(|r| !r.failed) && post_ok;

    println!("stack `{}`: {} after {:.1} s", stack.name, outcome.as_str(), start.elapsed().as_secs_f64());
    for r in &reports {
        println!("  {:<16} restarts {}  exit {:?}{}", r.name, r.restarts, r.exit_code, if r.failed { "  FAILED" } else { "" });
    }
    for (key, path) in &stack.summary {
        let value = launch::stack::lookup(&sink.summaries, path).map(|v| v.to_string()).unwrap_or_else(|| "-".into());
        println!("  {key:<28} {value}");
    }
    if args.json {
        let procs: Vec<_> =
            reports.iter().map(|r| serde_json::json!({"name": r.name, "restarts": r.restarts, "exit_code": r.exit_code, "failed": r.failed})).collect();
        let summary = serde_json::json!({
            "stack": stack.name, "prefix": prefix, "outcome": outcome.as_str(), "ok": ok, "out_dir": out,
            "clock": resolved.clock.as_arg(), "planner": resolved.planner, "fifo": fifo, "sets": args.sets, "push_mps": args.push, "push_at_s": args.push_at,
            "scenario": resolved.scenario.as_ref().map(|s| s.display().to_string()),
            "duration_s": start.elapsed().as_secs_f64(), "scenario_value": scenario_value,
            "processes": procs, "summaries": sink.summaries,
        });
        let mut summary = summary;
        for (key, path) in &stack.summary {
            let value = launch::stack::lookup(&sink.summaries, path).cloned().unwrap_or(serde_json::Value::Null);
            summary[key.as_str()] = value;
        }
        println!("{summary}");
    }
    std::process::exit(if ok { 0 } else { 1 });
}

fn fail(msg: &str) -> ! {
    eprintln!("launch: {msg}");
    std::process::exit(2);
}
