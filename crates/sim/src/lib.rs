//! upright-sim: the simulated robots of upright.
//!
//! A rapier3d world is built from a robot file's URDF ([`RobotSim`], [`FilePlant`]: any robot a
//! TOML and a URDF describe); actuator models (Dynamixel XM430 in PWM or current mode, ODrive
//! current control, an ideal torque), sensor streams and a catalogue of unmodeled effects sit
//! around it; the result implements [`upright_core::Hardware`] and a lockstep API, so the same
//! control loop runs against it and against the real robots.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod error;
pub mod rng;
pub mod robot_world;
pub mod urdf_model;

pub use error::{Result, SimError};
pub use rapier3d;
pub use robot_world::{JointRef, RobotWorld, RotaryJoint, WorldOptions};
pub use urdf_model::{JointLimits, RobotDescription};
pub mod effects;
pub mod input_chain;
pub mod sensor_channel;

pub use input_chain::{InputChain, InputEffects};
pub use sensor_channel::{ChannelSpec, SensorChannel, SensorEffects};
pub mod linearize;
pub mod motor_odrive;
pub mod motor_xm430;
pub mod timing;

pub use linearize::{linearize, linearize_discrete, DiscreteLinearModel, LinearModel, Steps};
pub use motor_odrive::OdriveParams;
pub use motor_xm430::{Xm430, Xm430Params};
pub use timing::Timing;
pub mod lockstep;

pub use lockstep::{ChannelNames, Lockstep, Plant};
pub mod bench_scenario;
pub use bench_scenario::{run_bench, BenchConfig, BenchRun, MotorBench};
pub mod current_sweep;
pub mod generic;
pub use current_sweep::{current_sweep, SweepConfig, SweepRecord};
pub use generic::{FilePlant, RobotSim};
