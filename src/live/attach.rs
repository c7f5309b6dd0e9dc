//! Attaching the live view to a run: start the server on the run's log layout, tee the log's
//! records to it, and wait for the clients asked for before the loop starts.

use super::options::LiveOptions;
use super::server::{LiveError, LiveServer};
use crate::log::LogHandle;
use std::sync::atomic::AtomicBool;

/// Starts the live view of `options` (none without) on `log`'s channels and waits for its
/// clients (`stop` ends the wait); says where it listens on stderr, as `who`.
pub fn attach_live(
    options: Option<&LiveOptions>,
    log: &mut LogHandle,
    stop: &AtomicBool,
    who: &str,
) -> Result<Option<LiveServer>, LiveError> {
    let Some(options) = options else {
        return Ok(None);
    };
    let (server, tap) = LiveServer::start(options, log.layout())?;
    log.set_tee(Box::new(tap));
    let waiting = match options.wait_clients {
        0 => String::new(),
        1 => ", waiting for a client to subscribe".into(),
        n => format!(", waiting for {n} clients to subscribe"),
    };
    eprintln!(
        "{who}: live view on ws://{} (Foxglove WebSocket){waiting}",
        server.addr()
    );
    server.wait_for_clients(options.wait_clients, stop);
    Ok(Some(server))
}
