//! From a robot config to a running loop: the controller designed on the robot's model, the
//! backend, and the names the log uses.

pub mod balance_stats;
pub mod controller_builder;
pub mod effects_log;
pub mod mpc_builder;
pub mod setup_stop;
pub mod watched;

pub use balance_stats::BalanceStats;
pub use controller_builder::{
    build_controller, build_controller_discrete, safety_limits, BuildError, Design,
};
pub use setup_stop::stop_setup_on;
pub use watched::{RunWatch, Watched};
