//! Scaffolding every binary of the stack uses: CLI flags, TOML configuration, non-blocking logs,
//! clean shutdown, realtime set-up, loop timing, liveness watchdogs and systemd's notify protocol
//! ([`SystemdNotify`]: READY once the ports are open, keep-alives while the loop beats).
//!
//! A process's `main` is a thin loop: parse [`CommonArgs`] plus its own flags, load its config,
//! call [`init`], open its ports on a [`crate::Bus`], then loop until [`shutdown_requested`].

mod cli;
mod config;
mod faults;
mod logging;
mod realtime;
mod sdnotify;
mod shutdown;
mod timing;
mod watchdog;

pub use cli::CommonArgs;
pub use config::{apply_override, load_config, load_config_with, ConfigError};
pub use faults::BusFaults;
pub use logging::{init_logging, LogGuard, RateLimiter};
pub use realtime::{apply_realtime, RealtimeSettings};
pub use sdnotify::{keep_alive_period, Heartbeat, SystemdNotify};
pub use shutdown::{install_shutdown_handler, request_shutdown, shutdown_requested};
pub use timing::{resident_with_capacity, sleep_until_ns, JitterWindow, PeriodicTimer};
pub use watchdog::Watchdog;

/// Exit status of a process that stops on a configuration error (`EX_CONFIG`, sysexits.h):
/// restarting it cannot help, so the generated units list it in `RestartPreventExitStatus=`.
pub const EXIT_CONFIG: u8 = 78;

/// What [`init`] set up; keep it alive for the life of the process (it flushes the log on drop).
pub struct ProcessContext {
    /// Keeps the non-blocking log writer alive.
    pub log_guard: LogGuard,
    /// The stack prefix to open the [`crate::Bus`] with.
    pub prefix: String,
}

/// Common start-up: logging, shutdown handler, realtime settings (each refusal a warning).
pub fn init(name: &str, args: &CommonArgs) -> ProcessContext {
    let log_guard = init_logging(name, &args.log_level);
    // iceoryx2's own log: errors only unless IOX2_LOG_LEVEL says otherwise (its default level
    // warns on every start that no config file exists, which is the normal case here).
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    install_shutdown_handler();
    apply_realtime(&args.realtime());
    ProcessContext { log_guard, prefix: args.prefix() }
}
