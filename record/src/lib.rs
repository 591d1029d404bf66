//! Recording, replay, export and plots for the hilqr stack.
//!
//! - [`Capture`] subscribes every topic of a prefix (or a subset) and writes an MCAP file through
//!   [`McapRecorder`]: one channel per topic, the header stamp as log time, zstd chunks. It is just
//!   another subscriber: overflow is counted, publishers are never slowed.
//! - [`read_recording`] reads a file back; a file cut short by a killed recorder is read up to its
//!   last complete chunk and says where it stopped.
//! - [`replay()`] publishes a recording onto a prefix at real, scaled or stepped pace, so one
//!   process (e.g. the estimator) can be rerun on recorded inputs.
//! - [`topic_csv`] and [`plot_recording`] export CSV per topic and SVG plots.
//!
//! The `record` binary wraps these: `record capture`, `record replay`, `record export`,
//! `record plot`, `record info`.

pub mod capture;
pub mod csv;
pub mod kind;
pub mod plot;
pub mod reader;
pub mod replay;
pub mod writer;

pub use capture::{Capture, CaptureError};
pub use csv::{plan_knots_csv, topic_csv};
pub use kind::{from_bytes, TopicKind};
pub use plot::plot_recording;
pub use reader::{read_recording, RecordedMessage, Recording};
pub use replay::{replay, Pace, ReplayReport};
pub use writer::McapRecorder;
