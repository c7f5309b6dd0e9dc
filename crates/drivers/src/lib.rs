//! upright-drivers: wire protocols for the actuators upright drives, and emulated devices that
//! speak them, so that every layer above can be tested on real protocol bytes without hardware.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod cpu_wake_latency;
#[cfg(feature = "dynamixel")]
pub mod dynamixel;
#[cfg(feature = "odrive")]
pub mod odrive;
