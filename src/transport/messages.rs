//! The fixed-size messages of the transport.

use crate::log::record::{SolverSample, MAX_ACTUATORS, MAX_CHANNELS};
use iceoryx2::prelude::ZeroCopySend;

/// Sequence number of a controller's hello (its first message, before any state).
pub const HELLO: u64 = u64::MAX;

/// Sensors of one cycle, hardware node → controller node.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct StateMsg {
    /// Cycle number; the command answering it carries the same number.
    pub seq: u64,
    /// Sample time, ns.
    pub stamp_ns: u64,
    /// Sensor values (first `count` meaningful).
    pub values: [f64; MAX_CHANNELS],
    /// 1 where the value is fresh.
    pub fresh: [u8; MAX_CHANNELS],
    /// Number of channels.
    pub count: u32,
    /// 1 on the last state of the run: the controller node then exits cleanly.
    pub done: u32,
    /// The controller the hardware node accepted (its hello's identity): any other controller
    /// that receives this state knows it was refused.
    pub controller_id: u64,
}

/// A command, controller node → hardware node (the default: all zero, no solve).
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
pub struct CommandMsg {
    /// The sender's identity (accepted at hello).
    pub controller_id: u64,
    /// The state it answers, or [`HELLO`].
    pub seq: u64,
    /// Command per actuator, actuator units, before the hardware node's safety layer.
    pub values: [f64; MAX_ACTUATORS],
    /// The controller's state estimate, for the hardware node's log.
    pub estimate: [f64; MAX_CHANNELS],
    /// 1 to enable the actuators.
    pub enable: u32,
    /// Measurements the controller's estimator rejected this cycle.
    pub rejected: u32,
    /// Measurements outside the gate the controller's estimator used anyway this cycle.
    pub readmitted: u32,
    /// The sender's iceoryx2 command-publisher id (high, low halves of the `u128`): the
    /// hardware node watches that publisher to tell a live controller from a dead one.
    pub publisher: [u64; 2],
    /// 1 when the controller solved an optimization this cycle (the `solver_*` fields then
    /// hold its solve, for the hardware node's log and telemetry); 0 for an LQR.
    pub solved: u32,
    /// The solve's iterations.
    pub solver_iterations: u32,
    /// 1 when the cycle used the fallback controller.
    pub solver_fallback: u32,
    /// The solve's final primal residual.
    pub primal_residual: f64,
    /// The solve's final dual residual.
    pub dual_residual: f64,
}

impl CommandMsg {
    /// The controller's solve this command carries, if it solved.
    pub fn solve(&self) -> Option<SolverSample> {
        (self.solved != 0).then_some(SolverSample {
            iterations: self.solver_iterations,
            primal_residual: self.primal_residual,
            dual_residual: self.dual_residual,
            fallback: self.solver_fallback != 0,
        })
    }

    /// Carries `solve` (none: the fields zeroed).
    pub fn set_solve(&mut self, solve: Option<&SolverSample>) {
        let s = solve.copied().unwrap_or_default();
        self.solved = u32::from(solve.is_some());
        self.solver_iterations = s.iterations;
        self.solver_fallback = u32::from(s.fallback);
        self.primal_residual = s.primal_residual;
        self.dual_residual = s.dual_residual;
    }
}

/// Kinds of [`EventMsg`].
pub mod event_kind {
    /// A command from a controller other than the accepted one was ignored.
    pub const FOREIGN_COMMAND: u32 = 1;
    /// A command answering a state other than the current one was ignored.
    pub const STALE_COMMAND: u32 = 2;
    /// The watchdog tripped: the controller stopped commanding.
    pub const COMMAND_TIMEOUT: u32 = 3;
}

/// A safety event, hardware node → anyone listening.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct EventMsg {
    /// Cycle of the event.
    pub cycle: u64,
    /// One of [`event_kind`].
    pub kind: u32,
    /// Identity involved.
    pub controller_id: u64,
}
