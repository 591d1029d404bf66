//! A stop of the sweep (SIGINT/SIGTERM sets `interrupt::requested`) reaches the running trial's
//! launcher as SIGTERM, and no further trial starts. A stand-in `launch` (a shell script that
//! records its start and the SIGTERM it gets) keeps this fast; its own process, since the flag is
//! global.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use experiments::store::Store;
use experiments::sweep;
use experiments::trial::{Controller, Paths, Table, TrialOptions, TrialSpec};

fn spec(at: f64) -> TrialSpec {
    TrialSpec {
        table: Table::Table2,
        controller: Controller::InstantQp,
        push_mps: Some(1.0),
        push_at_s: Some(at),
        block_at_s: None,
        block_ms: None,
        seed: 4,
        options: TrialOptions::lock_step(),
    }
}

#[test]
fn a_stop_terminates_the_running_launcher_and_starts_no_other_trial() {
    let base = std::env::temp_dir().join(format!("exp_interrupt_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let bin = base.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    // Arguments: --no-build --json STACK --out-dir DIR ...: $5 is the trial directory. It gives up
    // by itself after 5 s, so that a sweep that fails to stop it fails the test instead of hanging.
    let script = "#!/bin/sh\ntouch \"$5/started\"\ntrap 'touch \"$5/got_sigterm\"; exit 1' TERM\ni=0\nwhile [ $i -lt 100 ]; do sleep 0.05; i=$((i+1)); done\n";
    std::fs::write(bin.join("launch"), script).unwrap();
    std::fs::set_permissions(bin.join("launch"), std::fs::Permissions::from_mode(0o755)).unwrap();
    let root = sweep::workspace_root();
    let paths = Paths { root: root.clone(), bin_dir: bin, base_scenario: root.join("sim_bridge/scenarios/walk_10s.toml"), timeout_s: 60.0 };
    let out = base.join("out");
    let planned: Vec<TrialSpec> = [0.601, 0.801, 1.001].map(spec).to_vec();
    let store = Store::open(&out.join("trials.jsonl")).unwrap();
    let started = |s: &TrialSpec| out.join("trials").join(s.dir_name()).join("started").is_file();
    let stopper = {
        let first = planned[0].clone();
        let out = out.clone();
        std::thread::spawn(move || {
            let t0 = Instant::now();
            while !out.join("trials").join(first.dir_name()).join("started").is_file() && t0.elapsed() < Duration::from_secs(20) {
                std::thread::sleep(Duration::from_millis(20));
            }
            experiments::interrupt::request();
        })
    };
    let t0 = Instant::now();
    let o = sweep::run(&planned, store, &paths, &out, 1);
    stopper.join().unwrap();
    assert!(t0.elapsed() < Duration::from_secs(4), "the sweep did not stop: {:?}", t0.elapsed());
    let dir = |s: &TrialSpec| -> PathBuf { out.join("trials").join(s.dir_name()) };
    assert!(Path::new(&dir(&planned[0])).join("got_sigterm").is_file(), "the running launcher got no SIGTERM");
    assert!(!started(&planned[1]) && !started(&planned[2]), "a trial started after the stop");
    assert_eq!((o.ran, o.failed.len()), (0, 1), "the interrupted trial is no result (it runs again on resume)");
    assert_eq!(o.store.rows().count(), 0);
    std::fs::remove_dir_all(&base).unwrap();
}
