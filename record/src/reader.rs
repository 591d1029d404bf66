//! Reading a recording back, including one whose recorder was killed.

use std::collections::BTreeMap;
use std::path::Path;

use crate::kind::{TopicKind, MESSAGE_ENCODING};

/// One recorded sample.
#[derive(Debug, Clone)]
pub struct RecordedMessage {
    /// Which topic.
    pub kind: TopicKind,
    /// Log time (the sample's header stamp), ns.
    pub log_time: u64,
    /// Header sequence number (truncated to 32 bits by MCAP).
    pub sequence: u32,
    /// The sample's bytes.
    pub data: Vec<u8>,
}

/// A recording read into memory, in file order.
#[derive(Debug, Default)]
pub struct Recording {
    /// Every sample of a known topic, in the order written.
    pub messages: Vec<RecordedMessage>,
    /// Channels whose topic or size this build does not know (skipped).
    pub unknown_channels: Vec<String>,
    /// `Some(reason)` if reading stopped before the end of a complete file (a truncated recording):
    /// everything before that point is in `messages`.
    pub stopped_early: Option<String>,
}

impl Recording {
    /// Samples of one topic.
    pub fn of(&self, kind: TopicKind) -> impl Iterator<Item = &RecordedMessage> {
        self.messages.iter().filter(move |m| m.kind == kind)
    }

    /// Message count per topic.
    pub fn counts(&self) -> BTreeMap<TopicKind, usize> {
        let mut c = BTreeMap::new();
        for m in &self.messages {
            *c.entry(m.kind).or_insert(0) += 1;
        }
        c
    }

    /// Decode every sample of topic type `T` (onto the heap).
    pub fn decode<T: msgs::Topic>(&self, kind: TopicKind) -> Vec<Box<T>> {
        self.of(kind).filter_map(|m| crate::kind::from_bytes::<T>(&m.data)).collect()
    }
}

/// Why a recording could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// Path.
        path: String,
        /// I/O error.
        source: std::io::Error,
    },
    /// Not an MCAP file (bad magic) or corrupt before the first message.
    #[error("{path} is not a readable MCAP file: {message}")]
    Format {
        /// Path.
        path: String,
        /// Parser message.
        message: String,
    },
}

/// Read `path`. A file cut short (a killed recorder) yields every message up to the last complete
/// chunk, with `stopped_early` saying where and why it stopped.
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let p = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io { path: p.clone(), source })?;
    read_bytes(&bytes).map_err(|message| ReadError::Format { path: p, message })
}

/// [`read_recording`] on bytes in memory.
pub fn read_bytes(bytes: &[u8]) -> Result<Recording, String> {
    let stream = mcap::MessageStream::new(bytes).map_err(|e| e.to_string())?;
    let mut rec = Recording::default();
    let mut known: BTreeMap<u16, Option<TopicKind>> = BTreeMap::new();
    for item in stream {
        let msg = match item {
            Ok(m) => m,
            Err(e) => {
                rec.stopped_early = Some(format!("stopped after {} messages: {e}", rec.messages.len()));
                break;
            }
        };
        let ch = &msg.channel;
        let kind = *known.entry(ch.id).or_insert_with(|| {
            let k = TopicKind::parse(&ch.topic).filter(|k| {
                ch.message_encoding == MESSAGE_ENCODING && ch.metadata.get("size").and_then(|s| s.parse::<usize>().ok()) == Some(k.size())
            });
            if k.is_none() {
                rec.unknown_channels.push(ch.topic.clone());
            }
            k
        });
        if let Some(kind) = kind {
            rec.messages.push(RecordedMessage { kind, log_time: msg.log_time, sequence: msg.sequence, data: msg.data.into_owned() });
        }
    }
    Ok(rec)
}
