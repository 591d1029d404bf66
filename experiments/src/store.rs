//! The results store, `<out>/trials.jsonl`: one JSON line per finished trial, appended (and
//! synced) as each trial ends, so an interrupted sweep resumes where it stopped. Sharding splits
//! a sweep by trial index across machines; merging folds their files into one.
//!
//! - A line is written whole with its newline; a sweep killed mid-write leaves a last line
//!   without one. Opening the store drops that line and truncates the file to the last complete
//!   line, so the next append starts on a line of its own (that trial runs again).
//! - A finished trial is reused only if its stored spec equals the wanted one (the id names
//!   every option, and the spec is compared as well).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::trial::{TrialRow, TrialSpec};

/// `trials.jsonl`, loaded.
#[derive(Debug)]
pub struct Store {
    path: PathBuf,
    rows: BTreeMap<String, TrialRow>,
    /// Lines dropped on opening: a truncated last line (0 or 1).
    pub truncated: usize,
    /// Complete lines that did not parse as a trial (kept in the file, ignored).
    pub unreadable: usize,
}

/// Parses the file's text: the complete rows, whether the last line was cut off, and the count
/// of unreadable complete lines. Byte length of the complete part is returned for truncation.
fn parse(text: &str) -> (Vec<TrialRow>, bool, usize, usize) {
    let complete_len = text.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let truncated = complete_len < text.len();
    let mut rows = Vec::new();
    let mut bad = 0;
    for line in text[..complete_len].lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<TrialRow>(line) {
            Ok(mut r) => {
                // The stored launch summary is the source of truth: a row written by an older
                // version of this crate gets the fields it did not read yet.
                if let Ok(fresh) = crate::trial::TrialResult::from_launch_summary(&r.launch) {
                    r.result = fresh;
                }
                rows.push(r)
            }
            Err(_) => bad += 1,
        }
    }
    (rows, truncated, bad, complete_len)
}

impl Store {
    /// Opens (or creates) the store at `path`, repairing a truncated last line.
    pub fn open(path: &Path) -> Result<Self, String> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(format!("{}: {e}", path.display())),
        };
        let (rows, truncated, unreadable, complete_len) = parse(&text);
        if truncated {
            let f = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| format!("{}: {e}", path.display()))?;
            f.set_len(complete_len as u64).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let mut store = Self { path: path.to_path_buf(), rows: BTreeMap::new(), truncated: usize::from(truncated), unreadable };
        for r in rows {
            // A later line for the same id (a rerun) replaces the earlier one.
            store.rows.insert(r.id.clone(), r);
        }
        Ok(store)
    }

    /// The finished row of `spec`, if there is one under exactly these options.
    pub fn finished(&self, spec: &TrialSpec) -> Option<&TrialRow> {
        self.rows.get(&spec.id()).filter(|r| &r.spec == spec)
    }

    /// Every row, by id.
    pub fn rows(&self) -> impl Iterator<Item = &TrialRow> {
        self.rows.values()
    }

    /// Appends a finished trial (one line, synced to disk before returning).
    pub fn append(&mut self, row: TrialRow) -> Result<(), String> {
        let line = serde_json::to_string(&row).map_err(|e| e.to_string())? + "\n";
        let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&self.path).map_err(|e| format!("{}: {e}", self.path.display()))?;
        f.write_all(line.as_bytes()).and_then(|_| f.sync_data()).map_err(|e| format!("{}: {e}", self.path.display()))?;
        self.rows.insert(row.id.clone(), row);
        Ok(())
    }

    /// Merges the rows of other stores' files: rows of new ids are appended; for an id already
    /// here the row here is kept. Returns (added, conflicting): conflicting = same id, different
    /// result (a lock-step trial gives the same result everywhere, so that is worth a warning).
    pub fn merge(&mut self, files: &[PathBuf]) -> Result<(usize, usize), String> {
        let (mut added, mut conflicting) = (0, 0);
        for file in files {
            let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
            let (rows, _, _, _) = parse(&text);
            for r in rows {
                match self.rows.get(&r.id) {
                    Some(mine) if mine.result != r.result => conflicting += 1,
                    Some(_) => {}
                    None => {
                        self.append(r)?;
                        added += 1;
                    }
                }
            }
        }
        Ok((added, conflicting))
    }
}

/// `--shard i/n`: this machine runs the trials whose index k (0-based, in sweep order) has
/// k mod n = i − 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// `i/n` with 1 ≤ i ≤ n.
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad = || format!("--shard i/n with 1 ≤ i ≤ n, not `{s}`");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether the trial at sweep index `k` is this shard's.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }

    /// This shard's trials of a sweep, in order.
    pub fn select<T: Clone>(&self, trials: &[T]) -> Vec<T> {
        trials.iter().enumerate().filter(|(k, _)| self.owns(*k)).map(|(_, t)| t.clone()).collect()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::trial::tests::push;
    use crate::trial::{Controller, TrialResult};

    pub(crate) fn row(spec: &TrialSpec, fell: bool, dev: f64) -> TrialRow {
        TrialRow {
            id: spec.id(),
            spec: spec.clone(),
            result: TrialResult {
                fell,
                max_lateral_dev_m: dev,
                contact_changes_after_push: 10,
                mean_forward_speed_mps: 0.2,
                steady_from_s: Some(5.001),
                body_hit_ground: None,
                first_body_contact_s: None,
                upright_at_end: Some(!fell),
                max_tilt_rad: Some(if fell { 1.0 } else { 0.3 }),
                min_trunk_height_m: Some(0.25),
                outcome: "scenario_end".into(),
                ok: true,
                damping_ticks: Some(1),
            },
            dir: "d".into(),
            wall_s: 100.0,
            launch: serde_json::json!({"outcome": "scenario_end"}),
        }
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("exp_store_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_interrupted_file_resumes_with_its_complete_lines_and_appends_cleanly() {
        let d = tmp("resume");
        let path = d.join("trials.jsonl");
        let (a, b, c) = (push(Controller::ConvexMpc, 1.0, 0.601), push(Controller::ConvexMpc, 1.0, 0.801), push(Controller::ConvexMpc, 1.0, 1.001));
        let mut s = Store::open(&path).unwrap();
        s.append(row(&a, false, 0.1)).unwrap();
        s.append(row(&b, true, 1.1)).unwrap();
        // Killed while writing the third line: half of it is on disk, no newline.
        let third = serde_json::to_string(&row(&c, false, 0.3)).unwrap();
        let mut f = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(&third.as_bytes()[..third.len() / 2]).unwrap();
        drop(f);
        let mut s = Store::open(&path).unwrap();
        assert_eq!((s.truncated, s.unreadable), (1, 0));
        assert!(s.finished(&a).is_some() && s.finished(&b).is_some() && s.finished(&c).is_none(), "only whole lines count");
        assert!(s.finished(&b).unwrap().result.fell);
        // The rerun of the cut trial appends on a line of its own: the file reads back whole.
        s.append(row(&c, false, 0.3)).unwrap();
        let s = Store::open(&path).unwrap();
        assert_eq!((s.truncated, s.unreadable, s.rows().count()), (0, 0, 3));
        assert_eq!(s.finished(&c).unwrap().result.max_lateral_dev_m, 0.3);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn rows_are_read_again_from_their_launch_summary() {
        let d = tmp("refresh");
        let path = d.join("trials.jsonl");
        let spec = push(Controller::InstantQp, 1.0, 0.601);
        let mut r = row(&spec, true, 0.8);
        r.launch = serde_json::json!({"outcome": "scenario_end", "ok": true, "fell": true, "max_lateral_dev_m": 0.8, "mean_forward_speed_mps": 0.2,
            "scenario_success": true, "summaries": {"sim_bridge": {"max_tilt_rad": 3.1, "min_trunk_height_m": -0.2}}});
        // As an older version wrote it: without the fields read since.
        let mut old = serde_json::to_value(&r).unwrap();
        for k in ["upright_at_end", "max_tilt_rad", "min_trunk_height_m"] {
            old["result"].as_object_mut().unwrap().remove(k);
        }
        std::fs::write(&path, format!("{old}\n")).unwrap();
        let s = Store::open(&path).unwrap();
        let got = &s.finished(&spec).unwrap().result;
        assert_eq!((got.upright_at_end, got.max_tilt_rad, got.min_trunk_height_m), (Some(true), Some(3.1), Some(-0.2)));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_trial_under_other_options_is_not_reused() {
        let d = tmp("options");
        let mut s = Store::open(&d.join("trials.jsonl")).unwrap();
        let a = push(Controller::InstantQp, 1.5, 0.601);
        s.append(row(&a, false, 0.1)).unwrap();
        let mut other = a.clone();
        other.options.friction = Some(0.5);
        assert!(s.finished(&a).is_some() && s.finished(&other).is_none());
        // Even a forged row under the same id but another spec is not taken for it.
        let mut forged = row(&other, false, 0.1);
        forged.id = a.id();
        s.append(forged).unwrap();
        assert!(s.finished(&a).is_none());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn shards_partition_the_sweep_and_merge_back_into_the_whole() {
        let trials: Vec<TrialSpec> = (0..7).map(|k| push(Controller::ConvexMpc, 1.0, 0.601 + 0.2 * k as f64)).collect();
        let shards: Vec<Vec<TrialSpec>> = (1..=3).map(|i| Shard::parse(&format!("{i}/3")).unwrap().select(&trials)).collect();
        assert_eq!(shards.iter().map(Vec::len).collect::<Vec<_>>(), [3, 2, 2]);
        let mut all: Vec<String> = shards.iter().flatten().map(TrialSpec::id).collect();
        all.sort();
        let mut want: Vec<String> = trials.iter().map(TrialSpec::id).collect();
        want.sort();
        assert_eq!(all, want, "every trial in exactly one shard");
        assert_eq!(Shard::ALL.select(&trials), trials);
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        // Each shard's file, merged into a fresh store: the whole sweep, once.
        let d = tmp("merge");
        let files: Vec<PathBuf> = shards
            .iter()
            .enumerate()
            .map(|(i, sh)| {
                let p = d.join(format!("shard{i}.jsonl"));
                let mut s = Store::open(&p).unwrap();
                for t in sh {
                    s.append(row(t, false, 0.1)).unwrap();
                }
                p
            })
            .collect();
        let mut merged = Store::open(&d.join("trials.jsonl")).unwrap();
        assert_eq!(merged.merge(&files).unwrap(), (7, 0));
        assert_eq!(merged.merge(&files).unwrap(), (0, 0), "merging again adds nothing");
        assert!(trials.iter().all(|t| merged.finished(t).is_some()));
        // A shard that disagrees on a result is counted, and the first result kept.
        let p = d.join("other.jsonl");
        Store::open(&p).unwrap().append(row(&trials[0], true, 2.0)).unwrap();
        assert_eq!(merged.merge(&[p]).unwrap(), (0, 1));
        assert!(!merged.finished(&trials[0]).unwrap().result.fell);
        assert_eq!(Store::open(&d.join("trials.jsonl")).unwrap().rows().count(), 7);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
