//! What the runner needs from a controller, and the core `Controller` providing it.

use crate::log::record::{fill, SolverSample, MAX_CHANNELS};
use nalgebra::{Const, DefaultAllocator};
use upright_core::dims::SquareDim;
use upright_core::kalman::KalmanAlloc;
use upright_core::{CommandFrame, Controller, Estimator, SensorFrame, StepOutput, TripReason};

/// One cycle's output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleOutput<const NU: usize> {
    /// What goes to the hardware (after safety).
    pub command: CommandFrame<NU>,
    /// The command before safety.
    pub requested: [f64; NU],
    /// The state estimate (first `states` entries meaningful).
    pub estimate: [f64; MAX_CHANNELS],
    /// The safety layer's latched trip.
    pub trip: Option<TripReason>,
    /// Measurements rejected by the estimator's gate.
    pub rejected: u32,
    /// Measurements outside the gate used anyway, the covariance inflated (a run of rejections
    /// on one channel, or a jump several channels saw at once).
    pub readmitted: u32,
    /// The optimizing controller's solve this cycle (`None` for a fixed gain).
    pub solver: Option<SolverSample>,
}

/// A controller the runner can drive.
pub trait LoopController<const NY: usize, const NU: usize> {
    /// One cycle from a sensor frame; an `Err` is a controller fault (the runner stops and puts
    /// the hardware in its safe state).
    fn cycle(&mut self, sensors: &SensorFrame<NY>) -> Result<CycleOutput<NU>, String>;

    /// Whether the run should end before the next cycle, as on the stop flag (a stop latched
    /// from outside the loop: the live view's `stop` parameter).
    fn stop_requested(&self) -> bool {
        false
    }
}

/// Any core controller, whatever its estimator (the plain Kalman filter, or the delayed one for
/// sensors that arrive late).
impl<NX: SquareDim, const NU: usize, const NY: usize, E> LoopController<NY, NU>
    for Controller<NX, NU, NY, E>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
    E: Estimator<NX, NU, NY>,
{
    fn cycle(&mut self, sensors: &SensorFrame<NY>) -> Result<CycleOutput<NU>, String> {
        let out = self.step(sensors).map_err(|e| e.to_string())?;
        Ok(CycleOutput::from_step(&out))
    }
}

/// The controller with integral action (`[lqr] integral`) or a reading's offset in its estimate
/// (`[estimator] reading_offset`), driven as the plain one is.
impl<NX: SquareDim, const NU: usize, const NY: usize> LoopController<NY, NU>
    for upright_core::OffsetFreeController<NX, NU, NY>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    fn cycle(&mut self, sensors: &SensorFrame<NY>) -> Result<CycleOutput<NU>, String> {
        let out = self.step(sensors).map_err(|e| e.to_string())?;
        Ok(CycleOutput::from_step(&out))
    }
}

/// The constrained MPC controller, driven as the LQR one is, whatever its planner (plain or
/// rate-limited) and estimator.
impl<NX: SquareDim, const NU: usize, const NY: usize, P, E> LoopController<NY, NU>
    for upright_core::mpc::MpcController<NX, NU, NY, P, E>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
    P: upright_core::mpc::Planner<NX, Const<NU>>,
    E: Estimator<NX, NU, NY>,
{
    fn cycle(&mut self, sensors: &SensorFrame<NY>) -> Result<CycleOutput<NU>, String> {
        let before = self.fallbacks();
        let out = self.step(sensors).map_err(|e| e.to_string())?;
        let report = self.report();
        let solver = SolverSample {
            iterations: report.iterations,
            primal_residual: report.primal_residual,
            dual_residual: report.dual_residual,
            // The controller counts each cycle that used its saturated LQR.
            fallback: self.fallbacks() > before,
        };
        Ok(CycleOutput {
            solver: Some(solver),
            ..CycleOutput::from_step(&out)
        })
    }
}

impl<const NU: usize> CycleOutput<NU> {
    /// What the runner takes from one step of a core controller (plain or with integral
    /// action): the estimate copied into the fixed-size frame.
    pub fn from_step<NX: SquareDim>(out: &StepOutput<NX, NU>) -> Self
    where
        DefaultAllocator: nalgebra::allocator::Allocator<NX>,
    {
        let mut estimate = [0.0; MAX_CHANNELS];
        fill(&mut estimate, out.estimate.as_slice());
        Self {
            command: out.command,
            requested: out.requested,
            estimate,
            trip: out.safety.tripped,
            rejected: out.update.rejected,
            readmitted: out.update.readmitted,
            solver: None,
        }
    }
}
