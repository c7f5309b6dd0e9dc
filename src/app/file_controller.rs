//! The controller of a robot file: the core controller designed on the simulation's sampled
//! model, its estimator the plain Kalman filter when every sensor is on time, or the
//! delayed-measurement filter when a sensor declares a `latency_s` (MoCap over a radio): each
//! late sample is then fused against the cycle it was taken in, not the one it arrived in. With
//! `[controller] kind = "mpc"`, the constrained MPC in place of the LQR gain, planning from
//! whichever filter's current estimate.

use super::error::AppError;
use super::settings::LoadedRobot;
use crate::config::ControllerKind;
use crate::robot::controller_builder::{build_controller_discrete, build_regulator_discrete};
use crate::robot::mpc_builder::{build_mpc, FileMpc};
use crate::robot::Design;
use crate::runner::{CycleOutput, LoopController};
use nalgebra::Dyn;
use upright_core::{Channel, Controller, DelayedKalman, OffsetFreeController, SensorFrame};
use upright_sim::RobotSim;

/// Cycles of history the delayed filter keeps: a sample may arrive up to `LAG - 1` cycles after
/// it was taken (MoCap 50 ms late: 10 cycles at 200 Hz, 50 at 1 kHz).
pub const LAG: usize = 64;

/// A robot file's controller.
// Built once per run and kept by value: boxing the larger variant would only add an
// indirection to every cycle.
#[allow(clippy::large_enum_variant)]
pub enum FileController<const NY: usize, const NU: usize> {
    /// Every sensor on time: the plain Kalman filter.
    OnTime(Controller<Dyn, NU, NY>),
    /// A sensor declares a latency: the delayed-measurement filter.
    Delayed(Controller<Dyn, NU, NY, DelayedKalman<Dyn, NU, NY, LAG>>),
    /// `[lqr] integral` or `[estimator] reading_offset`, every sensor on time: the LQR with its
    /// integrator on the plain filter, whose estimate carries the reading's offset.
    OffsetFree(OffsetFreeController<Dyn, NU, NY>),
    /// `[controller] kind = "mpc"`: the constrained MPC on the plain filter.
    Mpc(FileMpc<NU, NY>),
    /// `[controller] kind = "mpc"` with a sensor's latency: the MPC plans from the delayed
    /// filter's current estimate (every late sample fused in the cycle it was taken).
    MpcDelayed(FileMpc<NU, NY, DelayedKalman<Dyn, NU, NY, LAG>>),
}

impl<const NY: usize, const NU: usize> LoopController<NY, NU> for FileController<NY, NU> {
    fn cycle(&mut self, sensors: &SensorFrame<NY>) -> Result<CycleOutput<NU>, String> {
        match self {
            Self::OnTime(c) => c.cycle(sensors),
            Self::Delayed(c) => c.cycle(sensors),
            Self::OffsetFree(c) => c.cycle(sensors),
            Self::Mpc(c) => c.cycle(sensors),
            Self::MpcDelayed(c) => c.cycle(sensors),
        }
    }
}

/// The controller of `robot`, designed on `sim`'s sampled model at the loop rate (also when the
/// run is on the hardware: the file's robot is its simulation's).
pub fn file_controller<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    sim: &mut RobotSim,
) -> Result<(FileController<NY, NU>, Design), AppError> {
    let model = sim.linearize();
    let late = robot
        .config
        .sensors
        .iter()
        .any(|s| s.latency_s.is_some_and(|l| l > 0.0));
    if robot.config.controller.kind == ControllerKind::Mpc {
        let (mpc, design) = build_mpc::<NU, NY>(&robot.config, model.ad, model.bd)?;
        if !late {
            return Ok((FileController::Mpc(mpc), design));
        }
        let channels = channels::<NY>(robot)?;
        let delayed = mpc
            .map_estimator(|kalman| DelayedKalman::new(kalman, channels))
            .map_err(|e| latency_error(robot, &e))?;
        return Ok((FileController::MpcDelayed(delayed), design));
    }
    let config = &robot.config;
    if !late && (config.lqr.integral.is_some() || config.estimator.reading_offset.is_some()) {
        let (regulator, design) =
            build_regulator_discrete::<Dyn, NU, NY>(config, model.ad, model.bd)?;
        return Ok((FileController::OffsetFree(regulator), design));
    }
    let (controller, design) =
        build_controller_discrete::<Dyn, NU, NY>(&robot.config, model.ad, model.bd)?;
    if !late {
        return Ok((FileController::OnTime(controller), design));
    }
    let channels = channels::<NY>(robot)?;
    let delayed = controller
        .map_estimator(|kalman| DelayedKalman::new(kalman, channels))
        .map_err(|e| latency_error(robot, &e))?;
    Ok((FileController::Delayed(delayed), design))
}

/// Each sensor's latency and rate in loop cycles.
fn channels<const NY: usize>(robot: &LoadedRobot) -> Result<[Channel; NY], AppError> {
    let loop_hz = *robot.config.loop_.rate_hz.get_ref();
    let mut channels = [Channel::ON_TIME; NY];
    for (i, s) in robot.config.sensors.iter().enumerate().take(NY) {
        let (latency, rate) = (s.latency_s.unwrap_or(0.0), s.rate_hz.unwrap_or(loop_hz));
        channels[i] = Channel::from_seconds(i, latency, rate, loop_hz)
            .map_err(|e| latency_error(robot, &e))?;
    }
    Ok(channels)
}

/// A latency the filter cannot hold, named by the sensor's key.
fn latency_error(robot: &LoadedRobot, e: &upright_core::DelayError) -> AppError {
    let channel = match e {
        upright_core::DelayError::BufferTooShort { channel, .. } => Some(*channel),
        _ => None,
    };
    let key = channel
        .and_then(|c| robot.config.sensors.get(c))
        .map(|s| format!("sensors.{}.latency_s", s.name))
        .unwrap_or_else(|| "sensors".into());
    AppError::Unsupported {
        path: robot.path.clone(),
        message: format!(
            "{key}: {e} (the delayed-measurement filter keeps {LAG} cycles: at {} Hz a sample \
             may be at most {:.3} s late)",
            robot.config.loop_.rate_hz.get_ref(),
            (LAG - 1) as f64 / robot.config.loop_.rate_hz.get_ref()
        ),
    }
}
