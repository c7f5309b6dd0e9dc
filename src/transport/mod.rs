//! The loop split over two processes: a hardware node that owns the backend and the safety
//! layer, and a controller node that estimates and regulates, exchanging fixed-size messages.
//! The nodes' loops are written once against the [`link`] traits; the messages travel over
//! iceoryx2 publish-subscribe in shared memory on one machine ([`shm_link`]) or over Zenoh
//! between machines ([`zenoh_link`]: keys, encodings and QoS are documented there).
//!
//! - The safety layer runs in the hardware node, last, so no message can bypass it.
//! - The hardware node accepts the first controller that says hello and ignores (and logs as a
//!   safety event) commands carrying any other identity or a stale sequence number.
//! - If the controller's commands stop, the hardware node holds the last screened command for at
//!   most two cycles and trips to the safe state on the third ([`WATCHDOG_CYCLES`]). Before
//!   the controller's first command the actuators stay disabled and it has the connect timeout
//!   to answer (a slow first cycle is not a dead controller).
//! - A controller node that falls behind answers only the newest state (older answers would be
//!   stale); in real time, a cycle that starts late still gives the controller its window.
//! - If the hardware node stops publishing, the controller says so and exits non-zero.
//! - iceoryx2 creates a session's shared-memory segments readable and writable by the owning
//!   user only (mode 0600; its `dev_permissions` feature, which would open them, is not enabled).
//!   The one exception is iceoryx2's 16-byte global node-id counter, shared by design; it holds
//!   no data.

pub mod controller_node;
pub mod hardware_node;
pub mod link;
pub mod messages;
pub mod services;
pub mod shm_link;
pub mod zenoh_link;

pub use controller_node::{
    run_controller_node, run_controller_node_on, ControllerNodeError, ControllerNodeOutcome,
};
pub use hardware_node::{
    run_hardware_node, run_hardware_node_on, run_hardware_node_tuned, run_hardware_node_tuned_on,
    BetweenCycles, HardwareNodeError, HardwareNodeOptions, HardwareNodeOutcome,
};
pub use link::{ControllerLink, HardwareLink, OpenError, TransportError};
pub use messages::{CommandMsg, EventMsg, StateMsg};

/// Cycles without a valid command after which the hardware node trips to the safe state.
pub const WATCHDOG_CYCLES: u32 = 3;

/// A node busy-polling for a message yields its CPU now and then only once it has waited this
/// long: a yield on a loaded core can cost a whole scheduler slice (milliseconds), more than a
/// real-time cycle, so within a cycle it only spins.
pub const YIELD_AFTER: std::time::Duration = std::time::Duration::from_millis(2);
