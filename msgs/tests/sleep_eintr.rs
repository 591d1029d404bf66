//! The absolute-deadline sleep does not return early when a signal interrupts it (EINTR): it
//! sleeps again to the same deadline. Signals are sent to the sleeping thread itself, with a
//! handler installed without SA_RESTART, so every one interrupts `clock_nanosleep`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use msgs::monotonic_ns;
use msgs::process::{sleep_until_ns, PeriodicTimer};

static HANDLED: AtomicU64 = AtomicU64::new(0);

extern "C" fn on_signal(_: libc::c_int) {
    HANDLED.fetch_add(1, Ordering::SeqCst);
}

fn install_handler() {
    // SAFETY: a zeroed sigaction is valid; the handler only touches an atomic (async-signal-safe).
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
        sa.sa_flags = 0; // no SA_RESTART: the sleep sees EINTR
        libc::sigemptyset(&mut sa.sa_mask);
        assert_eq!(libc::sigaction(libc::SIGUSR1, &sa, std::ptr::null_mut()), 0);
    }
}

/// Run `sleep` on a thread while signalling that thread every ms; returns what `sleep` returned
/// and how many signals were handled meanwhile.
fn under_signals<T: Send + 'static>(sleep: impl FnOnce() -> T + Send + 'static) -> (T, u64) {
    install_handler();
    let before = HANDLED.load(Ordering::SeqCst);
    let (tx, rx) = std::sync::mpsc::channel();
    let h = std::thread::spawn(move || {
        // SAFETY: pthread_self has no preconditions.
        tx.send(unsafe { libc::pthread_self() }).unwrap();
        sleep()
    });
    let tid = rx.recv().unwrap();
    while !h.is_finished() {
        // SAFETY: the thread is alive until joined below (it cannot finish and be reused while we
        // hold its JoinHandle).
        unsafe { libc::pthread_kill(tid, libc::SIGUSR1) };
        std::thread::sleep(Duration::from_millis(1));
    }
    let r = h.join().unwrap();
    (r, HANDLED.load(Ordering::SeqCst) - before)
}

#[test]
fn a_signal_does_not_end_the_absolute_sleep_before_its_deadline() {
    let ((deadline, woke), signals) = under_signals(|| {
        let deadline = monotonic_ns() + 60_000_000;
        sleep_until_ns(deadline);
        (deadline, monotonic_ns())
    });
    assert!(woke >= deadline, "woke {} µs before the deadline after {signals} signals", (deadline - woke) / 1000);
    assert!(signals >= 5, "the sleep was interrupted only {signals} times; the test did not exercise EINTR");
}

#[test]
fn a_signal_does_not_make_the_periodic_timer_tick_early() {
    let ((start, end), signals) = under_signals(|| {
        let mut t = PeriodicTimer::new(10_000_000);
        let start = monotonic_ns();
        for _ in 0..5 {
            t.wait();
        }
        (start, monotonic_ns())
    });
    assert!(signals >= 5, "only {signals} signals");
    assert!(end - start >= 50_000_000 - 10_000_000, "5 periods of 10 ms took {} ms under signals", (end - start) / 1_000_000);
}
