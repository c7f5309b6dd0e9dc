//! An [`EmulatedBus`] served on a pseudo-terminal, so that any Dynamixel client (this crate's
//! master, the official SDK, another library) can open its path as if it were the U2D2's
//! serial port. The terminal is raw (no echo, no line editing, 8 bits); every instruction
//! packet received is executed by the bus, and each servo's reply is written after its Return
//! Delay Time, as on the wire. The bus' time advances with the monotonic clock (Realtime Tick,
//! bus watchdog). Baud rate and wire time are not emulated: a pseudo-terminal has none. Only
//! the inter-byte gap is: a packet whose bytes stop for longer than the gap at the servos' baud
//! rate is dropped, as a servo drops it, so a false start never leaves the bus deaf.
//!
//! The server keeps the terminal's client side open itself, so clients may come and go.
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use upright_drivers::dynamixel::pty_server::emulate;
//!
//! // What `upright emulate dynamixel --ids 1,2` does: path on the first stdout line, then
//! // serve until the flag (set by a SIGINT/SIGTERM handler) goes up.
//! let stop = AtomicBool::new(false);
//! emulate(&[1, 2], None, &stop, &mut std::io::stdout())?;
//! # Ok::<(), upright_drivers::dynamixel::Error>(())
//! ```

use std::fmt;
use std::fs::File;
use std::io::{ErrorKind, Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::pty::openpty;
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};

use super::device::{BusHook, EmulatedBus, Reply};
use super::error::Error;
use super::line_idle::idle_gap;

/// How often the serving loop looks at its stop flag when no bytes come, in ms.
const STOP_POLL_MS: u16 = 20;
/// How long a reply may wait for room in the terminal before it is dropped (a client that
/// sends without reading), in ms.
const WRITE_WAIT_MS: u16 = 100;

/// What a server did while it ran.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServeStats {
    /// Bytes received from clients.
    pub bytes_in: u64,
    /// Replies sent (one per answering servo).
    pub replies: u64,
    /// Received bytes dropped by the servos' decoder: garbage, and the bytes of bad or
    /// cut-short packets.
    pub dropped_input_bytes: u64,
    /// Packets rejected (bad CRC, impossible LEN).
    pub rejected_packets: u64,
    /// Packets cut short by a pause longer than the inter-byte gap.
    pub truncated_packets: u64,
    /// Reply bytes dropped because no client read the terminal.
    pub unsent_reply_bytes: u64,
}

impl fmt::Display for ServeStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} bytes received, {} replies sent; {} received bytes dropped ({} bad packets, \
             {} cut short by a pause); {} reply bytes not read by any client",
            self.bytes_in,
            self.replies,
            self.dropped_input_bytes,
            self.rejected_packets,
            self.truncated_packets,
            self.unsent_reply_bytes
        )
    }
}

/// What one wait for the terminal found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Wait {
    /// Readable or writable, as asked.
    Ready,
    /// Nothing for the whole wait.
    TimedOut,
    /// Cut short by a signal: says nothing about the line.
    Interrupted,
}

/// An emulated bus on a pseudo-terminal.
pub struct PtyServer {
    master: File,
    /// The client side, held open so the terminal survives its clients closing it.
    _slave: OwnedFd,
    path: PathBuf,
    link: Option<PathBuf>,
    bus: EmulatedBus,
    stats: ServeStats,
}

impl PtyServer {
    /// Opens a raw pseudo-terminal for `bus`; with `link`, also a symbolic link to it at that
    /// path (replacing a stale link there, never another kind of file).
    pub fn open(bus: EmulatedBus, link: Option<&Path>) -> Result<Self, Error> {
        let pty =
            openpty(None, None).map_err(|errno| errno_error("open pseudo-terminal", errno))?;
        let mut termios =
            tcgetattr(&pty.slave).map_err(|errno| errno_error("read terminal settings", errno))?;
        cfmakeraw(&mut termios);
        tcsetattr(&pty.slave, SetArg::TCSANOW, &termios)
            .map_err(|errno| errno_error("set raw mode", errno))?;
        fcntl(&pty.master, FcntlArg::F_SETFL(OFlag::O_NONBLOCK))
            .map_err(|errno| errno_error("set non-blocking", errno))?;
        let path = nix::unistd::ttyname(&pty.slave)
            .map_err(|errno| errno_error("name pseudo-terminal", errno))?;
        let link = link.map(|link| make_link(&path, link)).transpose()?;
        Ok(Self {
            master: File::from(pty.master),
            _slave: pty.slave,
            path,
            link,
            bus,
            stats: ServeStats::default(),
        })
    }

    /// The terminal's path (e.g. `/dev/pts/3`), for clients to open.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The symbolic link made by [`Self::open`], if any.
    pub fn link(&self) -> Option<&Path> {
        self.link.as_deref()
    }

    /// The bus.
    pub fn bus(&self) -> &EmulatedBus {
        &self.bus
    }

    /// The bus, to feed present values.
    pub fn bus_mut(&mut self) -> &mut EmulatedBus {
        &mut self.bus
    }

    /// What the server did so far.
    pub fn stats(&self) -> ServeStats {
        let input = self.bus.input_stats();
        ServeStats {
            dropped_input_bytes: input.dropped_bytes,
            rejected_packets: input.rejected_frames,
            truncated_packets: input.truncated_frames,
            ..self.stats
        }
    }

    /// Serves the bus until `stop` is set (checked at least every 20 ms).
    pub fn serve(&mut self, stop: &AtomicBool) -> Result<ServeStats, Error> {
        self.serve_with(stop, &mut ())
    }

    /// [`Self::serve`], with `hook` run after every instruction packet the bus executed (a
    /// physics simulation in step with the client), before the next one is executed.
    ///
    /// While part of a packet is held, the terminal is watched for the bus' inter-byte gap
    /// ([`idle_gap`] of [`EmulatedBus::baud`]): when it stays quiet that long, the bus is told
    /// the line went idle. Only waits that saw no byte at all count as quiet, so a server that
    /// was descheduled while a client wrote never takes the delay for a pause.
    pub fn serve_with(
        &mut self,
        stop: &AtomicBool,
        hook: &mut impl BusHook,
    ) -> Result<ServeStats, Error> {
        let mut buf = [0u8; 1024];
        let mut last = Instant::now();
        // Sum of consecutive waits that timed out while a partial packet was held.
        let mut quiet = Duration::ZERO;
        while !stop.load(Ordering::Relaxed) {
            let gap = idle_gap(self.bus.baud());
            let holding = self.bus.pending_input() > 0;
            let wait_ms = if holding {
                whole_ms(gap).min(STOP_POLL_MS)
            } else {
                quiet = Duration::ZERO;
                STOP_POLL_MS
            };
            let wait = self.wait(PollFlags::POLLIN, wait_ms)?;
            let now = Instant::now();
            if !hook.keeps_time() {
                self.bus.advance(now.saturating_duration_since(last));
            }
            last = now;
            match wait {
                Wait::Interrupted => continue,
                Wait::TimedOut => {
                    if holding {
                        quiet += Duration::from_millis(u64::from(wait_ms));
                    }
                    if holding && quiet >= gap {
                        quiet = Duration::ZERO;
                        let replies = self.bus.line_idle_with(hook);
                        self.send(replies)?;
                    }
                    continue;
                }
                Wait::Ready => quiet = Duration::ZERO,
            }
            let n = match self.master.read(&mut buf) {
                Ok(n) => n,
                Err(error) if is_transient(&error) => continue,
                Err(error) => return Err(Error::io("read pseudo-terminal", &error)),
            };
            self.stats.bytes_in += n as u64;
            let replies = self
                .bus
                .receive_with(buf.get(..n).unwrap_or_default(), hook);
            self.send(replies)?;
        }
        Ok(self.stats())
    }

    /// Sends replies as on the bus, each after its Return Delay Time: those with no delay
    /// between them go out in one write, as the bytes would arrive back to back.
    fn send(&mut self, replies: Vec<Reply>) -> Result<(), Error> {
        let mut out: Vec<u8> = Vec::new();
        for reply in replies {
            if !reply.delay.is_zero() {
                self.write_replies(&out)?;
                out.clear();
                std::thread::sleep(reply.delay);
            }
            out.extend_from_slice(&reply.bytes);
            self.stats.replies += 1;
        }
        self.write_replies(&out)
    }

    /// Serves on a new thread until [`RunningServer::stop`] (or drop).
    pub fn spawn(mut self) -> Result<RunningServer, Error> {
        let stop = Arc::new(AtomicBool::new(false));
        let path = self.path.clone();
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("dynamixel-pty".into())
            .spawn(move || self.serve(&flag).map(|_| self))
            .map_err(|error| Error::io("start server thread", &error))?;
        Ok(RunningServer {
            path,
            stop,
            thread: Some(thread),
        })
    }

    /// Gives the bus back (closing the terminal).
    pub fn into_bus(self) -> EmulatedBus {
        let mut server = self;
        std::mem::take(&mut server.bus)
    }

    /// Writes replies, waiting a little for room; drops them if no client reads.
    fn write_replies(&mut self, mut bytes: &[u8]) -> Result<(), Error> {
        while !bytes.is_empty() {
            match self.master.write(bytes) {
                Ok(n) => bytes = bytes.get(n..).unwrap_or_default(),
                Err(error) if error.kind() == ErrorKind::Interrupted => {}
                Err(error) if error.kind() == ErrorKind::WouldBlock => {
                    if self.wait(PollFlags::POLLOUT, WRITE_WAIT_MS)? != Wait::Ready {
                        self.stats.unsent_reply_bytes += bytes.len() as u64;
                        return Ok(());
                    }
                }
                Err(error) => return Err(Error::io("write pseudo-terminal", &error)),
            }
        }
        Ok(())
    }

    /// Waits up to `ms` for the terminal to become readable or writable.
    fn wait(&self, events: PollFlags, ms: u16) -> Result<Wait, Error> {
        let mut fds = [PollFd::new(self.master.as_fd(), events)];
        match poll(&mut fds, PollTimeout::from(ms)) {
            Ok(0) => Ok(Wait::TimedOut),
            Ok(_)
                if fds[0]
                    .revents()
                    .is_some_and(|revents| revents.intersects(events)) =>
            {
                Ok(Wait::Ready)
            }
            // Another event (a hang-up): not a wait that saw the line quiet.
            Ok(_) => Ok(Wait::Interrupted),
            Err(nix::errno::Errno::EINTR) => Ok(Wait::Interrupted),
            Err(errno) => Err(errno_error("poll pseudo-terminal", errno)),
        }
    }
}

/// `gap` in whole milliseconds, rounded up (a poll's unit), at least 1.
fn whole_ms(gap: Duration) -> u16 {
    let ms = gap.as_nanos().div_ceil(1_000_000).max(1);
    u16::try_from(ms).unwrap_or(u16::MAX)
}

impl Drop for PtyServer {
    fn drop(&mut self) {
        if let Some(link) = &self.link {
            let _ = std::fs::remove_file(link);
        }
    }
}

/// A [`PtyServer`] serving on its own thread.
pub struct RunningServer {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<PtyServer, Error>>>,
}

impl RunningServer {
    /// The terminal's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Stops serving and gives the server back (its bus holds what the clients wrote).
    pub fn stop(mut self) -> Result<PtyServer, Error> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) | None => Err(Error::Io {
                operation: "stop server thread",
                kind: ErrorKind::Other,
                message: "the server thread panicked".into(),
            }),
        }
    }
}

impl Drop for RunningServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// `upright emulate dynamixel --ids ... [--link PATH]`: opens a pseudo-terminal serving one
/// factory-default XM430-W210 per ID, writes its path as the first line of `out`, then serves
/// until `stop` is set. Returns what the server did.
pub fn emulate(
    ids: &[u8],
    link: Option<&Path>,
    stop: &AtomicBool,
    out: &mut dyn Write,
) -> Result<ServeStats, Error> {
    let mut server = PtyServer::open(EmulatedBus::with_ids(ids), link)?;
    // One write, so that a reader sees the whole line at once.
    let line = format!("{}\n", server.path().display());
    out.write_all(line.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|error| Error::io("print pseudo-terminal path", &error))?;
    server.serve(stop)
}

/// Makes `link` point at `target`, replacing a symbolic link already there.
fn make_link(target: &Path, link: &Path) -> Result<PathBuf, Error> {
    if std::fs::symlink_metadata(link).is_ok_and(|meta| meta.file_type().is_symlink()) {
        std::fs::remove_file(link).map_err(|error| Error::io("replace link", &error))?;
    }
    std::os::unix::fs::symlink(target, link).map_err(|error| Error::io("make link", &error))?;
    Ok(link.to_path_buf())
}

fn is_transient(error: &std::io::Error) -> bool {
    matches!(error.kind(), ErrorKind::WouldBlock | ErrorKind::Interrupted)
}

fn errno_error(operation: &'static str, errno: nix::errno::Errno) -> Error {
    Error::io(operation, &std::io::Error::from(errno))
}
