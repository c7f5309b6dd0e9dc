//! The live server: one thread running a single-threaded tokio runtime that accepts clients,
//! drains the loop's queue and fans each message out to the subscribed clients' queues.

use super::client::{self, lock, ClientState, Greeting, Service};
use super::options::{LiveOptions, LOOP_QUEUE};
use super::parameter_service::ParameterService;
use super::protocol::{
    advertise, advertise_solver, channel_id, message_data, server_info, SOLVER_CHANNEL,
};
use super::summary::LiveSummary;
use super::tap::LiveTap;
use super::tuning::{Inbox, Tunables};
use crate::log::{solver_json, CycleRecord, LogLayout, RecordJson, TOPICS};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::net::TcpListener;
use tokio::sync::mpsc;
use tokio_tungstenite::tungstenite::Message;

/// How often the server looks for new records (the loop never wakes it: that would cost the
/// loop a system call).
const POLL: Duration = Duration::from_millis(1);
/// After the run, how long a client that takes nothing keeps its connection before it is cut
/// (its queued messages count as lost); a client that keeps reading gets everything.
const LINGER: Duration = Duration::from_secs(5);
/// Clients served at once; more are refused (their connection closed at once), which bounds
/// the memory and the server thread's time that connections can take.
const MAX_CLIENTS: usize = 8;
/// Kernel send buffer of a client's socket: what a stalled client holds beyond its queue.
const SEND_BUFFER: usize = 64 * 1024;

/// Why the live server did not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address could not be listened on.
    #[error("--live {addr}: cannot listen there: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The OS error.
        source: std::io::Error,
    },
    /// The server's runtime or thread could not start.
    #[error("--live: cannot start the server's {what}: {source}")]
    Start {
        /// `"runtime"` or `"thread"`.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// A channel could not be advertised.
    #[error("--live: cannot advertise {0}")]
    Advertise(String),
}

/// A client the server fans out to.
struct ClientSlot {
    state: Arc<ClientState>,
    /// `None` once the run is over (the client's writer then ends after its last message).
    queue: Option<mpsc::Sender<Message>>,
    /// Its notices (see [`Service::notices`]): where a late advertisement goes.
    notices: mpsc::UnboundedSender<Message>,
    task: tokio::task::JoinHandle<()>,
}

/// What the server thread and the handle share.
struct Shared {
    clients: Mutex<Vec<ClientSlot>>,
    greeting: Arc<Greeting>,
    parameters: Arc<ParameterService>,
    client_backlog: usize,
    stop: AtomicBool,
    /// Cycle records taken from the loop's queue so far.
    taken: AtomicU64,
    /// Whether `/solver` has been advertised: set, under the clients' lock, with the first
    /// record that carries a solve.
    solver_advertised: Arc<AtomicBool>,
}

/// The running live server; [`LiveServer::finish`] ends it and says what it did.
pub struct LiveServer {
    addr: SocketAddr,
    shared: Arc<Shared>,
    dropped: Arc<AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl LiveServer {
    /// Listens on `options.addr` and serves the channels of `layout`, and `tunables` as
    /// parameters unless the options make it read-only; the returned tap is the loop's end of
    /// the record queue, the inbox its end of the parameter changes.
    pub fn start(
        options: &LiveOptions,
        layout: &LogLayout,
        tunables: Option<Tunables>,
    ) -> Result<(Self, LiveTap, Inbox), LiveError> {
        let bind = |source| LiveError::Bind {
            addr: options.addr,
            source,
        };
        let listener = std::net::TcpListener::bind(options.addr).map_err(bind)?;
        let addr = listener.local_addr().map_err(bind)?;
        listener.set_nonblocking(true).map_err(bind)?;
        let start = |what| move |source| LiveError::Start { what, source };
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(start("runtime"))?;
        let listener = {
            let _context = runtime.enter();
            TcpListener::from_std(listener).map_err(bind)?
        };
        let backlog = options.backlog.max(1);
        let (parameters, inbox) = ParameterService::new(tunables, options.read_only);
        let shared = Arc::new(Shared {
            clients: Mutex::new(Vec::new()),
            greeting: Arc::new(Greeting {
                server_info: server_info(&layout.robot, parameters.writable()),
                advertise: advertise(layout, false).map_err(LiveError::Advertise)?,
                advertise_with_solver: advertise(layout, true).map_err(LiveError::Advertise)?,
                solver: advertise_solver(layout).map_err(LiveError::Advertise)?,
            }),
            parameters: Arc::new(parameters),
            // tokio's bound (and memory) cap it; it grows as used, it is not allocated upfront.
            // A cycle gives at most one message per channel and one solve.
            client_backlog: backlog.saturating_mul(TOPICS.len() + 1).min(1 << 24),
            stop: AtomicBool::new(false),
            taken: AtomicU64::new(0),
            solver_advertised: Arc::new(AtomicBool::new(options.solver)),
        });
        let (producer, consumer) = rtrb::RingBuffer::new(LOOP_QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let (s, json) = (shared.clone(), RecordJson::new(layout.clone()));
        let thread = std::thread::Builder::new()
            .name("upright-live".into())
            .spawn(move || runtime.block_on(serve(listener, consumer, json, s)))
            .map_err(start("thread"))?;
        let server = Self {
            addr,
            shared,
            dropped: dropped.clone(),
            thread: Some(thread),
        };
        Ok((server, LiveTap::new(producer, dropped), inbox))
    }

    /// The address it listens on (the port the OS chose for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Cycle records the server has taken from the loop's queue so far.
    pub fn records(&self) -> u64 {
        self.shared.taken.load(Ordering::Acquire)
    }

    /// Blocks until `count` clients have subscribed to a channel, or `stop` is raised (then
    /// `false`).
    pub fn wait_for_clients(&self, count: usize, stop: &AtomicBool) -> bool {
        loop {
            let ready = lock(&self.shared.clients)
                .iter()
                .filter(|c| c.state.has_subscribed())
                .count();
            if ready >= count {
                return true;
            }
            if stop.load(Ordering::Relaxed) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Sends what is queued, lets the clients take it (cutting one that takes nothing for
    /// [`LINGER`]) and reports.
    pub fn finish(mut self) -> LiveSummary {
        self.stop_thread();
        LiveSummary {
            addr: self.addr,
            records: self.records(),
            dropped: self.dropped.load(Ordering::Relaxed),
            clients: lock(&self.shared.clients)
                .iter()
                .map(|c| c.state.report())
                .collect(),
            stop_latched: None,
        }
    }

    fn stop_thread(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop_thread();
    }
}

/// The server thread's body.
async fn serve(
    listener: TcpListener,
    mut records: rtrb::Consumer<CycleRecord>,
    mut json: RecordJson,
    shared: Arc<Shared>,
) {
    let acceptor = tokio::spawn(accept(listener, shared.clone()));
    loop {
        let stopping = shared.stop.load(Ordering::Acquire);
        while let Ok(record) = records.pop() {
            fan_out(&mut json, &record, &shared);
            shared.taken.fetch_add(1, Ordering::Release);
        }
        if stopping {
            break;
        }
        tokio::time::sleep(POLL).await;
    }
    acceptor.abort();
    for slot in lock(&shared.clients).iter_mut() {
        slot.queue = None;
    }
    linger(&shared.clients).await;
}

/// Accepts clients for as long as the run lasts.
async fn accept(listener: TcpListener, shared: Arc<Shared>) {
    loop {
        let (stream, addr) = match listener.accept().await {
            Ok(accepted) => accepted,
            Err(_) => {
                // Out of file descriptors or similar: try again shortly rather than spin.
                tokio::time::sleep(Duration::from_millis(10)).await;
                continue;
            }
        };
        let serving = lock(&shared.clients)
            .iter()
            .filter(|c| !c.task.is_finished())
            .count();
        if serving >= MAX_CLIENTS {
            drop(stream);
            continue;
        }
        let _ = stream.set_nodelay(true);
        let _ = socket2::SockRef::from(&stream).set_send_buffer_size(SEND_BUFFER);
        let state = Arc::new(ClientState::new(addr));
        let (queue, rx) = mpsc::channel(shared.client_backlog);
        let (notices, notices_rx) = mpsc::unbounded_channel();
        // Under the lock fan_out advertises `/solver` under: the client either learns of it in
        // its greeting or, being in the list by then, through its notices; never both.
        let mut clients = lock(&shared.clients);
        let service = Service {
            greeting: shared.greeting.clone(),
            parameters: shared.parameters.clone(),
            solver_known: shared.solver_advertised.load(Ordering::Acquire),
            solver_advertised: shared.solver_advertised.clone(),
            notices: notices.clone(),
        };
        let task = tokio::spawn(client::serve(
            stream,
            state.clone(),
            service,
            rx,
            notices_rx,
        ));
        clients.push(ClientSlot {
            state,
            queue: Some(queue),
            notices,
            task,
        });
    }
}

/// Encodes `record` as the log does and offers each message to every client subscribed to its
/// channel; a full queue loses the message for that client only (counted as offered, never
/// written). With no subscriber nothing is encoded, and the next subscriber's first record
/// carries the current safety state. The first record with a solve advertises `/solver`.
fn fan_out(json: &mut RecordJson, record: &CycleRecord, shared: &Shared) {
    let clients = lock(&shared.clients);
    if record.solver.is_some() && !shared.solver_advertised.load(Ordering::Acquire) {
        shared.solver_advertised.store(true, Ordering::Release);
        for slot in clients.iter() {
            let _ = slot
                .notices
                .send(Message::text(shared.greeting.solver.as_str()));
        }
    }
    if !clients
        .iter()
        .any(|c| c.queue.is_some() && c.state.subscribes())
    {
        json.restart_safety();
        return;
    }
    let offer = |channel: u64, value: &serde_json::Value| {
        let mut payload: Option<Vec<u8>> = None;
        for slot in clients.iter() {
            let (Some(queue), Some(subscription)) =
                (slot.queue.as_ref(), slot.state.subscription(channel))
            else {
                continue;
            };
            let payload =
                payload.get_or_insert_with(|| serde_json::to_vec(value).unwrap_or_default());
            slot.state.count_offered();
            let _ = queue.try_send(message_data(subscription, record.t_ns, payload));
        }
    };
    let _ = json.encode(record, |topic, value| -> Result<(), ()> {
        offer(channel_id(topic), value);
        Ok(())
    });
    if let Some(solve) = &record.solver {
        offer(
            SOLVER_CHANNEL,
            &solver_json(record.t_ns, record.cycle, solve),
        );
    }
}

/// Waits for every client's writer to finish, cutting any that writes nothing for [`LINGER`].
async fn linger(clients: &Mutex<Vec<ClientSlot>>) {
    let mut progress: Vec<(u64, Instant)> = Vec::new();
    loop {
        let mut open = false;
        for (i, slot) in lock(clients).iter().enumerate() {
            if i == progress.len() {
                progress.push((slot.state.written(), Instant::now()));
            }
            if slot.task.is_finished() {
                continue;
            }
            open = true;
            let written = slot.state.written();
            if written != progress[i].0 {
                progress[i] = (written, Instant::now());
            } else if progress[i].1.elapsed() >= LINGER {
                slot.task.abort();
            }
        }
        if !open {
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}
