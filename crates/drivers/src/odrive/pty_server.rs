//! Serves [`EmulatedOdrive`]s over pseudo-terminals with stream framing, so that any client
//! that opens a serial port (this crate's [`SerialTransport`], pyserial and the `odrive==0.4.12`
//! fibre client, a terminal program) talks to the emulator on real bytes.
//!
//! Each device gets its own pty in raw mode. One background thread polls all of them, feeds
//! what arrives to the device's stream decoder, writes the framed responses back at once, and
//! advances the devices' clocks in real time (so the watchdog runs as on hardware). The server
//! keeps each pty's slave side open itself, so clients may open and close the path at will.
//! A client that stops reading cannot block the server: output the pty will not take within
//! [`WRITE_STALL_LIMIT`] is dropped and counted, as a UART would lose it.
//!
//! A [`ServeHook`] ([`PtyServer::spawn_with_hook`]) runs in the serving thread after each
//! chunk of input a device handled and before its responses go out: a physics simulation
//! coupled to the devices steps there, in lockstep with the host's requests.
//!
//! [`SerialTransport`]: super::serial_transport::SerialTransport

use std::fs::File;
use std::io::{ErrorKind, Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nix::errno::Errno;
use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};

use super::device::EmulatedOdrive;
use super::error::OdriveError;

/// How often the serving thread wakes without traffic, to see the stop flag and run the clocks.
pub const IDLE_WAKE: Duration = Duration::from_millis(5);
/// How long a response may wait for room in the pty before it is dropped.
pub const WRITE_STALL_LIMIT: Duration = Duration::from_millis(50);
/// Bytes read from a pty at once.
const READ_CHUNK: usize = 4096;

/// An emulated device shared between the serving thread and the caller (e.g. a simulation
/// that sets encoders and reads the commanded current while a client talks to the device).
pub type SharedOdrive = Arc<Mutex<EmulatedOdrive>>;

/// Locks a shared device. The device is plain data that every operation leaves consistent,
/// so a panic elsewhere while it was locked does not make it unusable.
pub fn lock_device(device: &SharedOdrive) -> MutexGuard<'_, EmulatedOdrive> {
    device.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Code run in the serving thread after a device handled input, before its responses are
/// written back (so whatever it changes is what the host's next request sees).
pub trait ServeHook: Send {
    /// Device `index` (of `devices`, in spawn order) handled `input` (raw stream bytes, which
    /// may hold several requests or part of one). No device is locked during the call.
    fn after_input(&mut self, index: usize, input: &[u8], devices: &[SharedOdrive]);
}

/// The hook of [`PtyServer::spawn`]: nothing.
struct NoHook;

impl ServeHook for NoHook {
    fn after_input(&mut self, _: usize, _: &[u8], _: &[SharedOdrive]) {}
}

/// Traffic counters of a server, summed over its ptys.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PtyServerStats {
    /// Bytes received from clients.
    pub bytes_received: u64,
    /// Bytes of responses written to clients.
    pub bytes_sent: u64,
    /// Bytes of responses dropped because no client read them.
    pub bytes_dropped: u64,
}

impl std::fmt::Display for PtyServerStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} bytes received, {} response bytes sent, {} response bytes not read by any client",
            self.bytes_received, self.bytes_sent, self.bytes_dropped
        )
    }
}

/// One served pty.
#[derive(Debug)]
struct Port {
    path: PathBuf,
    link: Option<PathBuf>,
    device: SharedOdrive,
}

/// The pty ends the serving thread owns.
struct Endpoint {
    master: File,
    /// Held open so the pty stays usable while no client has it open.
    _slave: OwnedFd,
    device: SharedOdrive,
}

/// A running emulator: one pty per device, served until [`PtyServer::stop`] or drop.
#[derive(Debug)]
pub struct PtyServer {
    ports: Vec<Port>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<PtyServerStats, OdriveError>>>,
}

impl PtyServer {
    /// Opens a pty per device and starts serving them. `links[i]`, where given, is created as
    /// a symbolic link to device `i`'s pty (an existing symbolic link there is replaced).
    pub fn spawn(devices: Vec<EmulatedOdrive>, links: &[PathBuf]) -> Result<Self, OdriveError> {
        Self::spawn_with_hook(devices, links, Box::new(NoHook))
    }

    /// [`PtyServer::spawn`] with `hook` run after each chunk of input a device handled.
    pub fn spawn_with_hook(
        devices: Vec<EmulatedOdrive>,
        links: &[PathBuf],
        mut hook: Box<dyn ServeHook>,
    ) -> Result<Self, OdriveError> {
        let mut ports = Vec::with_capacity(devices.len());
        let mut endpoints = Vec::with_capacity(devices.len());
        let mut links = links.iter();
        for device in devices {
            let (master, slave, path) = open_raw_pty()?;
            let device = Arc::new(Mutex::new(device));
            let link = links.next().cloned();
            let port = Port {
                path,
                link: None,
                device: Arc::clone(&device),
            };
            ports.push(port);
            if let (Some(link), Some(port)) = (link, ports.last_mut()) {
                if let Err(error) = create_link(&port.path, &link) {
                    remove_links(&mut ports);
                    return Err(error);
                }
                port.link = Some(link);
            }
            endpoints.push(Endpoint {
                master,
                _slave: slave,
                device,
            });
        }
        let stop = Arc::new(AtomicBool::new(false));
        let thread_stop = Arc::clone(&stop);
        let spawned = std::thread::Builder::new()
            .name("odrive-pty".to_owned())
            .spawn(move || serve(&mut endpoints, &thread_stop, hook.as_mut()));
        let thread = match spawned {
            Ok(thread) => thread,
            Err(error) => {
                remove_links(&mut ports);
                return Err(pty_error("spawn serving thread", &error));
            }
        };
        Ok(Self {
            ports,
            stop,
            thread: Some(thread),
        })
    }

    /// Number of ptys served.
    pub fn len(&self) -> usize {
        self.ports.len()
    }

    /// Whether no device is served.
    pub fn is_empty(&self) -> bool {
        self.ports.is_empty()
    }

    /// The pty path of device `index` (e.g. `/dev/pts/3`).
    pub fn path(&self, index: usize) -> Option<&Path> {
        self.ports.get(index).map(|port| port.path.as_path())
    }

    /// The link created for device `index`, if any.
    pub fn link(&self, index: usize) -> Option<&Path> {
        self.ports.get(index)?.link.as_deref()
    }

    /// Device `index`, to drive it (encoders, time) or inspect it while it is served.
    pub fn device(&self, index: usize) -> Option<SharedOdrive> {
        self.ports.get(index).map(|port| Arc::clone(&port.device))
    }

    /// Whether the serving thread is still running (it ends on stop or on a pty error).
    pub fn is_running(&self) -> bool {
        self.thread
            .as_ref()
            .is_some_and(|thread| !thread.is_finished())
    }

    /// Stops serving, removes the links, and returns the traffic counters, or the error that
    /// ended the serving thread.
    pub fn stop(mut self) -> Result<PtyServerStats, OdriveError> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Result<PtyServerStats, OdriveError> {
        self.stop.store(true, Ordering::Release);
        let result = match self.thread.take() {
            Some(thread) => thread.join().unwrap_or_else(|_| {
                Err(OdriveError::Pty {
                    operation: "serve",
                    message: "serving thread panicked".to_owned(),
                })
            }),
            None => Ok(PtyServerStats::default()),
        };
        remove_links(&mut self.ports);
        result
    }
}

/// Removes the links the ports created. One already gone is fine; one that cannot be removed
/// is left behind, but serving has ended either way, so it is not an error of the stop.
fn remove_links(ports: &mut [Port]) {
    for port in ports {
        if let Some(link) = port.link.take() {
            let _ = std::fs::remove_file(link);
        }
    }
}

impl Drop for PtyServer {
    fn drop(&mut self) {
        // Errors of a server that is dropped rather than stopped have nobody to go to.
        let _ = self.shutdown();
    }
}

/// A raw pseudo-terminal for a plain byte stream (e.g. an emulated MoCap radio): the caller
/// writes to `master` (non-blocking), a client opens `path` as a serial port.
#[derive(Debug)]
pub struct StreamPty {
    /// The master side, non-blocking.
    pub master: File,
    /// The slave side, held open so the pty stays usable while no client has it open.
    pub slave: OwnedFd,
    /// The slave's path.
    pub path: PathBuf,
}

impl StreamPty {
    /// Opens a pty in raw mode.
    pub fn open() -> Result<Self, OdriveError> {
        let (master, slave, path) = open_raw_pty()?;
        Ok(Self {
            master,
            slave,
            path,
        })
    }
}

/// Opens a pty, puts it in raw mode, makes the master non-blocking.
fn open_raw_pty() -> Result<(File, OwnedFd, PathBuf), OdriveError> {
    let pty = nix::pty::openpty(None, None).map_err(|error| pty_error("openpty", &error))?;
    let mut termios = tcgetattr(&pty.slave).map_err(|error| pty_error("tcgetattr", &error))?;
    cfmakeraw(&mut termios);
    tcsetattr(&pty.slave, SetArg::TCSANOW, &termios)
        .map_err(|error| pty_error("tcsetattr raw", &error))?;
    fcntl(&pty.master, FcntlArg::F_SETFL(OFlag::O_NONBLOCK))
        .map_err(|error| pty_error("set master non-blocking", &error))?;
    let path = nix::unistd::ttyname(&pty.slave).map_err(|error| pty_error("ttyname", &error))?;
    Ok((File::from(pty.master), pty.slave, path))
}

fn create_link(target: &Path, link: &Path) -> Result<(), OdriveError> {
    let link_error = |error: std::io::Error| OdriveError::Pty {
        operation: "create link",
        message: format!("{}: {error}", link.display()),
    };
    if let Ok(metadata) = std::fs::symlink_metadata(link) {
        if !metadata.file_type().is_symlink() {
            return Err(link_error(std::io::Error::new(
                ErrorKind::AlreadyExists,
                "exists and is not a symbolic link",
            )));
        }
        std::fs::remove_file(link).map_err(link_error)?;
    }
    std::os::unix::fs::symlink(target, link).map_err(link_error)
}

/// The serving loop: returns when `stop` is set, or on an error of `poll`.
fn serve(
    endpoints: &mut [Endpoint],
    stop: &AtomicBool,
    hook: &mut dyn ServeHook,
) -> Result<PtyServerStats, OdriveError> {
    let devices: Vec<SharedOdrive> = endpoints
        .iter()
        .map(|endpoint| Arc::clone(&endpoint.device))
        .collect();
    let mut stats = PtyServerStats::default();
    let mut buf = vec![0u8; READ_CHUNK];
    let mut ready = vec![false; endpoints.len()];
    let mut clock = Instant::now();
    let idle = PollTimeout::try_from(IDLE_WAKE).unwrap_or(PollTimeout::ZERO);
    while !stop.load(Ordering::Acquire) {
        wait_readable(endpoints, idle, &mut ready)?;
        let now = Instant::now();
        let dt = now.duration_since(clock).as_secs_f32();
        clock = now;
        for (index, (endpoint, &is_ready)) in endpoints.iter_mut().zip(&ready).enumerate() {
            lock_device(&endpoint.device).advance(dt);
            if is_ready {
                let mut after = |input: &[u8]| hook.after_input(index, input, &devices);
                serve_input(endpoint, &mut buf, &mut stats, &mut after);
            }
        }
    }
    Ok(stats)
}

/// Polls every master for input; `ready[i]` tells whether master `i` has some.
fn wait_readable(
    endpoints: &[Endpoint],
    timeout: PollTimeout,
    ready: &mut [bool],
) -> Result<(), OdriveError> {
    let mut fds: Vec<PollFd<'_>> = endpoints
        .iter()
        .map(|endpoint| PollFd::new(endpoint.master.as_fd(), PollFlags::POLLIN))
        .collect();
    ready.fill(false);
    match poll(&mut fds, timeout) {
        Ok(_) => {}
        Err(Errno::EINTR) => return Ok(()),
        Err(error) => return Err(pty_error("poll", &error)),
    }
    for (flag, fd) in ready.iter_mut().zip(&fds) {
        *flag = fd
            .revents()
            .is_some_and(|events| events.contains(PollFlags::POLLIN));
    }
    Ok(())
}

/// Reads what one pty has, hands it to the device, writes the responses back.
fn serve_input(
    endpoint: &mut Endpoint,
    buf: &mut [u8],
    stats: &mut PtyServerStats,
    after: &mut dyn FnMut(&[u8]),
) {
    loop {
        let received = match endpoint.master.read(buf) {
            Ok(0) => return,
            Ok(received) => received,
            Err(error) if error.kind() == ErrorKind::Interrupted => continue,
            // WouldBlock: drained. EIO: no client has the slave open right now.
            Err(_) => return,
        };
        stats.bytes_received += received as u64;
        let response = lock_device(&endpoint.device)
            .handle_stream_bytes(buf.get(..received).unwrap_or_default());
        after(buf.get(..received).unwrap_or_default());
        let sent = write_within(&mut endpoint.master, &response, WRITE_STALL_LIMIT);
        stats.bytes_sent += sent as u64;
        stats.bytes_dropped += (response.len() - sent) as u64;
        if received < buf.len() {
            return;
        }
    }
}

/// Writes as much of `bytes` as the pty takes within `limit`; returns how much it took.
fn write_within(master: &mut File, bytes: &[u8], limit: Duration) -> usize {
    let deadline = Instant::now() + limit;
    let mut written = 0;
    while let Some(rest) = bytes.get(written..).filter(|rest| !rest.is_empty()) {
        match master.write(rest) {
            Ok(0) => return written,
            Ok(count) => written += count,
            Err(error) if error.kind() == ErrorKind::Interrupted => {}
            Err(error) if error.kind() == ErrorKind::WouldBlock => {
                let remaining = deadline.saturating_duration_since(Instant::now());
                if remaining.is_zero() || !wait_writable(master, remaining) {
                    return written;
                }
            }
            Err(_) => return written,
        }
    }
    written
}

fn wait_writable(master: &File, timeout: Duration) -> bool {
    let timeout = PollTimeout::try_from(timeout).unwrap_or(PollTimeout::ZERO);
    let mut fds = [PollFd::new(master.as_fd(), PollFlags::POLLOUT)];
    matches!(poll(&mut fds, timeout), Ok(count) if count > 0)
}

fn pty_error(operation: &'static str, error: &dyn std::fmt::Display) -> OdriveError {
    OdriveError::Pty {
        operation,
        message: error.to_string(),
    }
}
