//! `upright run --backend dynamixel`: how a robot file's Dynamixel bus is timed. The run itself
//! is every robot file's ([`super::file_robot_run`]): its bus on a serial port (a U2D2 with the
//! real servos and IMU, or the pseudo-terminal of `upright emulate dynamixel --physics bbot`
//! or `upright emulate --robot FILE`), served by the generic backend
//! ([`crate::backend::FileDynamixel`]), the controller designed on the sampled linearization of
//! the file's simulation. Torque is turned off on every servo at the end, whatever happened.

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
