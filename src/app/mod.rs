//! Running a robot: `upright run` in one process or split over two (`upright node hardware` and
//! `upright node controller` over iceoryx2), with the MCAP log, the progress bar and the
//! reports. The demo is `upright run` on robots/bbot.toml with the default settings.

pub mod args;
pub mod balance_run;
pub mod check_command;
pub mod commands;
pub mod controller;
pub mod dynamixel_run;
pub mod dynamixel_tools;
pub mod emulate;
pub mod emulate_robot;
pub mod error;
pub mod file_controller;
pub mod file_robot_run;
pub mod hardware;
pub mod inproc;
pub mod odrive_errors;
pub mod odrive_probe;
pub mod odrive_probe_advice;
pub mod odrive_scan;
pub mod odrive_tool_error;
pub mod odrive_tools;
pub mod odrive_values;
pub mod probe_robot;
pub mod progress;
pub mod robot_size;
pub mod robustness;
pub mod run_log;
pub mod settings;
pub mod spawn;
pub mod summary;
pub mod zenoh_nodes;

pub use error::AppError;
pub use hardware::{run_hardware, HardwareSettings, HardwareSummary};
pub use inproc::{run_inproc, InprocSummary};
pub use settings::{Backend, LoadedRobot, PaceKind, RunSettings};
