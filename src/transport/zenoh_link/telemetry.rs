//! The hardware node's telemetry: the logged channels of every `every`th cycle (and of every
//! cycle whose safety state changed) published under `upright/<robot>/<channel>` as the same
//! JSON the MCAP log holds, by a thread of its own; a run whose controller solves also puts
//! each published cycle's solve on `upright/<robot>/solver`.
//!
//! The loop only pushes the cycle's record into a bounded lock-free queue; a full queue drops
//! the record and counts it. The thread encodes and publishes at low priority, dropped rather
//! than queued when the network is congested: a slow watcher never slows the loop.

use super::keys;
use super::session::zerr;
use crate::log::channels::{RecordJson, TOPICS};
use crate::log::{solver_json, CycleRecord, LogLayout, SOLVER_TOPIC};
use crate::transport::link::TransportError;
use crate::transport::services::check_session_name_for;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// Records the loop may queue ahead of the telemetry thread.
const QUEUE: usize = 1024;
/// The most cycles between two published records (`every`).
pub const MAX_EVERY: u64 = 1_000_000;

/// What to publish.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TelemetryOptions {
    /// The robot's name: the second chunk of every key.
    pub robot: String,
    /// Publish every `every`th cycle (1: all), 1 to [`MAX_EVERY`].
    pub every: u64,
    /// Hold the hardware node before its loop starts until every channel has a subscriber
    /// (a watcher that must see the run from its first cycle), at most its connect timeout.
    pub wait_for_watchers: bool,
}

/// What the telemetry did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TelemetrySummary {
    /// Records the loop queued (after decimation).
    pub queued: u64,
    /// Records dropped because the queue was full.
    pub dropped: u64,
    /// Messages put on the network.
    pub published: u64,
}

impl std::fmt::Display for TelemetrySummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} records queued, {} dropped (queue full), {} messages published",
            self.queued, self.dropped, self.published
        )
    }
}

/// The running telemetry: the loop's end of the queue and the publishing thread.
pub struct Telemetry {
    producer: rtrb::Producer<CycleRecord>,
    every: u64,
    last_trip: Option<Option<upright_core::TripReason>>,
    queued: u64,
    dropped: u64,
    published: Arc<AtomicU64>,
    publishers: Arc<Publishers>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Undeclared once the thread has put its last message: a watcher's sign the run ended.
    token: Option<LivelinessToken>,
}

impl Telemetry {
    /// Declares the channels' publishers on `session` and starts the thread.
    pub fn start(
        session: &zenoh::Session,
        options: &TelemetryOptions,
        layout: &LogLayout,
    ) -> Result<Self, TransportError> {
        check_session_name_for("zenoh", &options.robot).map_err(|e| TransportError {
            what: "telemetry robot name",
            ..e
        })?;
        if !(1..=MAX_EVERY).contains(&options.every) {
            return Err(TransportError {
                engine: "zenoh",
                what: "telemetry decimation",
                message: format!("{}: expected 1 to {MAX_EVERY} cycles", options.every),
            });
        }
        let publisher =
            |topic| telemetry_publisher(session, keys::telemetry(&options.robot, topic));
        let publishers = Arc::new(Publishers {
            cycle: TOPICS
                .iter()
                .map(|t| publisher(t))
                .collect::<Result<_, _>>()?,
            solver: publisher(SOLVER_TOPIC)?,
        });
        let (producer, consumer) = rtrb::RingBuffer::new(QUEUE);
        let stop = Arc::new(AtomicBool::new(false));
        let published = Arc::new(AtomicU64::new(0));
        let (s, p, json, ports) = (
            stop.clone(),
            published.clone(),
            RecordJson::new(layout.clone()),
            publishers.clone(),
        );
        let thread = std::thread::Builder::new()
            .name("upright-telemetry".into())
            .spawn(move || publish(consumer, json, &ports, &s, &p))
            .map_err(|e| TransportError {
                engine: "zenoh",
                what: "telemetry thread",
                message: e.to_string(),
            })?;
        let token = session
            .liveliness()
            .declare_token(keys::telemetry_token(&options.robot, options.every))
            .wait()
            .map_err(zerr("telemetry token"))?;
        Ok(Self {
            producer,
            every: options.every,
            last_trip: None,
            queued: 0,
            dropped: 0,
            published,
            publishers,
            stop,
            thread: Some(thread),
            token: Some(token),
        })
    }

    /// Whether every per-cycle channel has a subscriber somewhere on the network (`/solver`
    /// is not waited for: an LQR run never publishes it).
    pub fn watched(&self) -> bool {
        self.publishers.cycle.iter().all(|p| {
            p.matching_status()
                .wait()
                .is_ok_and(|status| status.matching())
        })
    }

    /// Queues `record` if it is one to publish; never waits.
    pub fn offer(&mut self, record: &CycleRecord) {
        let changed = self.last_trip != Some(record.trip);
        if record.cycle % self.every != 0 && !changed {
            return;
        }
        self.last_trip = Some(record.trip);
        match self.producer.push(*record) {
            Ok(()) => self.queued += 1,
            Err(_) => self.dropped += 1,
        }
    }

    /// Publishes what is queued, ends the thread, and says what it did.
    pub fn finish(mut self) -> TelemetrySummary {
        self.stop_thread();
        TelemetrySummary {
            queued: self.queued,
            dropped: self.dropped,
            published: self.published.load(Ordering::Acquire),
        }
    }

    fn stop_thread(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        drop(self.token.take());
    }
}

impl Drop for Telemetry {
    fn drop(&mut self) {
        self.stop_thread();
    }
}

/// The publishers: one per per-cycle channel, in [`TOPICS`] order, and `/solver`'s, which only a
/// run whose controller solves puts on.
struct Publishers {
    cycle: Vec<Publisher<'static>>,
    solver: Publisher<'static>,
}

impl Publishers {
    /// Puts `value` on `publisher`, counting it in `published` if the network took it.
    fn put(publisher: &Publisher<'static>, value: &serde_json::Value, published: &AtomicU64) {
        let Ok(bytes) = serde_json::to_vec(value) else {
            return;
        };
        if publisher.put(bytes).wait().is_ok() {
            published.fetch_add(1, Ordering::Release);
        }
    }
}

fn telemetry_publisher(
    session: &zenoh::Session,
    key: String,
) -> Result<Publisher<'static>, TransportError> {
    session
        .declare_publisher(key)
        .priority(Priority::DataLow)
        .congestion_control(CongestionControl::Drop)
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
        .map_err(zerr("telemetry publisher"))
}

/// The thread's body: encode and put each queued record until stopped, then the rest.
fn publish(
    mut records: rtrb::Consumer<CycleRecord>,
    mut json: RecordJson,
    publishers: &Publishers,
    stop: &AtomicBool,
    published: &AtomicU64,
) {
    loop {
        let stopping = stop.load(Ordering::Acquire);
        while let Ok(record) = records.pop() {
            let _ = json.encode(&record, |i, value| -> Result<(), ()> {
                Publishers::put(&publishers.cycle[i], value, published);
                Ok(())
            });
            if let Some(solve) = &record.solver {
                let value = solver_json(record.t_ns, record.cycle, solve);
                Publishers::put(&publishers.solver, &value, published);
            }
        }
        if stopping {
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
