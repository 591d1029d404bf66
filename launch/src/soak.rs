//! `launch soak --minutes M`: run a stack in real time and sample every process's resident memory,
//! open file descriptors, the prefix's iceoryx2 shared-memory segments and the samples each
//! process reports lost (`LoopStats.dropped_inputs`); report the growth, and what the stack leaves
//! in `/dev/shm` after it stopped.

use std::path::Path;

/// One sample of one process.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct ProcSample {
    /// Resident set, kB (`VmRSS`).
    pub rss_kb: u64,
    /// Open file descriptors.
    pub fds: u64,
}

/// `VmRSS` and the fd count of `pid` (None once it is gone).
pub fn sample_pid(pid: u32) -> Option<ProcSample> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let rss_kb = status.lines().find_map(|l| l.strip_prefix("VmRSS:")).and_then(|v| v.split_whitespace().next()).and_then(|v| v.parse().ok())?;
    let fds = std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as u64;
    Some(ProcSample { rss_kb, fds })
}

/// iceoryx2 files of `prefix` in `/dev/shm` (its file prefix is `<prefix>_`); with
/// `include_global`, also the per-prefix `…global_mgmt` file iceoryx2 never removes.
pub fn shm_segments(dir: &Path, prefix: &str, include_global: bool) -> Vec<String> {
    let p = format!("{prefix}_");
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.starts_with(&p) && (include_global || !n.ends_with("global_mgmt"))).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Least-squares slope of `y` over `t` (per unit of `t`); 0 for fewer than two points.
pub fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len().min(y.len());
    if n < 2 {
        return 0.0;
    }
    let (mt, my) = (t[..n].iter().sum::<f64>() / n as f64, y[..n].iter().sum::<f64>() / n as f64);
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..n {
        num += (t[i] - mt) * (y[i] - my);
        den += (t[i] - mt) * (t[i] - mt);
    }
    if den == 0.0 {
        0.0
    } else {
        num / den
    }
}

/// Growth of one series after the warm-up: (last − first of the measured part, slope per hour).
pub fn growth(t_s: &[f64], y: &[f64], warmup_fraction: f64) -> (f64, f64) {
    let start = ((t_s.len() as f64) * warmup_fraction).floor() as usize;
    let (t, y) = (&t_s[start.min(t_s.len())..], &y[start.min(y.len())..]);
    if t.is_empty() {
        return (0.0, 0.0);
    }
    (y[y.len() - 1] - y[0], slope(t, y) * 3600.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_and_growth_after_the_warm_up() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let y: Vec<f64> = t.iter().map(|x| 2.0 * x + 1.0).collect();
        assert!((slope(&t, &y) - 2.0).abs() < 1e-12);
        let flat: Vec<f64> = t.iter().map(|&x| if x < 2.0 { 100.0 * x } else { 200.0 }).collect();
        assert_eq!(growth(&t, &flat, 0.2), (0.0, 0.0));
    }

    #[test]
    fn own_process_is_sampled_and_segments_are_filtered_by_prefix() {
        let s = sample_pid(std::process::id()).unwrap();
        assert!(s.rss_kb > 0 && s.fds >= 3);
        let dir = std::env::temp_dir().join(format!("hqt_shm_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for n in ["hqt_a_x.data", "hqt_a_node.0_10_0.global_mgmt", "hqt_ab_y.data", "other"] {
            std::fs::write(dir.join(n), b"").unwrap();
        }
        assert_eq!(shm_segments(&dir, "hqt_a", false), ["hqt_a_x.data"]);
        assert_eq!(shm_segments(&dir, "hqt_a", true).len(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
