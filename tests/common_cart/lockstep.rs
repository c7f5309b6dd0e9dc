//! The cart run in lockstep at its 10 ms period: in one process (the trajectory a split run
//! must follow exactly) and as a hardware node's options, with the log layout its telemetry
//! and logs carry.

use super::{cart_controller, Cart};
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use upright::log::LogLayout;
use upright::runner::{run_loop, Pace, RealtimeOptions, RunOptions};
use upright::transport::HardwareNodeOptions;

/// The control period.
const PERIOD: Duration = Duration::from_millis(10);

/// The cart's trajectory from 1.0 under its controller in one process, in lockstep, for
/// `cycles` cycles.
pub fn inproc_trajectory(cycles: u64) -> Vec<f64> {
    let mut cart = Cart::new(1.0);
    let mut ctl = cart_controller();
    let opts = RunOptions {
        pace: Pace::Lockstep,
        period: PERIOD,
        cycles,
        realtime: RealtimeOptions::default(),
    };
    let stop = AtomicBool::new(false);
    run_loop(&mut cart, &mut ctl, &opts, &stop, None, |_, _, _, _| {}).expect("inproc run");
    cart.trajectory
}

/// A lockstep hardware node of `cycles` cycles that waits `connect_timeout` for its controller.
pub fn node_options(cycles: u64, connect_timeout: Duration) -> HardwareNodeOptions {
    HardwareNodeOptions {
        pace: Pace::Lockstep,
        period: PERIOD,
        cycles,
        connect_timeout,
        // Lockstep waits for every command of a live controller; this only bounds a hung one.
        lockstep_command_timeout: Duration::from_secs(60),
        stop_after_trip: None,
    }
}

/// The cart's channels: one sensor (x), two states (x, v), one actuator (push).
pub fn layout() -> LogLayout {
    LogLayout {
        robot: "cart".into(),
        sensors: vec!["x".into()],
        states: vec!["x".into(), "v".into()],
        actuators: vec!["push".into()],
    }
}
