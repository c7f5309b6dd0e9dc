//! Opening a node's Zenoh session, and what both ends share: error wrapping, QoS, and waiting
//! until a publisher reaches its peer's subscriber.

use super::options::ZenohEndpoints;
use crate::transport::link::TransportError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// Wraps a Zenoh error with what was being done.
pub(crate) fn zerr(what: &'static str) -> impl Fn(zenoh::Error) -> TransportError {
    move |e| TransportError {
        engine: "zenoh",
        what,
        message: e.to_string(),
    }
}

/// Opens a session on `endpoints` (checked first: no socket is opened for a refused one).
pub(crate) fn open(endpoints: &ZenohEndpoints) -> Result<zenoh::Session, TransportError> {
    let config = endpoints.config()?;
    zenoh::open(config).wait().map_err(|e| TransportError {
        engine: "zenoh",
        what: "open",
        message: format!(
            "{e} (listen {:?}, connect {:?}; is another node listening there?)",
            endpoints.listen, endpoints.connect
        ),
    })
}

/// A publisher of the loop's messages: `priority`, sent at once (no batching), and with
/// `Drop` dropped rather than queued when the link is congested, so the loop never waits on
/// the network (a dropped message is a missed cycle, which the command watchdog handles); with
/// `Block` it waits for room (lockstep, where every state must arrive and the loop waits for
/// its answer anyway).
pub(crate) fn loop_publisher(
    session: &zenoh::Session,
    key: String,
    what: &'static str,
    priority: Priority,
    congestion: CongestionControl,
) -> Result<Publisher<'static>, TransportError> {
    session
        .declare_publisher(key)
        .priority(priority)
        .congestion_control(congestion)
        .express(true)
        .encoding(zenoh::bytes::Encoding::ZENOH_BYTES)
        .wait()
        .map_err(zerr(what))
}

/// Waits until `publisher` has a matching subscriber (the peer's declaration has arrived), so
/// that nothing the loop sends next is routed nowhere; gives up at `timeout` or on `stop`.
pub(crate) fn wait_matching(
    publisher: &Publisher<'static>,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<bool, TransportError> {
    let until = Instant::now() + timeout;
    loop {
        let status = publisher
            .matching_status()
            .wait()
            .map_err(zerr("matching status"))?;
        if status.matching() {
            return Ok(true);
        }
        if Instant::now() >= until || stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
