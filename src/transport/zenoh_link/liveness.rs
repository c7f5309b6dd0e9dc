//! Which peers' liveliness tokens are declared, from a liveliness subscriber with history.
//!
//! Zenoh undeclares a peer's tokens as soon as its session ends: the process closed it, or its
//! TCP connection dropped (a killed process), or its lease expired (a silent network). No
//! timeout of ours is involved in the first two.

use super::session::zerr;
use crate::transport::link::TransportError;
use std::collections::HashMap;
use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

/// Token changes queued before they are read: they are rare (one per peer arriving or leaving)
/// and a full queue would hold up Zenoh's receiving thread, so the queue is generous.
const QUEUE: usize = 1024;

/// The tokens seen on a key expression, and whether each is still declared.
pub struct Liveness {
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
    tokens: HashMap<String, bool>,
}

impl Liveness {
    /// Watches the tokens matching `key_expr`, those already declared included.
    pub fn watch(session: &zenoh::Session, key_expr: String) -> Result<Self, TransportError> {
        let subscriber = session
            .liveliness()
            .declare_subscriber(key_expr)
            .history(true)
            .with(FifoChannel::new(QUEUE))
            .wait()
            .map_err(zerr("liveliness subscriber"))?;
        Ok(Self {
            subscriber,
            tokens: HashMap::new(),
        })
    }

    /// Takes the changes that arrived.
    fn update(&mut self) {
        while let Ok(Some(sample)) = self.subscriber.try_recv() {
            let alive = sample.kind() == SampleKind::Put;
            self.tokens.insert(sample.key_expr().to_string(), alive);
        }
    }

    /// `Some(true)` while `key`'s token is declared, `Some(false)` once it was undeclared,
    /// `None` if it has not been seen.
    pub fn state(&mut self, key: &str) -> Option<bool> {
        self.update();
        self.tokens.get(key).copied()
    }

    /// The keys whose tokens are declared now, sorted.
    pub fn declared(&mut self) -> Vec<String> {
        self.update();
        let mut keys: Vec<String> = self
            .tokens
            .iter()
            .filter(|(_, alive)| **alive)
            .map(|(k, _)| k.clone())
            .collect();
        keys.sort();
        keys
    }
}
