//! Subscribing every topic of a prefix and writing what arrives.
//!
//! The recorder is just another subscriber: every service uses safe overflow, so a recorder that
//! falls behind loses its own oldest samples (counted from sequence gaps, reported as `lost`) and
//! never slows a publisher. To keep up, `record capture` only copies samples out of its buffers
//! (the largest each topic allows) and leaves compression and the disk to a writer thread
//! ([`crate::writer::BackgroundWriter`]). It records samples unvalidated — a recording of a fault
//! should contain the fault.

use msgs::{Bus, BusError, Topic, TopicSubscriber};

use crate::kind::{as_bytes, TopicKind};
use crate::writer::{RecordError, SampleSink};

/// Why capture failed.
#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    /// Opening a subscriber failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// Writing failed.
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// One subscribed topic.
trait Tap {
    fn kind(&self) -> TopicKind;
    fn drain(&mut self, out: &mut dyn SampleSink) -> Result<usize, CaptureError>;
    fn lost(&self) -> u64;
}

struct TopicTap<T: Topic> {
    kind: TopicKind,
    sub: TopicSubscriber<T>,
}

impl<T: Topic> Tap for TopicTap<T> {
    fn kind(&self) -> TopicKind {
        self.kind
    }
    fn drain(&mut self, out: &mut dyn SampleSink) -> Result<usize, CaptureError> {
        let mut n = 0;
        while let Some(s) = self.sub.receive_unvalidated()? {
            let p = s.payload();
            out.put(self.kind, p.header(), as_bytes(p))?;
            n += 1;
        }
        Ok(n)
    }
    fn lost(&self) -> u64 {
        self.sub.stats().lost
    }
}

/// Subscribers for a set of topics on one bus.
pub struct Capture {
    taps: Vec<Box<dyn Tap>>,
}

impl Capture {
    /// Subscribe `topics` with the largest buffer each topic allows.
    pub fn new(bus: &Bus, topics: &[TopicKind]) -> Result<Self, CaptureError> {
        let mut taps: Vec<Box<dyn Tap>> = Vec::new();
        for &kind in topics {
            let tap: Box<dyn Tap> = crate::with_topic_type!(kind, T => {
                Box::new(TopicTap::<T> { kind, sub: bus.subscriber::<T>(<T as Topic>::SUBSCRIBER_MAX_BUFFER)? })
            });
            taps.push(tap);
        }
        Ok(Self { taps })
    }

    /// Hand everything that has arrived to `out`; returns the number of samples.
    pub fn drain(&mut self, out: &mut dyn SampleSink) -> Result<usize, CaptureError> {
        let mut n = 0;
        for t in &mut self.taps {
            n += t.drain(out)?;
        }
        Ok(n)
    }

    /// Samples lost to overflow, per topic.
    pub fn lost(&self) -> Vec<(TopicKind, u64)> {
        self.taps.iter().map(|t| (t.kind(), t.lost())).collect()
    }
}
