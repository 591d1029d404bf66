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
    /// Its anonymous part, kB (`RssAnon`: heap and stacks, where a leak shows).
    pub rss_anon_kb: u64,
    /// Its shared-memory part, kB (`RssShmem`: iceoryx2's segments, which grow as a process
    /// touches more of their chunks, up to the segments' size).
    pub rss_shmem_kb: u64,
    /// Open file descriptors.
    pub fds: u64,
}

/// `VmRSS` (with its anonymous and shared-memory parts) and the fd count of `pid` (None once it
/// is gone).
pub fn sample_pid(pid: u32) -> Option<ProcSample> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| status.lines().find_map(|l| l.strip_prefix(name)).and_then(|v| v.split_whitespace().next()).and_then(|v| v.parse().ok());
    let rss_kb = field("VmRSS:")?;
    let fds = std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as u64;
    Some(ProcSample { rss_kb, rss_anon_kb: field("RssAnon:").unwrap_or(0), rss_shmem_kb: field("RssShmem:").unwrap_or(0), fds })
}

/// The samples of one process over a soak.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// `VmRSS`, kB.
    pub rss: Vec<f64>,
    /// `RssAnon`, kB.
    pub anon: Vec<f64>,
    /// `RssShmem`, kB.
    pub shmem: Vec<f64>,
    /// Open file descriptors.
    pub fds: Vec<f64>,
}

impl Series {
    /// Adds the sample taken at `t` s.
    pub fn push(&mut self, t: f64, s: &ProcSample) {
        self.t.push(t);
        self.rss.push(s.rss_kb as f64);
        self.anon.push(s.rss_anon_kb as f64);
        self.shmem.push(s.rss_shmem_kb as f64);
        self.fds.push(s.fds as f64);
    }

    /// The JSON summary: first and last values, growth after the warm-up and slope per hour of
    /// each series, and `lost` samples.
    pub fn summary(&self, warmup_fraction: f64, lost: u64) -> serde_json::Value {
        let g = |y: &[f64]| growth(&self.t, y, warmup_fraction);
        let ((rss, rss_h), (anon, anon_h), (shmem, shmem_h), (fds, fds_h)) = (g(&self.rss), g(&self.anon), g(&self.shmem), g(&self.fds));
        serde_json::json!({
            "samples": self.t.len(),
            "rss_kb_first": self.rss.first(), "rss_kb_last": self.rss.last(), "rss_growth_kb": rss, "rss_slope_kb_per_h": rss_h,
            "rss_anon_growth_kb": anon, "rss_anon_slope_kb_per_h": anon_h, "rss_shmem_growth_kb": shmem, "rss_shmem_slope_kb_per_h": shmem_h,
            "fds_first": self.fds.first(), "fds_last": self.fds.last(), "fds_growth": fds, "fds_slope_per_h": fds_h,
            "lost_samples": lost,
        })
    }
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
        assert!(s.rss_anon_kb > 0 && s.rss_anon_kb + s.rss_shmem_kb <= s.rss_kb, "{s:?}");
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
