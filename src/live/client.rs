//! One live client: the handshake, its subscriptions and parameter requests, and the writer
//! that empties its own bounded queue (and its replies) into its socket.

use super::parameter_service::ParameterService;
use super::protocol::{request, Request, SUBPROTOCOL};
use super::summary::ClientReport;
use crate::log::TOPICS;
use futures_util::{SinkExt, StreamExt};
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use tokio::net::TcpStream;
use tokio::sync::mpsc;
use tokio_tungstenite::tungstenite::handshake::server::{ErrorResponse, Request as Http, Response};
use tokio_tungstenite::tungstenite::http::{HeaderValue, StatusCode};
use tokio_tungstenite::tungstenite::protocol::WebSocketConfig;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::WebSocketStream;

/// Bytes the websocket gathers before writing to the socket.
const WRITE_BUFFER: usize = 16 * 1024;

/// What the server sends every client on arrival.
pub(crate) struct Greeting {
    /// The `serverInfo` message.
    pub(crate) server_info: String,
    /// The `advertise` message of the per-cycle channels.
    pub(crate) advertise: String,
    /// The same with `/solver`: the greeting once the run has solved (or is known to solve).
    pub(crate) advertise_with_solver: String,
    /// The `advertise` message of `/solver` alone, sent to the clients there when the run
    /// first solves (an LQR run never).
    pub(crate) solver: String,
}

/// What the server and a client's task share about that client.
pub(crate) struct ClientState {
    addr: SocketAddr,
    /// Channel id -> the client's subscription id.
    subscriptions: Mutex<HashMap<u64, u32>>,
    subscribed: AtomicBool,
    offered: AtomicU64,
    written: AtomicU64,
}

impl ClientState {
    /// A client at `addr` that has subscribed to nothing yet.
    pub(crate) fn new(addr: SocketAddr) -> Self {
        Self {
            addr,
            subscriptions: Mutex::new(HashMap::new()),
            subscribed: AtomicBool::new(false),
            offered: AtomicU64::new(0),
            written: AtomicU64::new(0),
        }
    }

    /// The client's subscription to `channel`, if it has one.
    pub(crate) fn subscription(&self, channel: u64) -> Option<u32> {
        lock(&self.subscriptions).get(&channel).copied()
    }

    /// Whether the client is subscribed to a channel now.
    pub(crate) fn subscribes(&self) -> bool {
        !lock(&self.subscriptions).is_empty()
    }

    /// Whether the client has ever subscribed to a channel.
    pub(crate) fn has_subscribed(&self) -> bool {
        self.subscribed.load(Ordering::Acquire)
    }

    /// One more message of its subscriptions was there for it.
    pub(crate) fn count_offered(&self) {
        self.offered.fetch_add(1, Ordering::Relaxed);
    }

    /// Messages written to its socket so far.
    pub(crate) fn written(&self) -> u64 {
        self.written.load(Ordering::Relaxed)
    }

    /// Its deliveries so far.
    pub(crate) fn report(&self) -> ClientReport {
        ClientReport {
            addr: self.addr,
            offered: self.offered.load(Ordering::Relaxed),
            written: self.written(),
        }
    }

    fn subscribe(&self, list: &[(u32, u64)], channels: u64) {
        let mut subs = lock(&self.subscriptions);
        for &(id, channel) in list.iter().filter(|(_, c)| (1..=channels).contains(c)) {
            subs.insert(channel, id);
        }
        drop(subs);
        self.subscribed.store(true, Ordering::Release);
    }

    fn unsubscribe(&self, ids: &[u32]) {
        lock(&self.subscriptions).retain(|_, id| !ids.contains(id));
    }

    fn leave(&self) {
        lock(&self.subscriptions).clear();
    }
}

/// Locks `m`, also after a panic elsewhere (the data are counters and maps, always whole).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// What a client's task serves besides its queue.
pub(crate) struct Service {
    /// The greeting.
    pub(crate) greeting: Arc<Greeting>,
    /// The run's parameters.
    pub(crate) parameters: Arc<ParameterService>,
    /// Whether `/solver` was advertised before this client came (its greeting then says so;
    /// otherwise the server sends the advertisement through the client's notices when the
    /// first solve comes).
    pub(crate) solver_known: bool,
    /// Whether `/solver` is advertised now (it may be subscribed to from then on).
    pub(crate) solver_advertised: Arc<AtomicBool>,
    /// The client's notices: replies to its requests and the server's late advertisements,
    /// written before queued data and not counted as data.
    pub(crate) notices: mpsc::UnboundedSender<Message>,
}

impl Service {
    /// Channels a client may subscribe to now (ids 1 to this).
    fn channels(&self) -> u64 {
        let solver = self.solver_advertised.load(Ordering::Acquire);
        TOPICS.len() as u64 + u64::from(solver)
    }
}

/// Serves one client until it leaves or its queue is closed and written out.
pub(crate) async fn serve(
    stream: TcpStream,
    state: Arc<ClientState>,
    service: Service,
    queue: mpsc::Receiver<Message>,
    notices: mpsc::UnboundedReceiver<Message>,
) {
    // A small write buffer: what a cut-off client leaves unsent there is counted as written.
    let config = WebSocketConfig::default().write_buffer_size(WRITE_BUFFER);
    if let Ok(ws) =
        tokio_tungstenite::accept_hdr_async_with_config(stream, negotiate, Some(config)).await
    {
        converse(ws, &state, &service, queue, notices).await;
    }
    state.leave();
}

async fn converse(
    ws: WebSocketStream<TcpStream>,
    state: &ClientState,
    service: &Service,
    queue: mpsc::Receiver<Message>,
    notices: mpsc::UnboundedReceiver<Message>,
) {
    let (mut sink, mut source) = ws.split();
    let greeting = &service.greeting;
    // One advertisement: a client such as `upright monitor` subscribes to what it names
    // before the loop it holds starts.
    let advertise = match service.solver_known {
        true => &greeting.advertise_with_solver,
        false => &greeting.advertise,
    };
    for text in [&greeting.server_info, advertise] {
        if sink.send(Message::text(text.as_str())).await.is_err() {
            return;
        }
    }
    let written_out = tokio::select! {
        () = write_queue(&mut sink, queue, notices, state) => true,
        () = read_requests(&mut source, state, service) => false,
    };
    if written_out {
        let _ = sink.close().await;
    }
}

/// Writes queued messages and replies, flushing whenever both are empty; counts each queued
/// message handed to the connection (the websocket writes its buffer out before taking more
/// than [`WRITE_BUFFER`]).
async fn write_queue<S>(
    sink: &mut S,
    mut queue: mpsc::Receiver<Message>,
    mut replies: mpsc::UnboundedReceiver<Message>,
    state: &ClientState,
) where
    S: futures_util::Sink<Message> + Unpin,
{
    loop {
        let (message, counted) = tokio::select! {
            biased;
            Some(reply) = replies.recv() => (reply, false),
            data = queue.recv() => match data {
                Some(message) => (message, true),
                None => break,
            },
        };
        if sink.feed(message).await.is_err() {
            return;
        }
        if counted {
            state.written.fetch_add(1, Ordering::Relaxed);
        }
        if queue.is_empty() && replies.is_empty() && sink.flush().await.is_err() {
            return;
        }
    }
    let _ = sink.flush().await;
}

/// Reads subscriptions and parameter requests until the client leaves (answering the latter
/// through its notices); anything else is ignored.
async fn read_requests<S>(source: &mut S, state: &ClientState, service: &Service)
where
    S: futures_util::Stream<Item = Result<Message, tokio_tungstenite::tungstenite::Error>> + Unpin,
{
    let source_name = state.addr.to_string();
    while let Some(Ok(message)) = source.next().await {
        if message.is_close() {
            return;
        }
        let reply = match request(&message) {
            Request::Subscribe(list) => {
                state.subscribe(&list, service.channels());
                None
            }
            Request::Unsubscribe(ids) => {
                state.unsubscribe(&ids);
                None
            }
            Request::GetParameters(names, id) => Some(service.parameters.get(&names, id)),
            Request::SetParameters(values, id) => {
                Some(service.parameters.set(&values, id, &source_name))
            }
            Request::Other => None,
        };
        if let Some(reply) = reply {
            let _ = service.notices.send(reply);
        }
    }
}

/// Accepts the handshake of a client that offers the Foxglove subprotocol, and names it in the
/// response; refuses any other with 400 saying why.
#[allow(clippy::result_large_err)]
fn negotiate(request: &Http, mut response: Response) -> Result<Response, ErrorResponse> {
    let offered = request
        .headers()
        .get_all("sec-websocket-protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == SUBPROTOCOL);
    if !offered {
        let mut refusal = ErrorResponse::new(Some(format!(
            "this server speaks the {SUBPROTOCOL} subprotocol only"
        )));
        *refusal.status_mut() = StatusCode::BAD_REQUEST;
        return Err(refusal);
    }
    response.headers_mut().insert(
        "sec-websocket-protocol",
        HeaderValue::from_static(SUBPROTOCOL),
    );
    Ok(response)
}
