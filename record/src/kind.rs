//! The closed set of recorded topics, and their bytes.
//!
//! Samples are recorded as their exact `#[repr(C)]` bytes (message encoding [`MESSAGE_ENCODING`]):
//! cheap to write at 1 kHz, and a replay publishes precisely what was seen. Every topic type
//! consists only of integers and floats (no `bool`, no Rust enum, no pointer), so **any** byte
//! pattern of the right length is a valid value, which makes decoding safe. Each channel carries a
//! schema naming the type, its size and the schema version, so a reader can refuse a layout it
//! does not know.

use msgs::{EstimatedState, GroundTruth, LoopStats, LowCmd, LowState, OperatorCommand, ScenarioEvent, Topic, Trajectory};

/// MCAP message encoding of every channel: the raw `#[repr(C)]` bytes of the topic type.
pub const MESSAGE_ENCODING: &str = "hilqr-repr-c";
/// MCAP schema encoding: a small text record (type, size, schema version).
pub const SCHEMA_ENCODING: &str = "hilqr-layout";

/// A recordable topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TopicKind {
    /// `LowState`.
    LowState,
    /// `LowCmd`.
    LowCmd,
    /// `EstimatedState`.
    EstimatedState,
    /// `GroundTruth`.
    GroundTruth,
    /// `Trajectory`.
    Trajectory,
    /// `LoopStats`.
    LoopStats,
    /// `ScenarioEvent`.
    ScenarioEvent,
    /// `OperatorCommand`.
    OperatorCommand,
}

/// Run `$body` with `$t` bound to the Rust type of `$kind`.
#[macro_export]
macro_rules! with_topic_type {
    ($kind:expr, $t:ident => $body:expr) => {
        match $kind {
            $crate::TopicKind::LowState => { type $t = msgs::LowState; $body }
            $crate::TopicKind::LowCmd => { type $t = msgs::LowCmd; $body }
            $crate::TopicKind::EstimatedState => { type $t = msgs::EstimatedState; $body }
            $crate::TopicKind::GroundTruth => { type $t = msgs::GroundTruth; $body }
            $crate::TopicKind::Trajectory => { type $t = msgs::Trajectory; $body }
            $crate::TopicKind::LoopStats => { type $t = msgs::LoopStats; $body }
            $crate::TopicKind::ScenarioEvent => { type $t = msgs::ScenarioEvent; $body }
            $crate::TopicKind::OperatorCommand => { type $t = msgs::OperatorCommand; $body }
        }
    };
}

impl TopicKind {
    /// Every topic.
    pub const ALL: [TopicKind; 8] = [
        TopicKind::LowState,
        TopicKind::LowCmd,
        TopicKind::EstimatedState,
        TopicKind::GroundTruth,
        TopicKind::Trajectory,
        TopicKind::LoopStats,
        TopicKind::ScenarioEvent,
        TopicKind::OperatorCommand,
    ];

    /// The service name, which is also the MCAP channel topic.
    pub fn service(self) -> &'static str {
        match self {
            TopicKind::LowState => LowState::SERVICE,
            TopicKind::LowCmd => LowCmd::SERVICE,
            TopicKind::EstimatedState => EstimatedState::SERVICE,
            TopicKind::GroundTruth => GroundTruth::SERVICE,
            TopicKind::Trajectory => Trajectory::SERVICE,
            TopicKind::LoopStats => LoopStats::SERVICE,
            TopicKind::ScenarioEvent => ScenarioEvent::SERVICE,
            TopicKind::OperatorCommand => OperatorCommand::SERVICE,
        }
    }

    /// Short name used on the command line and for CSV files ("low_state", ...).
    pub fn short_name(self) -> &'static str {
        self.service().trim_start_matches("hilqr/")
    }

    /// Look a topic up by short name or service name.
    pub fn parse(name: &str) -> Option<TopicKind> {
        Self::ALL.into_iter().find(|k| k.short_name() == name || k.service() == name)
    }

    /// Schema name of the payload: "hilqr::" + the type's name (the pinned iceoryx2 type names).
    pub fn type_name(self) -> String {
        let full = with_topic_type!(self, T => std::any::type_name::<T>());
        format!("hilqr::{}", full.rsplit("::").next().unwrap_or(full))
    }

    /// Size of one sample in bytes.
    pub fn size(self) -> usize {
        with_topic_type!(self, T => std::mem::size_of::<T>())
    }

    /// The schema record stored with the channel.
    pub fn schema_text(self) -> String {
        format!("type={}\nsize={}\nschema_version={}\nlayout=repr(C), little-endian, see the msgs crate\n", self.type_name(), self.size(), msgs::SCHEMA_VERSION)
    }
}

/// The bytes of a topic sample.
pub fn as_bytes<T: Topic>(value: &T) -> &[u8] {
    // SAFETY: `T: Topic` implies `msgs::Plain`: no padding (checked at compile time in
    // `msgs::topics::layout`), so all `size_of::<T>()` bytes of a value are initialised field bytes.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

/// Decode a sample from exactly `size_of::<T>()` bytes (onto the heap: a Trajectory is ~310 KB).
pub fn from_bytes<T: Topic>(bytes: &[u8]) -> Option<Box<T>> {
    if bytes.len() != std::mem::size_of::<T>() {
        return None;
    }
    let mut b = Box::<T>::new_zeroed();
    // SAFETY: the destination is an allocation of exactly size_of::<T>() bytes (checked above) that
    // does not overlap `bytes`; `T: Topic` implies `msgs::Plain` (every bit pattern is a valid
    // value, checked in `msgs::topics::layout`), so the copied bytes are an initialised `T`.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), b.as_mut_ptr().cast::<u8>(), bytes.len());
        Some(b.assume_init())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_sizes_are_the_types() {
        for k in TopicKind::ALL {
            assert_eq!(TopicKind::parse(k.short_name()), Some(k));
            assert_eq!(TopicKind::parse(k.service()), Some(k));
        }
        assert_eq!(TopicKind::Trajectory.size(), std::mem::size_of::<Trajectory>());
        assert!(TopicKind::parse("nope").is_none());
    }

    #[test]
    fn bytes_round_trip_and_wrong_lengths_are_refused() {
        let mut s = LowState::default();
        s.robot_time_ns = 42;
        s.motors[3].q = -1.25;
        let back: Box<LowState> = from_bytes(as_bytes(&s)).unwrap();
        assert_eq!(*back, s);
        assert!(from_bytes::<LowState>(&as_bytes(&s)[1..]).is_none());
    }
}
