//! `experiments table2|table3|report|push-times`: see the crate docs and experiments/README.md.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use experiments::cli::{Cli, Cmd, PushTimesArgs, ReportArgs, SweepArgs};
use experiments::provenance::{self, SweepRecord};
use experiments::push_times::{paper_push_times, GaitTiming, FOOT_NAMES, GAIT_CLOCK_OFFSET_S};
use experiments::store::Store;
use experiments::sweep::{self, own_dir, workspace_root};
use experiments::trial::{Paths, Table};

fn main() {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Table2(a) => sweep_main(Table::Table2, a),
        Cmd::Table3(a) => sweep_main(Table::Table3, a),
        Cmd::Report(r) => report_main(r),
        Cmd::PushTimes(p) => push_times_main(p),
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("experiments: {msg}");
    std::process::exit(2);
}

fn reference_path(given: &Option<PathBuf>) -> PathBuf {
    given.clone().unwrap_or_else(|| workspace_root().join("gait_reference/refs/trot_0p2.json"))
}

fn validate(a: &SweepArgs) -> Result<(), String> {
    if a.controllers.is_empty() {
        return Err("--controllers: none given".into());
    }
    if a.pushes.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err("--pushes: speeds must be > 0".into());
    }
    if a.friction.is_some_and(|m| !(m.is_finite() && m >= 0.0)) || a.mass_scale.is_some_and(|s| !(0.0..0.9).contains(&s)) {
        return Err("--friction must be ≥ 0 and --mass-scale in [0, 0.9)".into());
    }
    if !(a.delay_ms.is_finite() && (0.0..=1000.0).contains(&a.delay_ms))
        || !(a.block_ms.is_finite() && a.block_ms > 0.0)
        || !(a.block_at.is_finite() && a.block_at >= 0.0)
    {
        return Err("--delay-ms must be in [0, 1000], --block-ms > 0, --block-at ≥ 0".into());
    }
    if a.jobs == Some(0) || a.trials == Some(0) {
        return Err("--jobs and --trials must be ≥ 1".into());
    }
    Ok(())
}

fn sweep_main(table: Table, a: SweepArgs) {
    let start = Instant::now();
    let started_utc = provenance::now_utc();
    let machine = provenance::machine_note();
    validate(&a).unwrap_or_else(|e| fail(&e));
    let root = workspace_root();
    let out =
        std::path::absolute(a.out.clone().unwrap_or_else(|| PathBuf::from("out/experiments").join(table.name()))).unwrap_or_else(|e| fail(&e.to_string()));
    std::fs::create_dir_all(&out).unwrap_or_else(|e| fail(&format!("{}: {e}", out.display())));
    let reference = reference_path(&a.reference);
    let times = match table {
        Table::Table2 => sweep::push_times(&a, &reference).unwrap_or_else(|e| fail(&e)),
        Table::Table3 => Vec::new(),
    };
    let planned = sweep::plan(table, &a, &times);
    let per_cell = match table {
        Table::Table2 => times.len() * sweep::trials_per_cell(table, &a),
        Table::Table3 => sweep::trials_per_cell(table, &a),
    };
    let mut store = Store::open(&out.join("trials.jsonl")).unwrap_or_else(|e| fail(&e));
    if store.truncated > 0 {
        eprintln!("[experiments] {}: dropped a truncated last line (an interrupted write); that trial runs again", out.join("trials.jsonl").display());
    }
    let outcome = if !a.merge.is_empty() {
        let (added, conflicting) = store.merge(&a.merge).unwrap_or_else(|e| fail(&e));
        let records = provenance::merge_beside(&a.merge, &out.join("sweeps.jsonl")).unwrap_or_else(|e| fail(&e));
        eprintln!("[experiments] took {records} sweep record(s) from beside the merged files");
        eprintln!(
            "[experiments] merged {added} trial(s) into {}{}",
            out.join("trials.jsonl").display(),
            if conflicting > 0 { format!(", {conflicting} with a different result for the same id kept as they were here") } else { String::new() }
        );
        sweep::SweepOutcome { store, ran: 0, skipped: 0, failed: Vec::new(), trial_walls: Vec::new() }
    } else {
        sweep::check_stacks(&root, &a.controllers).unwrap_or_else(|e| fail(&e));
        let mine = a.shard.select(&planned);
        if !a.no_build {
            let pkgs = sweep::packages(&root, &a.controllers).unwrap_or_else(|e| fail(&e));
            sweep::build(&root, &pkgs).unwrap_or_else(|e| fail(&e));
        }
        let bin_dir = own_dir();
        for b in ["launch", "record"] {
            if !bin_dir.join(b).is_file() {
                fail(&format!("{} is missing: build the stack's binaries (cargo build --bins), or drop --no-build", bin_dir.join(b).display()));
            }
        }
        let jobs = a.jobs.unwrap_or(if a.clock == "lock-step" { 2 } else { 1 });
        let paths = Paths { root: root.clone(), bin_dir, base_scenario: root.join("sim_bridge/scenarios/walk_10s.toml"), timeout_s: a.trial_timeout_s };
        eprintln!(
            "[experiments] {}: {} trial(s){}, {jobs} at a time, {} clock, results in {}",
            table.name(),
            mine.len(),
            if a.shard.count > 1 { format!(" (shard {}/{} of {})", a.shard.index, a.shard.count, planned.len()) } else { String::new() },
            a.clock,
            out.display()
        );
        experiments::interrupt::install();
        let o = sweep::run(&mine, store, &paths, &out, jobs);
        if experiments::interrupt::requested() {
            eprintln!("[experiments] stopped: the trials that finished are stored; run the same command again to resume");
        }
        let mean = (!o.trial_walls.is_empty()).then(|| o.trial_walls.iter().sum::<f64>() / o.trial_walls.len() as f64);
        let record = SweepRecord {
            table: table.name().into(),
            command: std::env::args().collect::<Vec<_>>().join(" "),
            commit: provenance::git_commit(&root),
            started_utc,
            machine,
            clock: a.clock.clone(),
            jobs,
            trials_run: o.ran,
            trials_skipped: o.skipped,
            trials_failed: o.failed.len(),
            wall_s: start.elapsed().as_secs_f64(),
            trial_wall_mean_s: mean,
        };
        if let Err(e) = provenance::append(&out.join("sweeps.jsonl"), &record) {
            eprintln!("[experiments] cannot record the sweep: {e}");
        }
        o
    };
    let rows = sweep::planned_rows(&outcome.store, &planned);
    if !a.no_plots && !rows.is_empty() {
        let plots = out.join("plots");
        let r = match table {
            Table::Table2 => {
                let nominal = std::fs::read_to_string(&reference).map_err(|e| e.to_string()).and_then(|t| experiments::trace::nominal_lateral(&t));
                if let Err(e) = &nominal {
                    eprintln!("[experiments] no nominal curve in the plots: {e}");
                }
                let gait = std::fs::read_to_string(&reference).map_err(|e| e.to_string()).and_then(|t| experiments::plots::reference_masks(&t));
                match &gait {
                    Ok(g) => match experiments::plots::gait_plots(&rows, g, &plots) {
                        Ok(files) => files.iter().for_each(|f| eprintln!("[experiments] wrote {}", f.display())),
                        Err(e) => eprintln!("[experiments] gait diagrams failed: {e}"),
                    },
                    Err(e) => eprintln!("[experiments] no gait diagrams: {e}"),
                }
                experiments::plots::table2_plots(&rows, nominal.as_deref().ok(), &plots)
            }
            Table::Table3 => experiments::plots::table3_plots(&rows, &plots),
        };
        match r {
            Ok(files) => files.iter().for_each(|f| eprintln!("[experiments] wrote {}", f.display())),
            Err(e) => eprintln!("[experiments] plots failed: {e}"),
        }
    }
    println!("{} ({} of {} trials finished; {})", table.name(), rows.len(), planned.len(), out.display());
    println!("{}", sweep::table_text(table, &rows, &a, per_cell));
    if !outcome.failed.is_empty() {
        println!("{} trial(s) without a result (they run again on the next invocation):", outcome.failed.len());
        for (id, e) in &outcome.failed {
            println!("  {id}: {e}");
        }
    }
    if a.json {
        println!("{}", sweep::json_summary(table, &rows, &a, per_cell, planned.len(), &outcome, start.elapsed().as_secs_f64()));
    }
    std::process::exit(if outcome.failed.is_empty() { 0 } else { 1 });
}

fn report_main(r: ReportArgs) {
    let dirs: Vec<experiments::report::SweepDir> = r.from.iter().map(|d| experiments::report::SweepDir::read(d).unwrap_or_else(|e| fail(&e))).collect();
    if let Some(parent) = r.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).unwrap_or_else(|e| fail(&e.to_string()));
    }
    let notes = r.notes.as_ref().map(|p| std::fs::read_to_string(p).unwrap_or_else(|e| fail(&format!("{}: {e}", p.display()))));
    experiments::report::write_report(&dirs, notes.as_deref(), &r.out).unwrap_or_else(|e| fail(&e));
    println!("wrote {}", r.out.display());
}

fn push_times_main(p: PushTimesArgs) {
    let path = reference_path(&p.reference);
    let timing = GaitTiming::load(Path::new(&path)).unwrap_or_else(|e| fail(&e));
    let pushes = paper_push_times(&timing).unwrap_or_else(|e| fail(&e));
    println!("paper push times from {} (robot time = reference time + {GAIT_CLOCK_OFFSET_S} s):", path.display());
    for q in &pushes {
        println!("  {:.3} s  {:<3} swing [{:.3}, {:.3}] s of the reference: {}", q.at_s, FOOT_NAMES[q.foot], q.swing[0], q.swing[1], q.label(&timing));
    }
}
