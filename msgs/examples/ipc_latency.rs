//! One-way latency between two processes through iceoryx2, for `LowState` (~1 KB) and
//! `Trajectory` (~310 KB), with event wake-up and with busy polling on a pinned core, against a
//! Unix-domain stream socket that copies the same bytes.
//!
//! Method: the publisher stamps `CLOCK_MONOTONIC` after the payload is written (the header stamp
//! of `publish_with`); the subscriber reads the clock right after `receive()` returns. Both run
//! on this machine, so the clocks agree. The first `--warmup` samples touch every shared-memory
//! slot and are not counted. Samples are paced at `--rate-hz` with absolute deadlines.
//!
//! `cargo run --release -p msgs --example ipc_latency -- --json`

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Command, Stdio};
use std::time::Duration;

use clap::{Parser, ValueEnum};
use msgs::process::{apply_realtime, PeriodicTimer, RealtimeSettings};
use msgs::{monotonic_ns, Bus, LowState, Topic, Trajectory};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Role {
    Main,
    Sub,
    UdsSub,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Payload {
    LowState,
    Trajectory,
}

#[derive(Parser, Debug)]
struct Args {
    /// Samples measured per mode.
    #[arg(long, default_value_t = 5000)]
    count: usize,
    /// Samples sent first and not measured (touch every slot).
    #[arg(long, default_value_t = 200)]
    warmup: usize,
    /// Publishing rate.
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
    #[arg(long, value_enum, default_value = "main", hide = true)]
    role: Role,
    #[arg(long, value_enum, default_value = "low-state", hide = true)]
    payload: Payload,
    #[arg(long, hide = true)]
    poll: bool,
    #[arg(long, default_value = "", hide = true)]
    prefix: String,
    #[arg(long, default_value = "", hide = true)]
    socket: String,
    /// Instead of the full table: where the Trajectory polling latency goes (pinned polling only;
    /// variants with a store fence before the stamp, without the subscriber's validate()).
    #[arg(long)]
    probe: bool,
    /// Subscriber: do not read the payload (no validate()).
    #[arg(long, hide = true)]
    no_validate: bool,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    robot::stats::percentile_sorted(sorted, p).unwrap_or(f64::NAN)
}

#[derive(Debug, Clone, Copy, Default)]
struct Measured {
    p50: f64,
    p99: f64,
    max: f64,
    received: usize,
    lost: u64,
    validate_p50: f64,
    /// Subscriber's minor page faults per measured sample.
    faults_per_sample: f64,
    /// Publisher: header stamp → `publish_with` returned (send + notify), p50, µs.
    send_p50: f64,
}

fn minor_faults() -> u64 {
    // SAFETY: getrusage writes into the struct we own.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    ru.ru_minflt as u64
}

fn summarise(mut lat_us: Vec<f64>, lost: u64) -> Measured {
    robot::stats::sort(&mut lat_us);
    Measured { p50: percentile(&lat_us, 0.5), p99: percentile(&lat_us, 0.99), max: *lat_us.last().unwrap_or(&f64::NAN), received: lat_us.len(), lost, validate_p50: f64::NAN, ..Default::default() }
}

fn print_measured(m: &Measured) {
    println!("{} {} {} {} {} {} {}", m.p50, m.p99, m.max, m.received, m.lost, m.validate_p50, m.faults_per_sample);
}

fn parse_measured(out: &str) -> Measured {
    let line = out.lines().last().unwrap_or("");
    let f: Vec<f64> = line.split_whitespace().filter_map(|t| t.parse().ok()).collect();
    if f.len() != 7 {
        return Measured { p50: f64::NAN, p99: f64::NAN, max: f64::NAN, received: 0, lost: u64::MAX, validate_p50: f64::NAN, ..Default::default() };
    }
    Measured { p50: f[0], p99: f[1], max: f[2], received: f[3] as usize, lost: f[4] as u64, validate_p50: f[5], faults_per_sample: f[6], send_p50: f64::NAN }
}

/// Subscriber side: receive `warmup + count` samples (or give up after 2 s of silence).
fn run_sub<T: Topic>(a: &Args) {
    if a.poll {
        apply_realtime(&RealtimeSettings { cpu: Some(1), ..Default::default() });
    }
    let bus = Bus::new(&a.prefix, "lat_sub").expect("bus");
    let mut sub = bus.subscriber::<T>(16).expect("subscriber");
    println!("ready");
    std::io::stdout().flush().ok();
    let total = (a.warmup + a.count) as u64;
    let mut lat = Vec::with_capacity(a.count);
    let mut validate_us = Vec::with_capacity(a.count);
    let mut last_rx = monotonic_ns();
    let mut last_seq = None;
    let mut faults_at_warmup = None;
    loop {
        if !a.poll {
            let _ = sub.wait(Duration::from_millis(100));
        }
        while let Some(s) = sub.receive_unvalidated().expect("receive") {
            let now = monotonic_ns();
            let h = *Topic::header(s.payload());
            if h.seq + 1 == a.warmup as u64 {
                faults_at_warmup = Some(minor_faults());
            }
            // What a controller pays on top of the transport: validate() of the whole payload.
            let valid = a.no_validate || s.payload().validate().is_ok();
            let validated = monotonic_ns();
            if h.seq >= a.warmup as u64 && valid {
                lat.push((now - h.stamp_ns) as f64 / 1e3);
                validate_us.push((validated - now) as f64 / 1e3);
            }
            last_seq = Some(h.seq);
            last_rx = now;
        }
        if last_seq.is_some_and(|s| s + 1 >= total) || monotonic_ns() - last_rx > 2_000_000_000 {
            break;
        }
    }
    let lost = sub.stats().lost + total.saturating_sub(last_seq.map_or(0, |s| s + 1));
    robot::stats::sort(&mut validate_us);
    let measured = lat.len().max(1) as f64;
    let mut m = summarise(lat, lost);
    m.validate_p50 = if a.no_validate { f64::NAN } else { percentile(&validate_us, 0.5) };
    m.faults_per_sample = faults_at_warmup.map_or(f64::NAN, |f0| (minor_faults() - f0) as f64 / measured);
    print_measured(&m);
}

/// Publisher side: pace `warmup + count` samples; the subscriber child is already listening.
fn run_pub<T: Topic>(a: &Args, prefix: &str, poll: bool, payload: Payload, make_valid: fn(&mut T)) -> Measured {
    run_pub_with(a, prefix, poll, payload, make_valid, false, false)
}

/// [`run_pub`] with the probe's variants: `fence` issues a full memory fence at the end of the
/// fill, so the header stamp is taken only once every payload store has drained from the store
/// buffer (x86 makes stores visible in order: the send's queue entry cannot overtake them);
/// `no_validate` tells the subscriber not to read the payload.
fn run_pub_with<T: Topic>(a: &Args, prefix: &str, poll: bool, payload: Payload, make_valid: fn(&mut T), fence: bool, no_validate: bool) -> Measured {
    let exe = std::env::current_exe().expect("exe");
    let payload_arg = match payload {
        Payload::LowState => "low-state",
        Payload::Trajectory => "trajectory",
    };
    let mut args = vec!["--role", "sub", "--payload", payload_arg, "--prefix", prefix];
    let count = a.count.to_string();
    let warmup = a.warmup.to_string();
    args.extend(["--count", &count, "--warmup", &warmup]);
    if poll {
        args.push("--poll");
    }
    if no_validate {
        args.push("--no-validate");
    }
    let mut child = Command::new(&exe).args(&args).env("IOX2_LOG_LEVEL", "Error").stdout(Stdio::piped()).spawn().expect("spawn");
    let mut out = child.stdout.take().expect("stdout");
    let mut ready = [0u8; 6];
    out.read_exact(&mut ready).expect("child ready");
    if poll {
        apply_realtime(&RealtimeSettings { cpu: Some(0), ..Default::default() });
    }
    let bus = Bus::new(prefix, "lat_pub").expect("bus");
    let mut publisher = bus.publisher::<T>().expect("publisher");
    std::thread::sleep(Duration::from_millis(100));
    let mut timer = PeriodicTimer::new((1e9 / a.rate_hz) as u64);
    let mut send_us = Vec::with_capacity(a.count);
    for i in 0..a.warmup + a.count {
        timer.wait();
        let h = publisher
            .publish_with(|p| {
                // Write a valid payload (the subscriber validates it); the header is stamped after.
                make_valid(p);
                p.header_mut().seq = i as u64;
                if fence {
                    std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
                }
            })
            .expect("publish");
        if i >= a.warmup {
            send_us.push((monotonic_ns() - h.stamp_ns) as f64 / 1e3);
        }
    }
    let mut text = String::new();
    out.read_to_string(&mut text).ok();
    let _ = child.wait();
    let mut m = parse_measured(&text);
    robot::stats::sort(&mut send_us);
    m.send_p50 = percentile(&send_us, 0.5);
    m
}

fn valid_low_state(s: &mut LowState) {
    s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
    s.source = msgs::StateSource::Simulation as u8;
}

/// A full 64-knot plan, so every byte of the 310 KB payload is written as a planner would.
fn valid_trajectory(t: &mut Trajectory) {
    t.knot_count = msgs::MAX_KNOTS as u32;
    t.knot_dt = 0.01;
    for k in t.knots.iter_mut() {
        k.q[6] = 1.0;
        k.k.fill(0.5);
    }
}

fn json_num(x: f64) -> String {
    if x.is_finite() { format!("{x:.2}") } else { "null".into() }
}

fn run_uds_sub(a: &Args, size: usize) {
    let mut s = UnixStream::connect(&a.socket).expect("connect");
    let total = a.warmup + a.count;
    let mut buf = vec![0u8; size];
    let mut lat = Vec::with_capacity(a.count);
    for i in 0..total {
        if s.read_exact(&mut buf).is_err() {
            break;
        }
        let now = monotonic_ns();
        let stamp = u64::from_le_bytes(buf[0..8].try_into().expect("8 bytes"));
        if i >= a.warmup {
            lat.push((now - stamp) as f64 / 1e3);
        }
    }
    let lost = (a.count - lat.len()) as u64;
    print_measured(&summarise(lat, lost));
}

/// Baseline: the same bytes copied through a Unix-domain stream socket.
fn run_uds(a: &Args, size: usize) -> Measured {
    let path = std::env::temp_dir().join(format!("hq_lat_{}_{size}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).expect("bind");
    let exe = std::env::current_exe().expect("exe");
    let payload = if size == std::mem::size_of::<Trajectory>() { "trajectory" } else { "low-state" };
    let child = Command::new(&exe)
        .args(["--role", "uds-sub", "--payload", payload, "--socket", path.to_str().expect("utf8")])
        .args(["--count", &a.count.to_string(), "--warmup", &a.warmup.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn");
    let (mut conn, _) = listener.accept().expect("accept");
    let mut buf = vec![0u8; size];
    let mut timer = PeriodicTimer::new((1e9 / a.rate_hz) as u64);
    for i in 0..a.warmup + a.count {
        timer.wait();
        buf[8] = i as u8; // the payload is "written" ...
        buf[0..8].copy_from_slice(&monotonic_ns().to_le_bytes()); // ... then stamped, as above
        if conn.write_all(&buf).is_err() {
            break;
        }
    }
    let out = child.wait_with_output().expect("child");
    let _ = std::fs::remove_file(&path);
    parse_measured(&String::from_utf8_lossy(&out.stdout))
}

fn main() {
    let a = Args::parse();
    match (a.role, a.payload) {
        (Role::Sub, Payload::LowState) => return run_sub::<LowState>(&a),
        (Role::Sub, Payload::Trajectory) => return run_sub::<Trajectory>(&a),
        (Role::UdsSub, Payload::LowState) => return run_uds_sub(&a, std::mem::size_of::<LowState>()),
        (Role::UdsSub, Payload::Trajectory) => return run_uds_sub(&a, std::mem::size_of::<Trajectory>()),
        (Role::Main, _) => {}
    }
    let base = format!("hq_lat_{}", std::process::id());
    if a.probe {
        return probe(&a, &base);
    }
    let ls_event = run_pub::<LowState>(&a, &format!("{base}_a"), false, Payload::LowState, valid_low_state);
    let tr_event = run_pub::<Trajectory>(&a, &format!("{base}_b"), false, Payload::Trajectory, valid_trajectory);
    let ls_poll = run_pub::<LowState>(&a, &format!("{base}_c"), true, Payload::LowState, valid_low_state);
    let tr_poll = run_pub::<Trajectory>(&a, &format!("{base}_d"), true, Payload::Trajectory, valid_trajectory);
    let uds_ls = run_uds(&a, std::mem::size_of::<LowState>());
    let uds_tr = run_uds(&a, std::mem::size_of::<Trajectory>());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load1 = load.split_whitespace().next().unwrap_or("?").to_string();

    println!(
        "one-way latency, {} samples at {} Hz after {} warm-up (µs; LowState {} B, Trajectory {} B; load {load1})",
        a.count,
        a.rate_hz,
        a.warmup,
        std::mem::size_of::<LowState>(),
        std::mem::size_of::<Trajectory>()
    );
    println!("{:<28} {:>8} {:>8} {:>9} {:>9} {:>6} {:>12}", "mode", "p50", "p99", "max", "received", "lost", "validate p50");
    for (name, m) in [
        ("iceoryx2 LowState event", &ls_event),
        ("iceoryx2 Trajectory event", &tr_event),
        ("iceoryx2 LowState poll", &ls_poll),
        ("iceoryx2 Trajectory poll", &tr_poll),
        ("UDS stream LowState copy", &uds_ls),
        ("UDS stream Trajectory copy", &uds_tr),
    ] {
        println!("{name:<28} {:>8.1} {:>8.1} {:>9.1} {:>9} {:>6} {:>12.1}", m.p50, m.p99, m.max, m.received, m.lost, m.validate_p50);
    }
    let lost = ls_event.lost + tr_event.lost + ls_poll.lost + tr_poll.lost;
    if a.json {
        let fields = [
            ("lowstate_event_p99_us", ls_event.p99),
            ("trajectory_event_p99_us", tr_event.p99),
            ("lowstate_poll_p99_us", ls_poll.p99),
            ("trajectory_poll_p99_us", tr_poll.p99),
            ("uds_lowstate_p99_us", uds_ls.p99),
            ("uds_trajectory_p99_us", uds_tr.p99),
            ("lowstate_event_p50_us", ls_event.p50),
            ("trajectory_event_p50_us", tr_event.p50),
            ("lowstate_poll_p50_us", ls_poll.p50),
            ("trajectory_poll_p50_us", tr_poll.p50),
            ("uds_lowstate_p50_us", uds_ls.p50),
            ("uds_trajectory_p50_us", uds_tr.p50),
            ("lowstate_validate_p50_us", ls_event.validate_p50),
            ("trajectory_validate_p50_us", tr_event.validate_p50),
        ];
        let body: Vec<String> = fields.iter().map(|(k, v)| format!("\"{k}\":{}", json_num(*v))).collect();
        println!("{{{},\"lost\":{lost},\"samples\":{},\"loadavg_1m\":\"{load1}\"}}", body.join(","), a.count);
    }
}

/// Where the Trajectory's polled latency goes: the same pinned-polling measurement with one
/// factor changed at a time.
fn probe(a: &Args, base: &str) {
    // Interleaved, LowState first and last, so a drift of the machine's state shows.
    let ls = run_pub_with::<LowState>(a, &format!("{base}_p0"), true, Payload::LowState, valid_low_state, false, false);
    let tr = run_pub_with::<Trajectory>(a, &format!("{base}_p1"), true, Payload::Trajectory, valid_trajectory, false, false);
    let ls_f = run_pub_with::<LowState>(a, &format!("{base}_p4"), true, Payload::LowState, valid_low_state, true, false);
    let tr_nv = run_pub_with::<Trajectory>(a, &format!("{base}_p2"), true, Payload::Trajectory, valid_trajectory, false, true);
    let tr_f = run_pub_with::<Trajectory>(a, &format!("{base}_p3"), true, Payload::Trajectory, valid_trajectory, true, false);
    let ls_end = run_pub_with::<LowState>(a, &format!("{base}_p5"), true, Payload::LowState, valid_low_state, false, false);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("probe: pinned polling, {} samples at {} Hz (µs; load {})", a.count, a.rate_hz, load.split_whitespace().next().unwrap_or("?"));
    println!("{:<44} {:>7} {:>7} {:>9} {:>11} {:>12}", "variant", "p50", "p99", "send p50", "faults/smp", "validate p50");
    for (name, m) in [
        ("LowState", &ls),
        ("Trajectory", &tr),
        ("Trajectory, subscriber does not validate", &tr_nv),
        ("Trajectory, fence before the stamp", &tr_f),
        ("LowState, fence before the stamp", &ls_f),
        ("LowState again (last)", &ls_end),
    ] {
        println!("{name:<44} {:>7.2} {:>7.2} {:>9.2} {:>11.3} {:>12.2}", m.p50, m.p99, m.send_p50, m.faults_per_sample, m.validate_p50);
    }
    if a.json {
        let f = |m: &Measured| format!("{{\"p50_us\":{},\"p99_us\":{},\"send_p50_us\":{},\"faults_per_sample\":{}}}", json_num(m.p50), json_num(m.p99), json_num(m.send_p50), json_num(m.faults_per_sample));
        println!(
            "{{\"lowstate\":{},\"trajectory\":{},\"trajectory_no_validate\":{},\"trajectory_fence\":{},\"lowstate_fence\":{},\"lowstate_last\":{}}}",
            f(&ls), f(&tr), f(&tr_nv), f(&tr_f), f(&ls_f), f(&ls_end)
        );
    }
}
