//! Flags every process shares.

use std::path::PathBuf;

use super::realtime::RealtimeSettings;

/// Flags common to every process; flatten into the process's own `clap` parser.
#[derive(Debug, Clone, clap::Args)]
pub struct CommonArgs {
    /// Stack prefix: processes under one prefix form one stack (default: $HILQR_PREFIX or "hilqr").
    #[arg(long)]
    pub prefix: Option<String>,
    /// TOML configuration file (optional and partial: missing keys take their defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one setting of the configuration, KEY=VALUE (repeatable; dotted keys reach
    /// sub-tables: `weights.position-xy=1000`); applied after --config, in order.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print the effective configuration as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Log filter (tracing EnvFilter syntax), e.g. "info" or "tracker=debug".
    #[arg(long, default_value = "info", env = "HILQR_LOG")]
    pub log_level: String,
    /// Pin the control thread to this CPU core.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Run the control thread at this SCHED_FIFO priority (1-99); needs CAP_SYS_NICE.
    #[arg(long)]
    pub fifo_priority: Option<i32>,
    /// Lock all memory (mlockall) so the loop never page-faults; needs CAP_IPC_LOCK.
    #[arg(long)]
    pub mlockall: bool,
    /// Spin-poll instead of sleeping on events (lowest latency; only on an isolated core).
    #[arg(long)]
    pub poll: bool,
}

impl CommonArgs {
    /// The stack prefix: `--prefix`, else `$HILQR_PREFIX`, else "hilqr".
    pub fn prefix(&self) -> String {
        self.prefix.clone().unwrap_or_else(crate::service::prefix_from_env)
    }

    /// The realtime settings these flags ask for.
    pub fn realtime(&self) -> RealtimeSettings {
        RealtimeSettings { cpu: self.cpu, fifo_priority: self.fifo_priority, mlockall: self.mlockall, spin_poll: self.poll }
    }
}
