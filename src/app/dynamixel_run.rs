//! `upright run --backend dynamixel`: Bbot's loop in one process against its Dynamixel bus, on a
//! serial port (a U2D2 with the real servos and IMU, or the pseudo-terminal of
//! `upright emulate dynamixel --physics bbot`), served by the backend every robot file's bus
//! uses ([`crate::backend::FileDynamixel`]: the wheels, the held legs and the IMU as bbot.toml
//! declares them). The controller is designed on the sim's linearization as for the simulated
//! run; the safety layer, the log and the summary are the same. Torque is turned off on every
//! servo at the end, whatever happened.

use super::balance_run::run_balancing;
use super::bbot_setup::start_bbot_log_with_effects;
use super::error::AppError;
use super::file_robot_run::open_file_bus;
use super::inproc::InprocSummary;
use super::settings::{LoadedRobot, RunSettings};
use crate::backend::FileBus;
use crate::robot::bbot_sim::bbot_sim;
use crate::robot::build_controller;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Baud rate when the config names none (the XM430's factory default is 57,600; Bbot's bus
/// runs at 1 Mbps).
pub const DEFAULT_BAUD: u32 = 1_000_000;
/// Margin on every reply deadline beyond the wire-time model (scheduling on the host), in real
/// time.
pub const REPLY_MARGIN: Duration = Duration::from_millis(5);
/// The same margin in lockstep, where nothing is timed: the emulated bus steps its simulation
/// on each command, so a reply may come as late as the OS schedules the emulator on a loaded
/// machine without changing the run. Only a reply really lost costs this much wall time.
pub const LOCKSTEP_REPLY_MARGIN: Duration = Duration::from_secs(2);

/// Runs `robot` on its Dynamixel bus at `port` (`None`: the config's `backend.port`).
pub fn run_inproc_dynamixel(
    robot: &LoadedRobot,
    settings: &RunSettings,
    port: Option<&Path>,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let port = resolve_port(robot, port)?;
    let (_, a, b) = bbot_sim(&robot.config)?;
    let (mut controller, design) = build_controller::<nalgebra::U5, 2, 5>(&robot.config, &a, &b)?;
    let bus = FileBus::from_robot(&robot.config).map_err(|message| AppError::Unsupported {
        path: robot.path.clone(),
        message,
    })?;
    let mut hardware = open_file_bus(robot, &port, bus, settings.pace)?;
    let (log, _) = start_bbot_log_with_effects(robot, "[]", &settings.log_dir)?;
    let run = run_balancing(robot, settings, &mut hardware, &mut controller, log, stop);
    let shutdown = hardware.shutdown();
    let run = run?;
    shutdown.map_err(|e| backend_error(&port, &e))?;
    let backend = format!("on the Dynamixel bus at {}", port.display());
    Ok(InprocSummary::new(
        robot,
        settings,
        run,
        design.lqr.stability,
        backend,
    ))
}

/// The port asked for, else the config's.
fn resolve_port(robot: &LoadedRobot, port: Option<&Path>) -> Result<PathBuf, AppError> {
    port.map(Path::to_path_buf)
        .or_else(|| robot.config.backend.port.as_ref().map(PathBuf::from))
        .ok_or_else(|| AppError::Unsupported {
            path: robot.path.clone(),
            message: "the dynamixel backend needs a serial port: --port PATH or backend.port"
                .into(),
        })
}

fn backend_error(port: &Path, error: &dyn std::fmt::Display) -> AppError {
    AppError::Backend {
        backend: "dynamixel",
        port: port.to_path_buf(),
        message: error.to_string(),
    }
}
