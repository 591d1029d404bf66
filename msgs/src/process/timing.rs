//! Loop timing: an absolute-deadline periodic timer and a jitter window for `LoopStats`.

use crate::header::monotonic_ns;
use crate::topics::LoopStats;

/// Sleep until `CLOCK_MONOTONIC` reaches `deadline_ns` (absolute, `clock_nanosleep(TIMER_ABSTIME)`),
/// the one absolute-deadline sleep of the stack. A signal (EINTR) does not end the sleep early:
/// the same absolute deadline is slept again, so a wake-up is never earlier than the deadline.
/// Returns at once for a deadline in the past.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec { tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t, tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long };
    loop {
        // SAFETY: absolute sleep on CLOCK_MONOTONIC with a valid timespec (tv_nsec < 1e9); the
        // remainder pointer may be null for TIMER_ABSTIME. The result is an error number, not errno.
        let rc = unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Sleeps to absolute deadlines (`clock_nanosleep(TIMER_ABSTIME)`), so the period does not drift
/// with the loop's own run time, and measures how late each wake-up is.
#[derive(Debug)]
pub struct PeriodicTimer {
    period_ns: u64,
    next_ns: u64,
}

impl PeriodicTimer {
    /// A timer with the given period; the first deadline is one period from now.
    pub fn new(period_ns: u64) -> Self {
        Self { period_ns, next_ns: monotonic_ns() + period_ns }
    }

    /// Period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Sleep until the next deadline; returns the wake-up lateness in ns. If a deadline was
    /// missed by more than a period, the schedule restarts from now (no burst of catch-up ticks)
    /// and the return value says how late it was.
    pub fn wait(&mut self) -> u64 {
        let deadline = self.next_ns;
        sleep_until_ns(deadline);
        let now = monotonic_ns();
        let late = now.saturating_sub(deadline);
        self.next_ns = if late > self.period_ns { now + self.period_ns } else { deadline + self.period_ns };
        late
    }
}

/// Collects per-iteration jitter samples (µs) over a window and summarises them into `LoopStats`.
/// The buffer is allocated once; `record` never allocates.
#[derive(Debug)]
pub struct JitterWindow {
    samples_us: Vec<f64>,
    scratch: Vec<f64>,
    capacity: usize,
    deadline_us: f64,
    misses: u64,
    iterations: u64,
}

/// An empty Vec with room for `capacity` values whose memory has been written once, so that
/// its pages are resident: pushing into it later neither page-faults nor grows the RSS. For
/// buffers a realtime loop fills (a fresh allocation is only mapped until written).
///
/// Each page gets one volatile write: a plain `resize` with zeros may be turned into a zeroing
/// allocation (calloc), which leaves fresh pages untouched (seen in a release build of the
/// bridge: its 512 kB latency buffer still faulted in from the loop).
pub fn resident_with_capacity<T: Copy + Default>(capacity: usize) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(capacity);
    let per_page = (4096 / std::mem::size_of::<T>().max(1)).max(1);
    let spare = v.spare_capacity_mut();
    let last = spare.len().checked_sub(1);
    for i in (0..spare.len()).step_by(per_page).chain(last) {
        // SAFETY: `i` indexes the allocation's spare capacity, so the pointer is valid and aligned
        // for a `T`; the element stays outside the Vec's length (uninitialised to it).
        unsafe { std::ptr::write_volatile(spare[i].as_mut_ptr(), T::default()) };
    }
    v
}

impl JitterWindow {
    /// A window of up to `capacity` samples; a sample above `deadline_us` counts as a miss.
    ///
    /// Both buffers are written once here, so that their pages are resident before the control
    /// loop starts: a fresh allocation is only mapped, and filling it later would page-fault in
    /// the loop and grow the process's RSS until the window is full (1 << 17 samples fill in
    /// 131 s at 1 kHz, which a soak reads as a leak).
    pub fn new(capacity: usize, deadline_us: f64) -> Self {
        Self { samples_us: resident_with_capacity(capacity), scratch: resident_with_capacity(capacity), capacity, deadline_us, misses: 0, iterations: 0 }
    }

    /// Record one iteration's jitter (or wake-to-done time), µs.
    pub fn record(&mut self, jitter_us: f64) {
        self.iterations += 1;
        if jitter_us > self.deadline_us {
            self.misses += 1;
        }
        if self.samples_us.len() < self.capacity {
            self.samples_us.push(jitter_us);
        } else {
            // Keep a uniform subsample once full: overwrite round-robin.
            let i = (self.iterations as usize) % self.capacity;
            self.samples_us[i] = jitter_us;
        }
    }

    /// Iterations recorded in this window.
    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    /// (p50, p99, max) of the window, µs.
    pub fn percentiles(&mut self) -> (f64, f64, f64) {
        if self.samples_us.is_empty() {
            return (0.0, 0.0, 0.0);
        }
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.samples_us);
        robot::stats::sort(&mut self.scratch);
        let at = |p: f64| robot::stats::percentile_sorted(&self.scratch, p).unwrap_or(0.0);
        (at(0.5), at(0.99), at(1.0))
    }

    /// Write this window's summary into `stats` and start a new window.
    pub fn flush_into(&mut self, stats: &mut LoopStats) {
        let (p50, p99, max) = self.percentiles();
        stats.iterations = self.iterations;
        stats.jitter_p50_us = p50;
        stats.jitter_p99_us = p99;
        stats.jitter_max_us = max;
        stats.deadline_misses = self.misses;
        self.samples_us.clear();
        self.misses = 0;
        self.iterations = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_window_reports_percentiles_and_misses() {
        let mut w = JitterWindow::new(1000, 100.0);
        for i in 0..100 {
            w.record(i as f64);
        }
        w.record(500.0);
        let mut s = LoopStats::default();
        w.flush_into(&mut s);
        assert_eq!(s.iterations, 101);
        assert_eq!(s.deadline_misses, 1);
        assert_eq!(s.jitter_max_us, 500.0);
        assert!((s.jitter_p50_us - 50.0).abs() <= 1.0);
        assert_eq!(w.iterations(), 0);
    }

    /// Pages of `v`'s allocation that are resident (mincore), and all of them.
    fn resident_pages(v: &Vec<f64>) -> (usize, usize) {
        let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) } as usize;
        let start = v.as_ptr() as usize / page * page;
        let end = (v.as_ptr() as usize + v.capacity() * 8).div_ceil(page) * page;
        let pages = (end - start) / page;
        let mut vec = vec![0u8; pages];
        // SAFETY: [start, end) covers one live allocation (page-aligned outward, within its
        // mapping for an mmap-backed block), and `vec` has one byte per page.
        let rc = unsafe { libc::mincore(start as *mut libc::c_void, end - start, vec.as_mut_ptr()) };
        assert_eq!(rc, 0, "mincore");
        (vec.iter().filter(|&&b| b & 1 == 1).count(), pages)
    }

    #[test]
    fn a_new_window_is_resident_before_the_loop_fills_it() {
        // 1 << 17 samples = 1 MiB per buffer, mmap-backed: only mapped until written.
        let w = JitterWindow::new(1 << 17, 100.0);
        for v in [&w.samples_us, &w.scratch] {
            let (resident, pages) = resident_pages(v);
            assert_eq!(resident, pages, "{resident} of {pages} pages resident");
        }
    }

    #[test]
    fn periodic_timer_keeps_an_absolute_schedule() {
        // N periods of P with W of work in each: absolute deadlines absorb the work, so the loop
        // takes N·P (plus the lateness of its last wake-up); a relative sleep of P after the work
        // drifts by W per period and takes at least N·(P + W) — the bound below, which leaves a
        // 30 ms allowance for a stalled machine.
        const P: u64 = 2_000_000;
        const W: u64 = 1_500_000;
        const N: u64 = 20;
        let mut t = PeriodicTimer::new(P);
        let start = monotonic_ns();
        for _ in 0..N {
            let work_end = monotonic_ns() + W;
            while monotonic_ns() < work_end {
                std::hint::spin_loop();
            }
            t.wait();
        }
        let elapsed = monotonic_ns() - start;
        assert!(elapsed >= N * P, "{N} periods of {P} ns took only {elapsed} ns: woke before a deadline");
        assert!(elapsed < N * (P + W), "{N} periods took {elapsed} ns, as long as a drifting sleep (≥ {} ns)", N * (P + W));
    }
}
