//! The loop's end of the live view: a bounded lock-free queue it pushes into, never waiting.

use crate::log::{CycleRecord, RecordTee};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Hands cycle records to the live server's thread; a full queue drops the record and counts
/// it (the server is behind: the loop does not wait for it).
pub struct LiveTap {
    producer: rtrb::Producer<CycleRecord>,
    dropped: Arc<AtomicU64>,
}

impl LiveTap {
    pub(crate) fn new(producer: rtrb::Producer<CycleRecord>, dropped: Arc<AtomicU64>) -> Self {
        Self { producer, dropped }
    }
}

impl RecordTee for LiveTap {
    fn offer(&mut self, record: &CycleRecord) {
        if self.producer.push(*record).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}
