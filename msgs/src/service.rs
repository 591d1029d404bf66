//! Service set-up in one place: every process opens its topics through a [`Bus`], so the QoS of a
//! service is identical everywhere and no process writes iceoryx2 builder chains of its own.
//!
//! A [`Bus`] is one iceoryx2 node under a *stack prefix* (CLI `--prefix` or `HILQR_PREFIX`). The
//! prefix goes into iceoryx2's `global.prefix`, which isolates shared-memory segments and every
//! file under the root path, so parallel test runs never see each other.
//!
//! Every topic is a publish-subscribe service plus an event service of the same name; a
//! [`TopicPublisher`] sends and then notifies, a [`TopicSubscriber`] can sleep on the event with a
//! timeout ([`TopicSubscriber::wait`]; several topics at once: [`crate::wake::wait_any`]) or be polled from a pinned loop ([`TopicSubscriber::latest`]).
//!
//! Dead neighbours: a process killed with SIGKILL leaves its ports registered. The next node
//! created under the same prefix removes the dead node's resources (iceoryx2's
//! `cleanup_dead_nodes_on_creation`, on by default), which frees the slot of a `max_publishers = 1`
//! service; a restarted bridge therefore re-opens its services and subscribers resume on their own
//! (they see a new `publisher_id` and a sequence restarting at 0).

use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use crate::header::{monotonic_ns, new_publisher_id, SCHEMA_VERSION};
use crate::topics::Topic;
use crate::validate::ValidationError;

/// Environment variable that sets the stack prefix when no `--prefix` is given.
pub const PREFIX_ENV: &str = "HILQR_PREFIX";
/// Prefix used when neither `--prefix` nor [`PREFIX_ENV`] is set.
pub const DEFAULT_PREFIX: &str = "hilqr";

/// The stack prefix from the environment, or [`DEFAULT_PREFIX`].
pub fn prefix_from_env() -> String {
    std::env::var(PREFIX_ENV).ok().filter(|p| !p.is_empty()).unwrap_or_else(|| DEFAULT_PREFIX.to_string())
}

/// What a full subscriber buffer does to a publisher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Delivery {
    /// Safe overflow: a full buffer drops its oldest sample; the publisher never waits. The
    /// setting of every control topic (the newest sample is what matters).
    #[default]
    LatestWins,
    /// No overflow: the publisher retries until every subscriber has room. Lossless, but a slow
    /// subscriber slows the publisher: for tests and offline tools only.
    Lossless,
}

/// Failure to set up or use a service.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The prefix or a name is not a valid iceoryx2 name.
    #[error("invalid name `{name}`: {reason}")]
    InvalidName {
        /// The offending name.
        name: String,
        /// Why iceoryx2 refused it.
        reason: String,
    },
    /// Creating the node failed.
    #[error("cannot create iceoryx2 node `{node}`: {reason}")]
    Node {
        /// Node name.
        node: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// Opening or creating a service failed (e.g. incompatible QoS or type).
    #[error("cannot open service `{service}`: {reason}")]
    Service {
        /// Service name.
        service: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
    /// Creating a port failed.
    #[error("cannot create {port} on `{service}`: {reason}")]
    Port {
        /// "publisher", "subscriber", "notifier" or "listener".
        port: &'static str,
        /// Service name.
        service: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
    /// Loaning, sending or receiving failed.
    #[error("{op} on `{service}` failed: {reason}")]
    Io {
        /// "loan", "send", "receive", "notify" or "wait".
        op: &'static str,
        /// Service name.
        service: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
}

/// One process's connection to the stack: an iceoryx2 node under a prefix.
pub struct Bus {
    node: Node<ipc::Service>,
    prefix: String,
    delivery: Delivery,
}

impl Bus {
    /// Create the node `node_name` under `prefix` (e.g. `"hilqr"`, or a per-test prefix).
    pub fn new(prefix: &str, node_name: &str) -> Result<Self, BusError> {
        Self::with_delivery(prefix, node_name, Delivery::LatestWins)
    }

    /// Like [`Bus::new`], with every topic opened by this bus using `delivery`. All processes on
    /// one prefix must agree on it (iceoryx2 refuses mismatched QoS).
    pub fn with_delivery(prefix: &str, node_name: &str, delivery: Delivery) -> Result<Self, BusError> {
        let invalid = |name: &str, e: &dyn core::fmt::Debug| BusError::InvalidName { name: name.to_string(), reason: format!("{e:?}") };
        let mut cfg = Config::global_config().clone();
        let file_prefix = format!("{prefix}_");
        cfg.global.prefix = FileName::new(file_prefix.as_bytes()).map_err(|e| invalid(prefix, &e))?;
        let name = NodeName::new(node_name).map_err(|e| invalid(node_name, &e))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&cfg)
            // Our own handler (crate::process::shutdown) owns SIGINT/SIGTERM.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| BusError::Node { node: node_name.to_string(), reason: format!("{e:?}") })?;
        Ok(Self { node, prefix: prefix.to_string(), delivery })
    }

    /// The stack prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The underlying node (for dead-node clean-up or listing).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    fn open<T: Topic>(&self) -> Result<(PortFactoryPubSub<T>, PortFactoryEvent), BusError> {
        let name = ServiceName::new(T::SERVICE)
            .map_err(|e| BusError::InvalidName { name: T::SERVICE.into(), reason: format!("{e:?}") })?;
        let err = |e: &dyn core::fmt::Debug| BusError::Service { service: T::SERVICE, reason: format!("{e:?}") };
        let ps = self
            .node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .max_publishers(T::MAX_PUBLISHERS)
            .max_subscribers(16)
            .max_nodes(32)
            .history_size(T::HISTORY)
            .subscriber_max_buffer_size(T::SUBSCRIBER_MAX_BUFFER)
            .subscriber_max_borrowed_samples(4)
            .enable_safe_overflow(self.delivery == Delivery::LatestWins)
            .open_or_create()
            .map_err(|e| err(&e))?;
        let ev = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(T::MAX_PUBLISHERS.max(2))
            .max_listeners(16)
            .max_nodes(32)
            .open_or_create()
            .map_err(|e| err(&e))?;
        Ok((ps, ev))
    }

    /// A publisher of `T` (with its notifier).
    pub fn publisher<T: Topic>(&self) -> Result<TopicPublisher<T>, BusError> {
        let (ps, ev) = self.open::<T>()?;
        let port_err = |port, e: &dyn core::fmt::Debug| BusError::Port { port, service: T::SERVICE, reason: format!("{e:?}") };
        let strategy = match self.delivery {
            Delivery::LatestWins => BackpressureStrategy::DiscardData,
            Delivery::Lossless => BackpressureStrategy::RetryUntilDelivered,
        };
        let publisher = ps
            .publisher_builder()
            .max_loaned_samples(2)
            .backpressure_strategy(strategy)
            .create()
            .map_err(|e| port_err("publisher", &e))?;
        let notifier = ev.notifier_builder().create().map_err(|e| port_err("notifier", &e))?;
        Ok(TopicPublisher { publisher, notifier, seq: 0, publisher_id: new_publisher_id() })
    }

    /// A subscriber of `T` with a buffer of `buffer` samples (clamped to the topic's maximum),
    /// receiving the latest sample on connecting.
    pub fn subscriber<T: Topic>(&self, buffer: usize) -> Result<TopicSubscriber<T>, BusError> {
        let (ps, ev) = self.open::<T>()?;
        let port_err = |port, e: &dyn core::fmt::Debug| BusError::Port { port, service: T::SERVICE, reason: format!("{e:?}") };
        let subscriber = ps
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, T::SUBSCRIBER_MAX_BUFFER))
            .history_request(T::HISTORY)
            .create()
            .map_err(|e| port_err("subscriber", &e))?;
        let listener = ev.listener_builder().create().map_err(|e| port_err("listener", &e))?;
        Ok(TopicSubscriber { subscriber, listener, tracker: SeqTracker::default(), stats: SubscriberStats::default() })
    }
}

type PortFactoryPubSub<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
type PortFactoryEvent = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Sends `T` samples, written in place in shared memory, and wakes the subscribers.
pub struct TopicPublisher<T: Topic> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    seq: u64,
    publisher_id: u64,
}

impl<T: Topic> TopicPublisher<T> {
    /// Loan a slot, zero it, let `fill` write the payload in place, stamp the header (schema
    /// version, sequence number, monotonic time taken after `fill`, publisher id), send, notify.
    /// Returns the header that was sent. The payload is never built on the stack, so this is the
    /// way to publish a `Trajectory`.
    pub fn publish_with(&mut self, fill: impl FnOnce(&mut T)) -> Result<crate::Header, BusError> {
        let io = |op, e: &dyn core::fmt::Debug| BusError::Io { op, service: T::SERVICE, reason: format!("{e:?}") };
        let mut sample = self.publisher.loan_uninit().map_err(|e| io("loan", &e))?;
        let slot = sample.payload_mut().as_mut_ptr();
        // SAFETY: `slot` points at one properly aligned `T` in shared memory, loaned to us alone;
        // `payload` (and `h` below) are last used before `sample` is consumed. `T: Topic` is `Plain` — checked at
        // compile time in `crate::topics::layout` — so all zeros is a valid `T`: after
        // `write_bytes(0)` the slot holds an initialised `T` that we may borrow mutably.
        let payload: &mut T = unsafe {
            slot.write_bytes(0, 1);
            &mut *slot
        };
        // The caller's code runs outside `unsafe`: whatever it writes through `&mut T` is a valid `T`.
        fill(payload);
        let h = payload.header_mut();
        h.schema_version = SCHEMA_VERSION;
        h.seq = self.seq;
        h.publisher_id = self.publisher_id;
        h.stamp_ns = monotonic_ns();
        let header = *h;
        // SAFETY: every byte of the slot was initialised by `write_bytes` above (and stays a valid
        // `T` through safe writes).
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(|e| io("send", &e))?;
        self.seq += 1;
        self.notifier.notify().map_err(|e| io("notify", &e))?;
        Ok(header)
    }

    /// Publish a copy of `value` (small topics); the header is stamped as in [`Self::publish_with`].
    pub fn publish(&mut self, value: &T) -> Result<crate::Header, BusError> {
        self.publish_with(|p| *p = *value)
    }

    /// Deliver history to subscribers that connected since the last send. A publisher that sends
    /// rarely (a one-shot trajectory) must call this periodically, or late subscribers see nothing.
    pub fn update_connections(&self) -> Result<(), BusError> {
        self.publisher
            .update_connections()
            .map_err(|e| BusError::Io { op: "update_connections", service: T::SERVICE, reason: format!("{e:?}") })
    }

    /// Sequence number the next sample will carry.
    pub fn next_seq(&self) -> u64 {
        self.seq
    }

    /// This publisher's id (in every header it sends).
    pub fn publisher_id(&self) -> u64 {
        self.publisher_id
    }
}

/// Counters of a subscriber since it was created.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SubscriberStats {
    /// Valid samples handed out or skipped over by [`TopicSubscriber::latest`].
    pub received: u64,
    /// Samples missing from the sequence (overflowed, or sent while we were not draining).
    pub lost: u64,
    /// Samples rejected by `validate()`.
    pub invalid: u64,
    /// Times a new publisher instance appeared (first connection included).
    pub publishers_seen: u64,
}

/// Loss accounting from header sequence numbers, per publisher instance.
#[derive(Debug, Default)]
struct SeqTracker {
    last: Option<(u64, u64)>,
}

impl SeqTracker {
    /// Returns (lost since the previous sample, new publisher instance?).
    fn observe(&mut self, publisher_id: u64, seq: u64) -> (u64, bool) {
        match self.last {
            Some((id, last)) if id == publisher_id => {
                self.last = Some((id, seq));
                (seq.saturating_sub(last + 1), false)
            }
            _ => {
                self.last = Some((publisher_id, seq));
                (0, true)
            }
        }
    }
}

/// A received, validated sample, borrowed from shared memory until dropped.
pub type Received<T> = Sample<ipc::Service, T, ()>;

/// What [`TopicSubscriber::wait`] saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitOutcome {
    /// A publisher notified (new data is probably there).
    Notified,
    /// The timeout passed without a notification.
    TimedOut,
    /// The wait was interrupted (a signal); check the shutdown flag.
    Interrupted,
}

/// Receives `T` samples: validates each, counts losses and invalid samples.
pub struct TopicSubscriber<T: Topic> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
    tracker: SeqTracker,
    stats: SubscriberStats,
}

impl<T: Topic> TopicSubscriber<T> {
    /// Next valid sample in arrival order, or `None` if the buffer is empty. Invalid samples are
    /// counted and skipped; the last rejection is returned through `on_invalid` for logging.
    pub fn receive_with(&mut self, mut on_invalid: impl FnMut(&ValidationError)) -> Result<Option<Received<T>>, BusError> {
        loop {
            let sample = self
                .subscriber
                .receive()
                .map_err(|e| BusError::Io { op: "receive", service: T::SERVICE, reason: format!("{e:?}") })?;
            let Some(sample) = sample else { return Ok(None) };
            // Sequence accounting first, so a rejected sample counts as invalid, not also as lost.
            let h = *sample.payload().header();
            let (lost, new_publisher) = self.tracker.observe(h.publisher_id, h.seq);
            self.stats.lost += lost;
            self.stats.publishers_seen += new_publisher as u64;
            if let Err(e) = sample.payload().validate() {
                self.stats.invalid += 1;
                on_invalid(&e);
                continue;
            }
            self.stats.received += 1;
            return Ok(Some(sample));
        }
    }

    /// Next sample in arrival order **without** validation (sequence accounting still runs). For
    /// recorders and transport measurements only; controllers use [`Self::receive`].
    pub fn receive_unvalidated(&mut self) -> Result<Option<Received<T>>, BusError> {
        let sample = self
            .subscriber
            .receive()
            .map_err(|e| BusError::Io { op: "receive", service: T::SERVICE, reason: format!("{e:?}") })?;
        if let Some(s) = &sample {
            let h = *s.payload().header();
            let (lost, new_publisher) = self.tracker.observe(h.publisher_id, h.seq);
            self.stats.lost += lost;
            self.stats.publishers_seen += new_publisher as u64;
            self.stats.received += 1;
        }
        Ok(sample)
    }

    /// Next valid sample in arrival order (invalid ones counted and skipped).
    pub fn receive(&mut self) -> Result<Option<Received<T>>, BusError> {
        self.receive_with(|_| {})
    }

    /// Drain the buffer and return the newest valid sample, if any arrived.
    pub fn latest_with(&mut self, mut on_invalid: impl FnMut(&ValidationError)) -> Result<Option<Received<T>>, BusError> {
        let mut newest = None;
        while let Some(s) = self.receive_with(&mut on_invalid)? {
            newest = Some(s);
        }
        Ok(newest)
    }

    /// Drain the buffer and return the newest valid sample, if any arrived.
    pub fn latest(&mut self) -> Result<Option<Received<T>>, BusError> {
        self.latest_with(|_| {})
    }

    /// Sleep until a publisher notifies or `timeout` passes. Consumes pending notifications.
    pub fn wait(&self, timeout: Duration) -> Result<WaitOutcome, BusError> {
        let mut notified = false;
        match self.listener.timed_wait(|_| notified = true, timeout) {
            Ok(_) => Ok(if notified { WaitOutcome::Notified } else { WaitOutcome::TimedOut }),
            Err(e) => {
                let text = format!("{e:?}");
                if text.contains("Interrupt") {
                    Ok(WaitOutcome::Interrupted)
                } else {
                    Err(BusError::Io { op: "wait", service: T::SERVICE, reason: text })
                }
            }
        }
    }

    /// Whether samples are waiting.
    pub fn has_samples(&self) -> bool {
        self.subscriber.has_samples().unwrap_or(false)
    }

    /// Counters since creation.
    pub fn stats(&self) -> SubscriberStats {
        self.stats
    }

    /// The event listener (for [`crate::wake::wait_any`]).
    pub(crate) fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seq_tracker_counts_gaps_and_restarts() {
        let mut t = SeqTracker::default();
        assert_eq!(t.observe(7, 0), (0, true));
        assert_eq!(t.observe(7, 1), (0, false));
        assert_eq!(t.observe(7, 5), (3, false));
        // A restarted publisher (new id, seq back at 0) is not a loss.
        assert_eq!(t.observe(9, 0), (0, true));
        assert_eq!(t.observe(9, 1), (0, false));
    }
}
