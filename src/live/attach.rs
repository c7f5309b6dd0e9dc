//! Attaching the live view to a run: start the server on the run's log layout, tee the log's
//! records to it, and wait for the clients asked for before the loop starts.

use super::options::LiveOptions;
use super::server::{LiveError, LiveServer};
use super::tuning::{Inbox, Tunables};
use crate::log::LogHandle;
use std::sync::atomic::AtomicBool;

/// Starts the live view of `options` (none without) on `log`'s channels and waits for its
/// clients (`stop` ends the wait); says where it listens on stderr, as `who`. Nothing is
/// tunable but the stop latch, which this caller does not take: see [`attach_live_tuned`].
pub fn attach_live(
    options: Option<&LiveOptions>,
    log: &mut LogHandle,
    stop: &AtomicBool,
    who: &str,
) -> Result<Option<LiveServer>, LiveError> {
    let read_only = options.map(|o| LiveOptions {
        read_only: true,
        ..*o
    });
    let live = attach_live_tuned(read_only.as_ref(), log, stop, who, None)?;
    Ok(live.map(|(server, _)| server))
}

/// [`attach_live`] offering `tunables` (and the stop latch) as parameters: the inbox is the
/// loop's end of the changes (see [`super::LiveTuned`]).
pub fn attach_live_tuned(
    options: Option<&LiveOptions>,
    log: &mut LogHandle,
    stop: &AtomicBool,
    who: &str,
    tunables: Option<Tunables>,
) -> Result<Option<(LiveServer, Inbox)>, LiveError> {
    let Some(options) = options else {
        return Ok(None);
    };
    let (server, tap, inbox) = LiveServer::start(options, log.layout(), tunables)?;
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
    Ok(Some((server, inbox)))
}
