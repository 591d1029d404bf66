//! Realtime set-up: core pinning, SCHED_FIFO, mlockall. Each refusal is a warning, not a crash:
//! the stack must still run (slower) on a developer's laptop or in CI.

use tracing::{info, warn};

/// What to ask of the OS for the control thread.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RealtimeSettings {
    /// Pin the calling thread to this core.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority (1-99).
    pub fifo_priority: Option<i32>,
    /// Lock current and future memory.
    pub mlockall: bool,
    /// The loop will spin-poll (checked against FIFO and core isolation).
    pub spin_poll: bool,
}

/// Apply `s` to the calling thread; returns how many requests were refused.
pub fn apply_realtime(s: &RealtimeSettings) -> usize {
    let mut refused = 0;
    if let Some(cpu) = s.cpu {
        let ok = core_affinity::get_core_ids()
            .and_then(|ids| ids.into_iter().find(|c| c.id == cpu))
            .map(core_affinity::set_for_current)
            .unwrap_or(false);
        if ok {
            info!(cpu, "pinned to core");
        } else {
            warn!(cpu, "could not pin to core; running unpinned");
            refused += 1;
        }
    }
    if let Some(prio) = s.fifo_priority {
        // SAFETY: sched_setscheduler with a valid param struct on the calling thread (pid 0).
        let rc = unsafe {
            let param = libc::sched_param { sched_priority: prio };
            libc::sched_setscheduler(0, libc::SCHED_FIFO, &param)
        };
        if rc == 0 {
            info!(prio, "SCHED_FIFO set");
        } else {
            warn!(prio, error = %std::io::Error::last_os_error(), "SCHED_FIFO refused (needs CAP_SYS_NICE); running at normal priority");
            refused += 1;
        }
    }
    if s.mlockall {
        // SAFETY: plain syscall with constant flags.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            info!("memory locked");
        } else {
            warn!(error = %std::io::Error::last_os_error(), "mlockall refused (needs CAP_IPC_LOCK); page faults possible");
            refused += 1;
        }
    }
    if s.spin_poll && s.fifo_priority.is_some() && !core_is_isolated(s.cpu) {
        warn!(
            cpu = ?s.cpu,
            "SPIN-POLLING AT SCHED_FIFO ON A CORE THAT IS NOT ISOLATED: expect RT throttling stalls of \
             milliseconds and starved neighbours; isolate the core (isolcpus=) or drop --fifo-priority"
        );
    }
    refused
}

/// Whether `cpu` is listed in /sys/devices/system/cpu/isolated.
fn core_is_isolated(cpu: Option<usize>) -> bool {
    let Some(cpu) = cpu else { return false };
    let Ok(text) = std::fs::read_to_string("/sys/devices/system/cpu/isolated") else { return false };
    parse_cpu_list(text.trim()).contains(&cpu)
}

fn parse_cpu_list(s: &str) -> Vec<usize> {
    let mut out = Vec::new();
    for part in s.split(',').filter(|p| !p.is_empty()) {
        match part.split_once('-') {
            Some((a, b)) => {
                if let (Ok(a), Ok(b)) = (a.parse::<usize>(), b.parse::<usize>()) {
                    out.extend(a..=b);
                }
            }
            None => out.extend(part.parse::<usize>().ok()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_lists_parse_ranges_and_singles() {
        assert_eq!(parse_cpu_list("1,3-5"), vec![1, 3, 4, 5]);
        assert_eq!(parse_cpu_list(""), Vec::<usize>::new());
    }

    #[test]
    fn refused_realtime_requests_are_counted_not_fatal() {
        // Core 4096 does not exist: pinning is refused with a warning, and the call returns.
        let refused = apply_realtime(&RealtimeSettings { cpu: Some(4096), ..Default::default() });
        assert_eq!(refused, 1);
    }
}
