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
        let ok = pin_current_thread(cpu);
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
/// Pin the calling thread to `cpu`, any online CPU of the machine.
///
/// Not `core_affinity::get_core_ids()`: that lists the CPUs of the *current* affinity mask, which a
/// child inherits from a pinned parent — a subscriber started by a publisher pinned to core 0 could
/// then never pin itself to core 1, and silently shared core 0 with its publisher (measured: polled
/// latency 3.5 µs instead of 0.6 µs, see docs/ipc_latency.md).
fn pin_current_thread(cpu: usize) -> bool {
    // SAFETY: sysconf has no preconditions.
    let online = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_CONF) };
    if online <= 0 || cpu >= online as usize || cpu >= libc::CPU_SETSIZE as usize {
        return false;
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET with cpu < CPU_SETSIZE stays in bounds;
    // sched_setaffinity(0, ...) applies to the calling thread and only reads the set.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
}

/// CPUs the calling thread may run on.
#[cfg(test)]
fn current_affinity() -> Vec<usize> {
    // SAFETY: sched_getaffinity fills the set we own; CPU_ISSET reads within CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set)).collect()
    }
}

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
    fn a_thread_pinned_to_one_core_can_pin_itself_to_another() {
        // What a process started by a pinned parent does (it inherits the parent's mask).
        let cpus = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_CONF) } as usize;
        if cpus < 2 {
            eprintln!("skipped: one CPU");
            return;
        }
        std::thread::spawn(|| {
            assert_eq!(apply_realtime(&RealtimeSettings { cpu: Some(0), ..Default::default() }), 0);
            assert_eq!(current_affinity(), vec![0]);
            assert_eq!(apply_realtime(&RealtimeSettings { cpu: Some(1), ..Default::default() }), 0, "re-pinning to core 1 refused");
            assert_eq!(current_affinity(), vec![1]);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn refused_realtime_requests_are_counted_not_fatal() {
        // Core 4096 does not exist: pinning is refused with a warning, and the call returns.
        let refused = apply_realtime(&RealtimeSettings { cpu: Some(4096), ..Default::default() });
        assert_eq!(refused, 1);
    }
}
