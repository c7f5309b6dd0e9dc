//! [`MpcController`]: the loop's controller with a constrained planner (the plain [`super::Mpc`]
//! or the rate-limited [`super::RateMpc`]) in place of the LQR gain, the same step shape as
//! [`crate::Controller`] (estimate, regulate, map, screen by safety) on any [`Estimator`] (the
//! Kalman filter, or the delayed-measurement one), and the saturated LQR as its fallback when a
//! solve does not converge.

use super::error::MpcError;
use super::planner::Planner;
use super::solver::MpcReport;
use crate::actuator::ActuatorMap;
use crate::controller::{actuate, estimate_or_trip, StepOutput};
use crate::dims::SquareDim;
use crate::estimator::Estimator;
use crate::hardware::SensorFrame;
use crate::kalman::{Kalman, KalmanAlloc};
use crate::safety::Safety;
use nalgebra::{Const, DefaultAllocator, OMatrix, OVector, U1};

/// Estimator `E` + planner `P` regulating to `x = 0` + actuator maps + safety. The planner's
/// bounds are in model units (what the actuator maps take); the safety layer still screens the
/// result.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcController<
    NX: SquareDim,
    const NU: usize,
    const NY: usize,
    P,
    E = Kalman<NX, Const<NU>, Const<NY>>,
> where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    estimator: E,
    mpc: P,
    fallback_gain: OMatrix<f64, Const<NU>, NX>,
    maps: [ActuatorMap; NU],
    safety: Safety<NY, NU>,
    /// The input, in model units, that the hardware actually received last cycle.
    applied: OVector<f64, Const<NU>>,
    report: MpcReport,
    error: Option<MpcError>,
    fallbacks: u64,
}

impl<NX: SquareDim, const NU: usize, const NY: usize, P, E> MpcController<NX, NU, NY, P, E>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
    P: Planner<NX, Const<NU>>,
    E: Estimator<NX, NU, NY>,
{
    /// Assembles the controller; `fallback_gain` is the LQR gain `K` used (clipped to the
    /// planner's input box and rate window) on a cycle whose solve did not converge.
    pub fn new(
        estimator: E,
        mpc: P,
        fallback_gain: OMatrix<f64, Const<NU>, NX>,
        maps: [ActuatorMap; NU],
        safety: Safety<NY, NU>,
    ) -> Self {
        Self {
            estimator,
            mpc,
            fallback_gain,
            maps,
            safety,
            applied: OVector::zeros_generic(Const::<NU>, U1),
            report: MpcReport::default(),
            error: None,
            fallbacks: 0,
        }
    }

    /// The safety layer (to re-arm or e-stop).
    pub fn safety_mut(&mut self) -> &mut Safety<NY, NU> {
        &mut self.safety
    }

    /// The estimator.
    pub fn estimator(&self) -> &E {
        &self.estimator
    }

    /// The same controller (planner, fallback gain, maps, safety layer, last applied input) on
    /// the estimator `wrap` makes of this one's, e.g. its Kalman filter inside a
    /// [`crate::DelayedKalman`] for sensors that arrive late; `wrap`'s error is returned as is.
    pub fn map_estimator<E2, X>(
        self,
        wrap: impl FnOnce(E) -> Result<E2, X>,
    ) -> Result<MpcController<NX, NU, NY, P, E2>, X>
    where
        E2: Estimator<NX, NU, NY>,
    {
        Ok(MpcController {
            estimator: wrap(self.estimator)?,
            mpc: self.mpc,
            fallback_gain: self.fallback_gain,
            maps: self.maps,
            safety: self.safety,
            applied: self.applied,
            report: self.report,
            error: self.error,
            fallbacks: self.fallbacks,
        })
    }

    /// The planner (its plan, settings, bounds).
    pub fn mpc(&self) -> &P {
        &self.mpc
    }

    /// The last cycle's solve: iterations, convergence, residuals.
    pub fn report(&self) -> &MpcReport {
        &self.report
    }

    /// The last cycle's solver error, if its solve failed outright (it then fell back).
    pub fn error(&self) -> Option<MpcError> {
        self.error
    }

    /// Cycles so far that used the saturated LQR because the MPC did not converge or failed.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }

    /// One cycle: estimate with last cycle's applied input and `sensors`, plan from the
    /// estimate and that input (or fall back to the saturated LQR), map, screen. A failed
    /// estimator update is returned as an error after the safety layer has been tripped.
    pub fn step(&mut self, sensors: &SensorFrame<NY>) -> Result<StepOutput<NX, NU>, E::Error> {
        let update = estimate_or_trip(
            &mut self.estimator,
            &mut self.safety,
            &mut self.applied,
            sensors,
        )?;
        let u = self.regulate();
        let (requested, command, safety) =
            actuate(&self.maps, &mut self.safety, &mut self.applied, sensors, &u);
        Ok(StepOutput {
            command,
            requested,
            estimate: self.estimator.state().clone(),
            safety,
            update,
        })
    }

    /// The MPC's command, or the saturated LQR's when the solve failed or did not converge.
    fn regulate(&mut self) -> OVector<f64, Const<NU>> {
        let x = self.estimator.state();
        match self.mpc.plan(x, &self.applied) {
            Ok(solution) if solution.report.converged => {
                self.report = solution.report;
                self.error = None;
                return solution.command;
            }
            Ok(solution) => {
                self.report = solution.report;
                self.error = None;
            }
            Err(e) => {
                self.report = MpcReport::default();
                self.error = Some(e);
            }
        }
        self.fallbacks += 1;
        let mut u = -(&self.fallback_gain * x);
        for i in 0..NU {
            // NaN (an estimate gone bad) becomes 0 rather than reaching the actuators.
            if !u[i].is_finite() {
                u[i] = 0.0;
            }
        }
        self.mpc.saturate(&mut u, &self.applied);
        u
    }
}
