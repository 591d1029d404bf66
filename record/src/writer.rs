//! Writing samples to an MCAP file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mcap::records::MessageHeader;
use msgs::{Header, Topic};

use crate::kind::{as_bytes, TopicKind, MESSAGE_ENCODING, SCHEMA_ENCODING};

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Creating or writing the file failed.
    #[error("cannot write {path}: {message}")]
    Write {
        /// File path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Per-topic counters of a recording.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TopicCount {
    /// Samples written.
    pub messages: u64,
    /// Payload bytes written (before compression).
    pub bytes: u64,
    /// First and last log time, ns.
    pub first_ns: u64,
    /// See `first_ns`.
    pub last_ns: u64,
}

/// An MCAP writer with one channel per topic, written in chunks of `chunk_size` bytes so that a
/// recorder killed mid-run leaves a file readable up to its last complete chunk.
pub struct McapRecorder {
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<TopicKind, u16>,
    counts: BTreeMap<TopicKind, TopicCount>,
    path: String,
}

impl McapRecorder {
    /// Create `path` with a channel for each of `topics`.
    pub fn create(path: &Path, topics: &[TopicKind], chunk_size: u64) -> Result<Self, RecordError> {
        let p = path.display().to_string();
        let err = |e: &dyn std::fmt::Display| RecordError::Write { path: p.clone(), message: e.to_string() };
        let file = File::create(path).map_err(|e| err(&e))?;
        let mut writer = mcap::WriteOptions::new()
            .profile("hilqr")
            .compression(Some(mcap::Compression::Zstd))
            // Level 1: the recorder must keep up with 1 kHz topics (and faster lock-step runs).
            .compression_level(1)
            .chunk_size(Some(chunk_size))
            .create(BufWriter::new(file))
            .map_err(|e| err(&e))?;
        let mut channels = BTreeMap::new();
        for &k in topics {
            let schema = writer.add_schema(&k.type_name(), SCHEMA_ENCODING, k.schema_text().as_bytes()).map_err(|e| err(&e))?;
            let mut meta = BTreeMap::new();
            meta.insert("size".to_string(), k.size().to_string());
            meta.insert("schema_version".to_string(), msgs::SCHEMA_VERSION.to_string());
            let ch = writer.add_channel(schema, k.service(), MESSAGE_ENCODING, &meta).map_err(|e| err(&e))?;
            channels.insert(k, ch);
        }
        Ok(Self { writer, channels, counts: BTreeMap::new(), path: p })
    }

    /// Write one sample; log and publish time are its header stamp, the sequence its header seq.
    pub fn write<T: Topic>(&mut self, kind: TopicKind, sample: &T) -> Result<(), RecordError> {
        self.write_bytes(kind, sample.header(), as_bytes(sample))
    }

    /// Write one sample given as its bytes (`data` must be a `kind` sample with header `h`).
    pub fn write_bytes(&mut self, kind: TopicKind, h: &Header, data: &[u8]) -> Result<(), RecordError> {
        let Some(&channel_id) = self.channels.get(&kind) else { return Ok(()) };
        let header = MessageHeader { channel_id, sequence: h.seq as u32, log_time: h.stamp_ns, publish_time: h.stamp_ns };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| RecordError::Write { path: self.path.clone(), message: e.to_string() })?;
        let c = self.counts.entry(kind).or_default();
        if c.messages == 0 {
            c.first_ns = h.stamp_ns;
        }
        c.messages += 1;
        c.bytes += data.len() as u64;
        c.last_ns = h.stamp_ns;
        Ok(())
    }

    /// Push buffered bytes to the file (completed chunks become durable).
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.writer.flush().map_err(|e| RecordError::Write { path: self.path.clone(), message: e.to_string() })
    }

    /// Counters so far.
    pub fn counts(&self) -> &BTreeMap<TopicKind, TopicCount> {
        &self.counts
    }

    /// Write the summary section and close the file; returns the counters.
    pub fn finish(mut self) -> Result<BTreeMap<TopicKind, TopicCount>, RecordError> {
        self.writer.finish().map_err(|e| RecordError::Write { path: self.path.clone(), message: e.to_string() })?;
        let mut inner = self.writer.into_inner();
        inner.flush().map_err(|e| RecordError::Write { path: self.path.clone(), message: e.to_string() })?;
        Ok(self.counts)
    }
}

/// Where captured samples go: written at once ([`McapRecorder`]) or handed to a writer thread
/// ([`BackgroundWriter`]).
pub trait SampleSink {
    /// Take one sample (`data`: the bytes of a `kind` sample whose header is `h`).
    fn put(&mut self, kind: TopicKind, h: &Header, data: &[u8]) -> Result<(), RecordError>;
}

impl SampleSink for McapRecorder {
    fn put(&mut self, kind: TopicKind, h: &Header, data: &[u8]) -> Result<(), RecordError> {
        self.write_bytes(kind, h, data)
    }
}

struct Item {
    kind: TopicKind,
    header: Header,
    data: Vec<u8>,
}

/// An [`McapRecorder`] on its own thread: `put` only copies the sample into a queue, so the thread
/// draining the subscribers never waits for compression or the disk (a zstd chunk or a flush would
/// otherwise stall it while 1 kHz subscriber buffers fill up). The queue is unbounded: a writer
/// slower than the stack for a whole run costs memory, never samples.
pub struct BackgroundWriter {
    tx: Option<mpsc::Sender<Item>>,
    handle: Option<JoinHandle<Result<BTreeMap<TopicKind, TopicCount>, RecordError>>>,
    path: String,
}

impl BackgroundWriter {
    /// Move `rec` onto a writer thread that also flushes completed chunks every `flush_every`.
    pub fn spawn(mut rec: McapRecorder, flush_every: Duration) -> Self {
        let path = rec.path.clone();
        let (tx, rx) = mpsc::channel::<Item>();
        let handle = std::thread::Builder::new()
            .name("record-writer".into())
            .spawn(move || {
                let mut last_flush = Instant::now();
                loop {
                    match rx.recv_timeout(flush_every) {
                        Ok(it) => rec.write_bytes(it.kind, &it.header, &it.data)?,
                        Err(mpsc::RecvTimeoutError::Timeout) => {}
                        Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    }
                    if last_flush.elapsed() >= flush_every {
                        rec.flush()?;
                        last_flush = Instant::now();
                    }
                }
                rec.finish()
            })
            .expect("spawn the writer thread");
        Self { tx: Some(tx), handle: Some(handle), path }
    }

    fn stopped(&self) -> RecordError {
        RecordError::Write { path: self.path.clone(), message: "the writer thread stopped".into() }
    }

    /// Write what is queued, close the file and return the counters (or the writer's error).
    pub fn finish(mut self) -> Result<BTreeMap<TopicKind, TopicCount>, RecordError> {
        drop(self.tx.take());
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            _ => Err(self.stopped()),
        }
    }
}

impl SampleSink for BackgroundWriter {
    fn put(&mut self, kind: TopicKind, h: &Header, data: &[u8]) -> Result<(), RecordError> {
        let tx = self.tx.as_ref().ok_or_else(|| self.stopped())?;
        tx.send(Item { kind, header: *h, data: data.to_vec() }).map_err(|_| self.stopped())
    }
}
