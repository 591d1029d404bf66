//! A sweep: the list of trials a table needs (in a fixed order, which sharding splits), one
//! build up front, the trials that are not finished yet run `--jobs` at a time with a progress
//! bar, each result appended to the store as it ends, then the table, the plots and `--json`.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::cli::{parse_push_times, PushTimesChoice, SweepArgs};
use crate::push_times::{paper_push_times, GaitTiming};
use crate::store::Store;
use crate::tables::{format_table2, format_table3, table2_cells, table3_cells, BlockClass};
use crate::trial::{run_trial, Controller, Paths, Table, TrialOptions, TrialRow, TrialSpec};

/// The checkout this binary was built from.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."))
}

/// The directory of this executable (`target/release` under `cargo run --release`): `launch`
/// and `record` are taken from there, in the same profile.
pub fn own_dir() -> PathBuf {
    std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf)).unwrap_or_else(|| PathBuf::from("."))
}

/// The options shared by a sweep's trials.
pub fn trial_options(table: Table, a: &SweepArgs) -> TrialOptions {
    TrialOptions {
        clock: a.clock.clone(),
        friction: a.friction,
        mass_scale: a.mass_scale,
        delay_ms: a.delay_ms,
        duration_s: a.duration,
        joint_perturbation_rad: a.joint_perturbation.unwrap_or(match table {
            Table::Table2 => 0.0,
            Table::Table3 => 0.02,
        }),
        sets: a.sets.clone(),
    }
}

/// Trials per cell.
pub fn trials_per_cell(table: Table, a: &SweepArgs) -> usize {
    a.trials.unwrap_or(match table {
        Table::Table2 => 1,
        Table::Table3 => 5,
    })
}

/// The push times of a Table II sweep.
pub fn push_times(a: &SweepArgs, reference: &Path) -> Result<Vec<f64>, String> {
    match parse_push_times(&a.push_times)? {
        PushTimesChoice::Given(t) => Ok(t),
        PushTimesChoice::Paper => Ok(paper_push_times(&GaitTiming::load(reference)?)?.iter().map(|p| p.at_s).collect()),
    }
}

/// Every trial of the sweep, in order: push speed, controller, push time, seed (Table II);
/// controller, seed (Table III).
pub fn plan(table: Table, a: &SweepArgs, times: &[f64]) -> Vec<TrialSpec> {
    let options = trial_options(table, a);
    let seeds: Vec<u64> = (0..trials_per_cell(table, a) as u64).map(|k| a.seed + k).collect();
    let mut out = Vec::new();
    let base = |controller: Controller, seed: u64| TrialSpec {
        table,
        controller,
        push_mps: None,
        push_at_s: None,
        block_at_s: None,
        block_ms: None,
        seed,
        options: options.clone(),
    };
    match table {
        Table::Table2 => {
            for &v in &a.pushes {
                for &c in &a.controllers {
                    for &t in times {
                        for &s in &seeds {
                            out.push(TrialSpec { push_mps: Some(v), push_at_s: Some(t), ..base(c, s) });
                        }
                    }
                }
            }
        }
        Table::Table3 => {
            for &c in &a.controllers {
                for &s in &seeds {
                    out.push(TrialSpec { block_at_s: Some(a.block_at), block_ms: Some(a.block_ms), ..base(c, s) });
                }
            }
        }
    }
    out
}

/// Refuses controllers whose stack file does not exist (HiLQR MPC's walking stack is being
/// written), naming the file.
pub fn check_stacks(root: &Path, controllers: &[Controller]) -> Result<(), String> {
    let missing: Vec<String> = controllers
        .iter()
        .filter(|c| !root.join(c.stack()).is_file())
        .map(|c| format!("controller `{}`: its stack {} does not exist yet", c.name(), c.stack()))
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        let others: Vec<&str> = controllers.iter().filter(|c| root.join(c.stack()).is_file()).map(|c| c.name()).collect();
        Err(format!(
            "{}; refusing to run it{}",
            missing.join("; "),
            if others.is_empty() { String::new() } else { format!(" (run the others with --controllers {})", others.join(",")) }
        ))
    }
}

/// The packages whose binaries the stacks (processes and post steps) and the sweep need.
pub fn packages(root: &Path, controllers: &[Controller]) -> Result<Vec<String>, String> {
    let mut pkgs = vec!["launch".to_string(), "record".to_string()];
    for c in controllers {
        let path = root.join(c.stack());
        let doc: toml::Table =
            toml::from_str(&std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?).map_err(|e| format!("{}: {e}", path.display()))?;
        for key in ["process", "post"] {
            for p in doc.get(key).and_then(|v| v.as_array()).into_iter().flatten() {
                if let Some(name) = p.get("package").and_then(|v| v.as_str()) {
                    pkgs.push(name.to_string());
                }
            }
        }
    }
    pkgs.sort();
    pkgs.dedup();
    Ok(pkgs)
}

/// One `cargo build --bins` of `packages` in this executable's profile, before any trial.
pub fn build(root: &Path, packages: &[String]) -> Result<(), String> {
    let release = own_dir().file_name().is_some_and(|n| n == "release");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = std::process::Command::new(cargo);
    cmd.current_dir(root).arg("build").arg("--bins");
    if release {
        cmd.arg("--release");
    }
    for p in packages {
        cmd.arg("-p").arg(p);
    }
    eprintln!("[experiments] building once ({} profile): {}", if release { "release" } else { "dev" }, packages.join(", "));
    let status = cmd.stdout(std::process::Stdio::null()).status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("cargo build failed ({status})"))
    }
}

/// What a sweep invocation did.
pub struct SweepOutcome {
    /// The store after the sweep.
    pub store: Store,
    /// Trials run now.
    pub ran: usize,
    /// Trials skipped as finished.
    pub skipped: usize,
    /// (id, error) of trials without a result.
    pub failed: Vec<(String, String)>,
    /// Wall times of the trials run now, s.
    pub trial_walls: Vec<f64>,
}

/// A line above the bar (or on stderr when there is no bar: stderr is not a terminal, and
/// indicatif's `println` then prints nothing).
fn say(pb: &ProgressBar, msg: String) {
    if pb.is_hidden() {
        eprintln!("{msg}");
    } else {
        pb.println(msg);
    }
}

fn trial_line(r: &TrialRow) -> String {
    let s = &r.spec;
    let what = match (s.push_mps, s.push_at_s, s.block_at_s) {
        (Some(v), Some(t), _) => format!("push {} m/s at {t} s", crate::tables::speed(v)),
        (_, _, Some(b)) => format!("block {} ms at {b} s", s.block_ms.unwrap_or_default()),
        _ => String::new(),
    };
    let contact = match r.result.body_hit_ground {
        Some(b) => format!("body hit ground {b}"),
        None => "body contact not reported".into(),
    };
    format!(
        "{:<10} {what:<24} seed {:<3} fell {:<5} max dev {:.3} m  contact changes {:<3} fwd {:.3} m/s  {contact}  ({:.0} s)",
        s.controller.name(),
        s.seed,
        r.result.fell,
        r.result.max_lateral_dev_m,
        r.result.contact_changes_after_push,
        r.result.mean_forward_speed_mps,
        r.wall_s
    )
}

/// Runs the trials of `planned` that `store` has not finished, `jobs` at a time.
pub fn run(planned: &[TrialSpec], mut store: Store, paths: &Paths, out: &Path, jobs: usize) -> SweepOutcome {
    let todo: VecDeque<TrialSpec> = planned.iter().filter(|s| store.finished(s).is_none()).cloned().collect();
    let skipped = planned.len() - todo.len();
    let pb = ProgressBar::with_draw_target(Some(planned.len() as u64), ProgressDrawTarget::stderr());
    pb.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} trials, {elapsed} elapsed, ETA {eta} {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_position(skipped as u64);
    if skipped > 0 {
        say(&pb, format!("[experiments] {skipped} of {} trials already finished in {}: skipped", planned.len(), out.display()));
    }
    let n = todo.len();
    let queue = Arc::new(Mutex::new(todo));
    let (tx, rx) = mpsc::channel::<(TrialSpec, Result<TrialRow, String>)>();
    let workers: Vec<_> = (0..jobs.max(1).min(n.max(1)))
        .map(|_| {
            let (queue, tx, paths, out) = (queue.clone(), tx.clone(), paths.clone(), out.to_path_buf());
            std::thread::spawn(move || loop {
                if crate::interrupt::requested() {
                    break;
                }
                let Some(spec) = queue.lock().ok().and_then(|mut q| q.pop_front()) else { break };
                let dir = out.join("trials").join(spec.dir_name());
                let r = run_trial(&spec, &paths, &dir);
                if tx.send((spec, r)).is_err() {
                    break;
                }
            })
        })
        .collect();
    drop(tx);
    let (mut failed, mut walls) = (Vec::new(), Vec::new());
    // Ends when every worker has stopped (all trials done, or a stop asked for).
    for (spec, r) in rx.iter() {
        match r {
            Ok(row) => {
                say(&pb, trial_line(&row));
                walls.push(row.wall_s);
                if let Err(e) = store.append(row) {
                    say(&pb, format!("[experiments] cannot store {}: {e}", spec.id()));
                    failed.push((spec.id(), e));
                }
            }
            Err(e) => {
                say(&pb, format!("[experiments] {}: no result: {e}", spec.id()));
                failed.push((spec.id(), e));
            }
        }
        pb.inc(1);
    }
    for w in workers {
        let _ = w.join();
    }
    pb.finish_and_clear();
    SweepOutcome { store, ran: walls.len(), skipped, failed, trial_walls: walls }
}

/// The rows of `planned` the store has, in plan order.
pub fn planned_rows<'a>(store: &'a Store, planned: &[TrialSpec]) -> Vec<&'a TrialRow> {
    planned.iter().filter_map(|s| store.finished(s)).collect()
}

/// The readable table of a sweep.
pub fn table_text(table: Table, rows: &[&TrialRow], a: &SweepArgs, per_cell: usize) -> String {
    match table {
        Table::Table2 => format_table2(&table2_cells(rows, &a.controllers, &a.pushes, per_cell)),
        Table::Table3 => format_table3(&table3_cells(rows, &a.controllers, per_cell)),
    }
}

/// The `--json` object of a sweep.
pub fn json_summary(
    table: Table,
    rows: &[&TrialRow],
    a: &SweepArgs,
    per_cell: usize,
    planned: usize,
    outcome: &SweepOutcome,
    wall_s: f64,
) -> serde_json::Value {
    let cells = match table {
        Table::Table2 => serde_json::to_value(table2_cells(rows, &a.controllers, &a.pushes, per_cell)),
        Table::Table3 => serde_json::to_value(table3_cells(rows, &a.controllers, per_cell)),
    }
    .unwrap_or_default();
    let trials: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let mut v = serde_json::json!({
                "id": r.id, "controller": r.spec.controller, "push_mps": r.spec.push_mps, "push_at_s": r.spec.push_at_s,
                "block_at_s": r.spec.block_at_s, "block_ms": r.spec.block_ms, "seed": r.spec.seed,
                "fell": r.result.fell, "max_lateral_dev_m": r.result.max_lateral_dev_m,
                "contact_changes_after_push": r.result.contact_changes_after_push, "mean_forward_speed_mps": r.result.mean_forward_speed_mps,
                "body_hit_ground": r.result.body_hit_ground, "first_body_contact_s": r.result.first_body_contact_s,
                "wall_s": r.wall_s, "dir": r.dir,
            });
            if table == Table::Table3 {
                v["class"] = serde_json::to_value(BlockClass::of(&r.result)).unwrap_or_default();
            }
            v
        })
        .collect();
    let mean_wall = (!outcome.trial_walls.is_empty()).then(|| outcome.trial_walls.iter().sum::<f64>() / outcome.trial_walls.len() as f64);
    serde_json::json!({
        "table": table.name(), "options": trial_options(table, a), "trials_per_cell": per_cell,
        "planned": planned, "finished": rows.len(), "ran": outcome.ran, "skipped": outcome.skipped,
        "failed": outcome.failed.iter().map(|(id, e)| serde_json::json!({"id": id, "error": e})).collect::<Vec<_>>(),
        "wall_s": wall_s, "trial_wall_mean_s": mean_wall, "cells": cells, "trials": trials,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Cmd};
    use clap::Parser;

    fn args(argv: &[&str]) -> SweepArgs {
        let argv: Vec<&str> = ["experiments"].iter().chain(argv).copied().collect();
        match Cli::parse_from(argv).cmd {
            Cmd::Table2(a) | Cmd::Table3(a) => a,
            _ => unreachable!(),
        }
    }

    #[test]
    fn the_default_sweeps_are_the_papers_and_shards_split_them() {
        let a = args(&["table2", "--controllers", "convex_mpc,instant_qp"]);
        let reference = workspace_root().join("gait_reference/refs/trot_0p2.json");
        let times = push_times(&a, &reference).unwrap();
        assert_eq!(times.len(), 8);
        let p = plan(Table::Table2, &a, &times);
        assert_eq!(p.len(), 2 * 2 * 8, "2 controllers × 2 speeds × 8 times, one trial each");
        // Speed-major, then controller, then time: a partial sweep has whole speeds, both controllers.
        let key = |s: &TrialSpec| (s.push_mps, s.controller, s.push_at_s);
        assert_eq!(key(&p[0]), (Some(1.0), Controller::ConvexMpc, Some(0.601)));
        assert_eq!(key(&p[8]), (Some(1.0), Controller::InstantQp, Some(0.601)));
        assert_eq!(key(&p[16]), (Some(1.5), Controller::ConvexMpc, Some(0.601)));
        assert!(p.iter().all(|s| s.seed == 4 && s.options.joint_perturbation_rad == 0.0));
        let a3 = args(&["table3", "--controllers", "instant_qp"]);
        let p3 = plan(Table::Table3, &a3, &[]);
        assert_eq!(p3.iter().map(|s| s.seed).collect::<Vec<_>>(), [4, 5, 6, 7, 8]);
        assert!(p3.iter().all(|s| s.block_at_s == Some(1.0) && s.block_ms == Some(150.0) && s.options.joint_perturbation_rad == 0.02));
        // The plan is the same whatever the shard; the shard takes its share of it.
        let s = args(&["table2", "--controllers", "convex_mpc,instant_qp", "--shard", "2/2"]);
        assert_eq!(plan(Table::Table2, &s, &times), p);
        assert_eq!(s.shard.select(&p).len(), 16);
    }

    #[test]
    fn a_missing_stack_is_named_and_the_others_are_offered() {
        let dir = std::env::temp_dir().join(format!("exp_stacks_{}", std::process::id()));
        std::fs::create_dir_all(dir.join("launch/stacks")).unwrap();
        std::fs::write(dir.join("launch/stacks/convex_walk.toml"), "").unwrap();
        let e = check_stacks(&dir, &[Controller::Hilqr, Controller::ConvexMpc]).unwrap_err();
        assert!(e.contains("launch/stacks/hilqr_walk.toml does not exist") && e.contains("--controllers convex_mpc"), "{e}");
        assert!(check_stacks(&dir, &[Controller::ConvexMpc]).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
        let pkgs = packages(&workspace_root(), &[Controller::ConvexMpc, Controller::InstantQp]).unwrap();
        assert_eq!(pkgs, ["baselines", "estimator", "launch", "record", "sim_bridge", "tracker"]);
    }
}
