//! Backends behind the loop's [`upright_core::Hardware`] boundary that talk to real devices,
//! and what it takes to run them against the simulation on the same wire bytes.
//!
//! - [`file_dynamixel`]: any robot file's Dynamixel bus (driving servos, torque-off encoders,
//!   held servos, an IMU) as the loop's hardware, Bbot's too.
//! - [`file_emulated_bus`]: a robot file's simulation behind its emulated bus, stepped by the
//!   host's packets (`upright emulate --robot FILE`, `upright emulate dynamixel --physics
//!   bbot`).
//! - [`file_odrive`]: any robot file's ODrive boards (motors on any board and axis, a joint
//!   driven by a mirrored pair read as the mean of their encoders, encoder inputs that drive
//!   nothing, `hold_current`) and its MoCap radio for a link's pitch; lost replies make their
//!   channels stale ([`lost_replies`]). [`odrive_axes`] is what every ODrive backend does with
//!   one board (batches, setup and arming, idle).
//! - [`file_emulated_odrive`]: a robot file's simulation behind its emulated boards and, when a
//!   sensor reads it, its emulated MoCap radio ([`mocap_emitter`]) and body IMU (its own
//!   Dynamixel bus; [`odrive_body_imu`] reads it on the ODrive backend), served on
//!   pseudo-terminals by `upright emulate --robot FILE` and `upright emulate odrive --physics
//!   doggo --robot FILE`; a test reaches its devices and its simulation's true state through
//!   [`FileOdriveEmulator::device`] and [`FileOdriveEmulator::with_physics`].

pub mod file_bus;
pub mod file_dynamixel;
pub mod file_emulated_bus;
#[cfg(unix)]
pub(crate) mod file_emulated_imu;
#[cfg(unix)]
pub mod file_emulated_odrive;
pub mod file_odrive;
pub mod lost_replies;
pub mod mocap_emitter;
pub mod mocap_stream;
pub mod odrive_body_imu;

pub use file_bus::FileBus;
pub use file_dynamixel::{FileBusError, FileDynamixel};
pub use file_emulated_bus::{file_bus_devices, FileBusPhysics};
#[cfg(unix)]
pub use file_emulated_odrive::{emulated_boards, FileOdriveEmulator};
pub use file_odrive::{FileOdrive, FileOdriveBus, FileOdriveError, OdriveSource};

pub mod odrive_axes;

pub use mocap_emitter::MocapEmission;

/// Consecutive cycles with a lost reply after which a backend takes its bus for gone: twice the
/// largest `max_stale_cycles` of the config's sensors (at least 2). Below it a lost reply only
/// makes its channels stale, and the safety layer's stale-sensor watchdog, which trips at half
/// this, decides.
pub fn lost_reply_limit(config: &crate::config::RobotConfig) -> u32 {
    let stale = config
        .sensors
        .iter()
        .filter_map(|s| s.max_stale_cycles)
        .max()
        .unwrap_or(1);
    stale.saturating_mul(2).max(2)
}
