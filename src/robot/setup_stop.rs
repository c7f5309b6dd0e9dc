//! The stop flag that interrupts building a simulated robot.
//!
//! Building the simulation of a robot whose base floats settles it onto its wheels (half a
//! second of physics, up to 100,000 steps at the highest loop rate) before any loop, and so
//! before any stop flag a loop is given. The process's SIGINT/SIGTERM flag is registered here once, by `main`, so every
//! command that builds a simulation (`run`, both nodes, `emulate`, `demo`) stops within a
//! physics step of the signal, without each caller passing it down.

use crate::config::RobotConfig;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use upright_sim::{RobotSim, SimError};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Makes building a simulated robot give up once `flag` is raised (the process's signal flag;
/// the first registration stays).
pub fn stop_setup_on(flag: Arc<AtomicBool>) {
    let _ = FLAG.set(flag);
}

/// Whether the registered flag is raised (`false` when none was registered).
pub fn setup_stopped() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::Relaxed))
}

/// The simulation of the robot file `config`, as every run builds it, giving up with
/// [`SimError::Stopped`] once the registered flag is raised.
pub fn robot_sim(config: &RobotConfig) -> Result<RobotSim, SimError> {
    RobotSim::new_until(config, &setup_stopped)
}
