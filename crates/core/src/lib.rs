//! upright-core: the part of upright that runs inside the control loop.
//!
//! `#![no_std]`, no allocation, no panics reachable from inputs. Every algorithm is written once,
//! generically over nalgebra dimensions: instantiated with `Const<N>` it runs on fixed-size
//! matrices (the loop, microcontrollers); with the `alloc` feature the same code runs on `Dyn`
//! matrices (Python bindings, identification).
//!
//! Conventions follow MATLAB, python-control and Drake: feedback is `u = -K x`; discrete
//! `K = (R + BᵀPB)⁻¹BᵀPA`; continuous `K = R⁻¹BᵀP`.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod hardware;

pub use hardware::{CommandFrame, Hardware, SensorFrame};
pub mod actuator;
pub mod cancel;
pub mod care;
pub mod controller;
pub mod dare;
pub mod delayed;
pub mod dims;
pub mod eig;
pub mod estimator;
pub mod expm;
pub mod gain_check;
pub mod gate;
pub mod integral;
pub mod kalman;
pub mod kalman_gain;
pub mod model;
pub mod mpc;
pub mod offset_free;
pub mod riccati;
pub mod safety;
pub mod stein;

pub use actuator::{deadband, saturate, ActuatorMap};
pub use cancel::{Cancel, Cancelled, Never};
pub use care::{care, care_with, lqr, lqr_with};
pub use controller::{Controller, StepOutput};
pub use dare::{dare, dare_with, dlqr, dlqr_with};
pub use delayed::{Channel, DelayError, DelayStats, DelayedKalman, Measurement};
pub use eig::Domain;
pub use estimator::Estimator;
pub use gain_check::{check_gain, check_gain_with, GainCheck};
pub use integral::{IntegralAction, IntegralError};
pub use kalman::{Gate, Kalman, KalmanError, UpdateReport};
pub use kalman_gain::{kalman_gain, kalman_gain_with, KalmanGains};
pub use model::{zoh, ContinuousModel, DiscreteModel, Discretization, FirstOrderLag};
pub use offset_free::OffsetFreeController;
pub use riccati::{LqrError, LqrSolution, MAX_INPUTS, MAX_STATES};
pub use safety::{Safety, SafetyLimits, SafetyStatus, TripReason, Window};
