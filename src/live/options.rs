//! What `--live` asks for: where to serve, how many clients to wait for, how much to buffer.

use std::net::SocketAddr;

/// Where `--live` serves when given no address: this machine only.
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";
/// Cycles of messages each client's queue holds unless `--live-backlog` says otherwise: about
/// 4 s at 1 kHz.
pub const DEFAULT_LIVE_BACKLOG: usize = 4096;
/// Cycle records the loop's queue to the server thread holds: 4 s at 1 kHz, as the log's.
pub(crate) const LOOP_QUEUE: usize = 4096;

/// The live view's settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LiveOptions {
    /// The address to listen on (port 0: any free port, printed at start).
    pub addr: SocketAddr,
    /// Clients that must have subscribed before the loop starts (0: start at once).
    pub wait_clients: usize,
    /// Each client's queue, in cycles of messages (see [`DEFAULT_LIVE_BACKLOG`]).
    pub backlog: usize,
    /// `--live-read-only`: clients watch only (no parameters capability, every get and set
    /// refused).
    pub read_only: bool,
    /// Advertise `/solver` from the start: the run's controller solves (an MPC), so a client
    /// held for by `--live-wait` subscribes to it before the first solve. Without, the server
    /// advertises it when the first solve comes (a client then misses the solves before its
    /// subscription reaches the server).
    pub solver: bool,
}

impl LiveOptions {
    /// These options for `robot`: read-only if the command line or the robot file's
    /// `[live] read_only` says so (either one is enough), `/solver` advertised from the start
    /// if its controller is the MPC.
    pub fn for_robot(self, robot: &upright_robot::RobotConfig) -> Self {
        Self {
            read_only: self.read_only || robot.live.read_only,
            solver: self.solver || robot.controller.kind == upright_robot::ControllerKind::Mpc,
            ..self
        }
    }
}
