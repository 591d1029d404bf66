//! Clean shutdown on SIGINT/SIGTERM: the handler only sets a flag that loops poll.

use std::sync::atomic::{AtomicBool, Ordering};

static SHUTDOWN: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    SHUTDOWN.store(true, Ordering::SeqCst);
}

/// Install the SIGINT/SIGTERM handler (idempotent). Blocking waits return early on the signal
/// (no `SA_RESTART`), so loops notice within one wait.
pub fn install_shutdown_handler() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe; `sa` is fully
    // initialised before use.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_signal as *const () as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        sa.sa_flags = 0;
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
        libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
    }
}

/// Whether SIGINT/SIGTERM arrived (or [`request_shutdown`] was called).
pub fn shutdown_requested() -> bool {
    SHUTDOWN.load(Ordering::SeqCst)
}

/// Ask the process's loops to stop (as a signal would).
pub fn request_shutdown() {
    SHUTDOWN.store(true, Ordering::SeqCst);
}
