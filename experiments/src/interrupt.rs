//! Stopping a sweep: SIGINT or SIGTERM sets a flag; running trials pass SIGTERM on to their
//! `launch` (which stops its stack; an interrupted run stores no row, so it runs again on the
//! next invocation), and no new trial starts. Without this, `kill <experiments>` would leave the
//! trials' stacks running as orphans. (Ctrl-C in a terminal reaches the launchers directly too.)

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Installs the handler for SIGINT and SIGTERM.
pub fn install() {
    let handler = on_signal as extern "C" fn(libc::c_int);
    // SAFETY: the handler only stores to an atomic; `signal` with a valid function pointer.
    unsafe {
        libc::signal(libc::SIGINT, handler as libc::sighandler_t);
        libc::signal(libc::SIGTERM, handler as libc::sighandler_t);
    }
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Asks for a stop (as a signal would; for tests).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Sends SIGTERM to a child process.
pub fn terminate(child: &std::process::Child) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
}
