//! Any robot from its files: the URDF a robot TOML names, built as a fixed-root multibody, each
//! actuator's motor model on its joint, sensors mapped to the states they measure, and the
//! sampled linearization a controller at the loop rate designs on.

mod design_model;
mod dof;
mod link_path;
mod motor;
mod plant;
mod sim;
mod wheels;

pub use plant::FilePlant;
pub use sim::RobotSim;
pub use wheels::MAX_SETTLE_STEPS;
