//! Publishing a recording back onto a prefix, so one process can be rerun on recorded inputs.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use msgs::{Bus, BusError, Topic, TopicPublisher, TopicSubscriber};

use crate::kind::{from_bytes, TopicKind};
use crate::reader::Recording;

/// How fast to replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// Real time scaled by a factor (1.0: as recorded; 2.0: twice as fast).
    Scaled(f64),
    /// As fast as possible.
    AsFastAsPossible,
    /// After each sample of `step_topic`, wait (up to `timeout`) for a new sample on `await_topic`
    /// — e.g. replay LowState and wait for the estimator's EstimatedState: a lock-step rerun.
    Stepped {
        /// Topic whose samples gate the replay.
        step_topic: TopicKind,
        /// Topic whose arrival releases the next step.
        await_topic: TopicKind,
        /// Longest wait per step.
        timeout: Duration,
    },
}

trait Sink {
    fn publish(&mut self, bytes: &[u8]) -> Result<bool, BusError>;
}

struct TopicSink<T: Topic> {
    publisher: TopicPublisher<T>,
    mark_replay: bool,
}

impl<T: Topic> Sink for TopicSink<T> {
    fn publish(&mut self, bytes: &[u8]) -> Result<bool, BusError> {
        let Some(mut value) = from_bytes::<T>(bytes) else { return Ok(false) };
        if self.mark_replay {
            // LowState carries its source; a replayed one says so.
            mark_as_replay(&mut *value);
        }
        let v = &*value;
        self.publisher.publish_with(|p| *p = *v)?;
        Ok(true)
    }
}

fn mark_as_replay<T: Topic>(value: &mut T) {
    let any: &mut dyn std::any::Any = value;
    if let Some(ls) = any.downcast_mut::<msgs::LowState>() {
        ls.source = msgs::StateSource::Replay as u8;
    }
}

trait Gate {
    fn wait_new(&mut self, timeout: Duration) -> Result<bool, BusError>;
}

impl<T: Topic> Gate for TopicSubscriber<T> {
    fn wait_new(&mut self, timeout: Duration) -> Result<bool, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            if self.latest()?.is_some() {
                return Ok(true);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(false);
            }
            self.wait(deadline - now)?;
        }
    }
}

/// Counters of a replay.
#[derive(Debug, Clone, Default)]
pub struct ReplayReport {
    /// Samples published per topic.
    pub published: BTreeMap<TopicKind, u64>,
    /// Steps whose awaited answer did not come in time (stepped pace only).
    pub step_timeouts: u64,
}

/// Publish the samples of `topics` (all recorded topics when empty) from `rec` onto `bus`.
pub fn replay(bus: &Bus, rec: &Recording, topics: &[TopicKind], pace: Pace) -> Result<ReplayReport, BusError> {
    let wanted = |k: TopicKind| topics.is_empty() || topics.contains(&k);
    let mut sinks: BTreeMap<TopicKind, Box<dyn Sink>> = BTreeMap::new();
    for k in rec.counts().keys().copied().filter(|&k| wanted(k)) {
        let sink: Box<dyn Sink> = crate::with_topic_type!(k, T => Box::new(TopicSink::<T> { publisher: bus.publisher::<T>()?, mark_replay: k == TopicKind::LowState }));
        sinks.insert(k, sink);
    }
    let mut gate: Option<Box<dyn Gate>> = match pace {
        Pace::Stepped { await_topic, .. } => Some(crate::with_topic_type!(await_topic, T => Box::new(bus.subscriber::<T>(4)?) as Box<dyn Gate>)),
        _ => None,
    };
    // Let subscribers connect before the first sample.
    std::thread::sleep(Duration::from_millis(200));
    let mut report = ReplayReport::default();
    let t0_log = rec.messages.first().map_or(0, |m| m.log_time);
    let t0 = Instant::now();
    for m in &rec.messages {
        let Some(sink) = sinks.get_mut(&m.kind) else { continue };
        if let Pace::Scaled(f) = pace {
            let due = Duration::from_secs_f64(m.log_time.saturating_sub(t0_log) as f64 * 1e-9 / f.max(1e-6));
            if let Some(wait) = due.checked_sub(t0.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        if sink.publish(&m.data)? {
            *report.published.entry(m.kind).or_insert(0) += 1;
        }
        if let (Pace::Stepped { step_topic, timeout, .. }, Some(g)) = (pace, gate.as_mut()) {
            if m.kind == step_topic && !g.wait_new(timeout)? {
                report.step_timeouts += 1;
            }
        }
    }
    Ok(report)
}
