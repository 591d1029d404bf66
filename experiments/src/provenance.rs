//! Where a sweep's numbers come from: the command, the git commit, the date, the machine. One
//! line per invocation in `<out>/sweeps.jsonl`, read back by `experiments report`.

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// One invocation of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    /// `table2` / `table3`.
    pub table: String,
    /// The command line.
    pub command: String,
    /// `git describe --always --dirty` of the checkout.
    pub commit: String,
    /// UTC date and time of the start, `YYYY-MM-DD HH:MM:SS`.
    pub started_utc: String,
    /// CPU model, cores, load average at the start.
    pub machine: String,
    /// `lock-step` / `real-time`.
    pub clock: String,
    /// Trials run at once.
    pub jobs: usize,
    /// Trials this invocation ran, and skipped as already finished.
    pub trials_run: usize,
    /// See `trials_run`.
    pub trials_skipped: usize,
    /// Trials that produced no result (retried on the next resume).
    pub trials_failed: usize,
    /// Wall time of the invocation, s.
    pub wall_s: f64,
    /// Mean wall time of one trial it ran, s.
    pub trial_wall_mean_s: Option<f64>,
}

/// `git describe --always --dirty` in `root`, or "unknown".
pub fn git_commit(root: &Path) -> String {
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=10"])
        .current_dir(root)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// A line about the machine: CPU model, core count, load average.
pub fn machine_note() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| t.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split_once(':')).map(|(_, m)| m.trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0);
    let load = std::fs::read_to_string("/proc/loadavg").ok().map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" ")).unwrap_or_default();
    format!("{cpu}, {cores} cores, load average {load} at the start")
}

/// Days since 1970-01-01 → (year, month, day), proleptic Gregorian (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// UTC `YYYY-MM-DD HH:MM:SS` of a Unix time.
pub fn utc(unix_s: u64) -> String {
    let (y, m, d) = civil_from_days((unix_s / 86_400) as i64);
    let s = unix_s % 86_400;
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// Now, UTC.
pub fn now_utc() -> String {
    utc(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0))
}

/// Appends one record to `path`.
pub fn append(path: &Path, r: &SweepRecord) -> Result<(), String> {
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    writeln!(f, "{}", serde_json::to_string(r).map_err(|e| e.to_string())?).map_err(|e| e.to_string())
}

/// Reads every complete record of `path` (none if it does not exist).
pub fn read(path: &Path) -> Vec<SweepRecord> {
    std::fs::read_to_string(path).map(|t| t.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()).unwrap_or_default()
}

/// Appends to `into` the records of the `sweeps.jsonl` beside each of `trial_files` that `into`
/// does not have yet (a merged sweep keeps where its shards came from). Returns how many.
pub fn merge_beside(trial_files: &[std::path::PathBuf], into: &Path) -> Result<usize, String> {
    let mut have = read(into);
    let mut added = 0;
    for f in trial_files {
        let Some(dir) = f.parent() else { continue };
        for r in read(&dir.join("sweeps.jsonl")) {
            if !have.contains(&r) {
                append(into, &r)?;
                have.push(r);
                added += 1;
            }
        }
    }
    Ok(added)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_utc_calendar_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00");
        assert_eq!(utc(1_798_243_199), "2026-12-25 23:59:59");
    }

    #[test]
    fn merging_keeps_each_shards_sweep_record_once() {
        let d = std::env::temp_dir().join(format!("exp_prov_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        for s in ["a", "b", "m"] {
            std::fs::create_dir_all(d.join(s)).unwrap();
        }
        let rec = |cmd: &str| SweepRecord {
            table: "table2".into(),
            command: cmd.into(),
            commit: "c".into(),
            started_utc: "t".into(),
            machine: "m".into(),
            clock: "lock-step".into(),
            jobs: 2,
            trials_run: 16,
            trials_skipped: 0,
            trials_failed: 0,
            wall_s: 1.0,
            trial_wall_mean_s: None,
        };
        append(&d.join("a/sweeps.jsonl"), &rec("--shard 1/2")).unwrap();
        append(&d.join("b/sweeps.jsonl"), &rec("--shard 2/2")).unwrap();
        let files = [d.join("a/trials.jsonl"), d.join("b/trials.jsonl")];
        assert_eq!(merge_beside(&files, &d.join("m/sweeps.jsonl")).unwrap(), 2);
        assert_eq!(merge_beside(&files, &d.join("m/sweeps.jsonl")).unwrap(), 0);
        assert_eq!(read(&d.join("m/sweeps.jsonl")).iter().map(|r| r.command.as_str()).collect::<Vec<_>>(), ["--shard 1/2", "--shard 2/2"]);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
