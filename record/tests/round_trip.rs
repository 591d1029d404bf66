//! Record → replay → record with real processes, compared sample by sample; truncated files.
//!
//! If the recorder dropped or reordered samples, if replay changed payload bytes, or if a killed
//! recorder left an unreadable file, these comparisons would fail.

use std::process::{Command, Stdio};
use std::time::Duration;

use process_tests::ChildGuard;
use record::{read_recording, reader::read_bytes, TopicKind};

const RECORD: &str = env!("CARGO_BIN_EXE_record");
const FEEDER: &str = env!("CARGO_BIN_EXE_record_test_feeder");

fn prefix(tag: &str) -> String {
    format!("hqt_rec_{tag}_{}", std::process::id())
}

/// Start a process whose guard kills it if the test fails before `stop`.
fn spawn(exe: &str, args: &[&str]) -> ChildGuard {
    ChildGuard::start(Command::new(exe).args(args).stdout(Stdio::null()))
}

/// Signal the process and wait for it (killed after 10 s).
fn stop(c: ChildGuard, sig: i32) {
    let _ = c.stop(sig, Duration::from_secs(10));
}

/// Run a process to its end (killed after 60 s); whether it succeeded.
fn run(exe: &str, args: &[&str]) -> bool {
    spawn(exe, args).output(Duration::from_secs(60)).success()
}

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("hq_rec_{}_{name}", std::process::id()))
}

const N: u64 = 200;

fn expected_counts() -> Vec<(TopicKind, usize)> {
    TopicKind::ALL.iter().map(|&k| (k, if k == TopicKind::Trajectory { (N as usize).div_ceil(10) } else { N as usize })).collect()
}

#[test]
fn recording_replayed_onto_a_new_prefix_records_the_same_samples() {
    let (p1, p2) = (prefix("a"), prefix("b"));
    let (f1, f2) = (tmp("first.mcap"), tmp("second.mcap"));
    let rec1 = spawn(RECORD, &["capture", "--prefix", &p1, "--out", f1.to_str().unwrap()]);
    std::thread::sleep(Duration::from_millis(400));
    assert!(run(FEEDER, &["--prefix", &p1, "--count", &N.to_string()]));
    std::thread::sleep(Duration::from_millis(300));
    stop(rec1, libc::SIGTERM);
    let first = read_recording(&f1).unwrap();
    assert!(first.stopped_early.is_none(), "{:?}", first.stopped_early);
    for (k, n) in expected_counts() {
        assert_eq!(first.counts().get(&k).copied().unwrap_or(0), n, "{k:?} in the first recording");
    }

    let rec2 = spawn(RECORD, &["capture", "--prefix", &p2, "--out", f2.to_str().unwrap()]);
    std::thread::sleep(Duration::from_millis(400));
    assert!(run(RECORD, &["replay", "--prefix", &p2, f1.to_str().unwrap(), "--speed", "1.0"]));
    std::thread::sleep(Duration::from_millis(300));
    stop(rec2, libc::SIGTERM);
    let second = read_recording(&f2).unwrap();
    for k in TopicKind::ALL {
        let a: Vec<_> = first.of(k).collect();
        let b: Vec<_> = second.of(k).collect();
        assert_eq!(a.len(), b.len(), "{k:?}: sample count after replay");
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            // The 32-byte header is re-stamped by the replaying publisher; the payload must match,
            // except LowState's `source`, which a replay marks as Replay.
            let (mut px, mut py) = (x.data[32..].to_vec(), y.data[32..].to_vec());
            if k == TopicKind::LowState {
                let src = std::mem::offset_of!(msgs::LowState, source) - 32;
                assert_eq!(py[src], msgs::StateSource::Replay as u8);
                px[src] = 0;
                py[src] = 0;
            }
            assert!(px == py, "{k:?} sample {i} differs after replay");
        }
    }
    let _ = std::fs::remove_file(&f1);
    let _ = std::fs::remove_file(&f2);
}

#[test]
fn a_truncated_recording_is_read_up_to_its_last_complete_chunk_and_says_where_it_stops() {
    let p = prefix("t");
    let f = tmp("trunc.mcap");
    let rec = spawn(RECORD, &["capture", "--prefix", &p, "--out", f.to_str().unwrap(), "--chunk-bytes", "65536"]);
    std::thread::sleep(Duration::from_millis(400));
    assert!(run(FEEDER, &["--prefix", &p, "--count", &N.to_string()]));
    std::thread::sleep(Duration::from_millis(300));
    stop(rec, libc::SIGTERM);
    let full = std::fs::read(&f).unwrap();
    let complete = read_bytes(&full).unwrap();
    assert!(complete.stopped_early.is_none());
    let total = complete.messages.len();
    // Cuts inside the data section lose the open chunk; a cut in the summary section (the last
    // few KB) loses no message, but the reader must still say the file is incomplete.
    for (cut, in_data) in [(full.len() / 4, true), (full.len() / 2, true), (full.len() - 16, false)] {
        let part = read_bytes(&full[..cut]).unwrap();
        let why = part.stopped_early.as_deref().expect("a cut file must say it stopped early");
        assert!(why.contains("stopped after"), "{why}");
        assert!(if in_data { part.messages.len() < total } else { part.messages.len() <= total });
        assert!(!part.messages.is_empty(), "earlier chunks must survive a cut at {cut}");
        // What was read is exactly the beginning of the full recording.
        for (a, b) in part.messages.iter().zip(&complete.messages) {
            assert_eq!((a.kind, a.log_time, &a.data), (b.kind, b.log_time, &b.data));
        }
    }
    let _ = std::fs::remove_file(&f);
}

#[test]
fn a_sigkilled_recorder_leaves_a_readable_file() {
    let p = prefix("k");
    let f = tmp("killed.mcap");
    let rec = spawn(RECORD, &["capture", "--prefix", &p, "--out", f.to_str().unwrap(), "--chunk-bytes", "32768"]);
    std::thread::sleep(Duration::from_millis(400));
    let feeder = spawn(FEEDER, &["--prefix", &p, "--count", "1000"]);
    std::thread::sleep(Duration::from_millis(1500));
    stop(rec, libc::SIGKILL);
    stop(feeder, libc::SIGKILL);
    let r = read_recording(&f).unwrap();
    assert!(r.stopped_early.is_some(), "a killed recorder never wrote its summary");
    assert!(r.messages.len() > 100, "completed chunks must be readable: {}", r.messages.len());
    let _ = std::fs::remove_file(&f);
}
