//! [`MpcController`]: the loop's controller with the MPC in place of the LQR gain, the same
//! step shape as [`crate::Controller`] (estimate, regulate, map, screen by safety), and the
//! saturated LQR as its fallback when a solve does not converge.

use super::error::MpcError;
use super::solver::{Mpc, MpcReport};
use super::stage::Stage;
use crate::actuator::ActuatorMap;
use crate::controller::StepOutput;
use crate::dims::{Alloc, SquareDim};
use crate::hardware::SensorFrame;
use crate::kalman::{Kalman, KalmanAlloc, KalmanError};
use crate::safety::Safety;
use nalgebra::{Const, DefaultAllocator, OMatrix, OVector, U1};

/// Estimator + MPC regulator (to `x = 0`) + actuator maps + safety. The MPC's bounds are in
/// model units (what the actuator maps take); the safety layer still screens the result.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcController<NX: SquareDim, const NU: usize, const NY: usize, S>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>> + Alloc<NX, Const<NU>>,
{
    estimator: Kalman<NX, Const<NU>, Const<NY>>,
    mpc: Mpc<NX, Const<NU>, S>,
    fallback_gain: OMatrix<f64, Const<NU>, NX>,
    maps: [ActuatorMap; NU],
    safety: Safety<NY, NU>,
    /// The input, in model units, that the hardware actually received last cycle.
    applied: OVector<f64, Const<NU>>,
    report: MpcReport,
    error: Option<MpcError>,
    fallbacks: u64,
}

impl<NX: SquareDim, const NU: usize, const NY: usize, S> MpcController<NX, NU, NY, S>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>> + Alloc<NX, Const<NU>>,
    S: AsRef<[Stage<NX, Const<NU>>]> + AsMut<[Stage<NX, Const<NU>>]>,
{
    /// Assembles the controller; `fallback_gain` is the LQR gain `K` used (clipped to the MPC's
    /// input box) on a cycle whose solve did not converge.
    pub fn new(
        estimator: Kalman<NX, Const<NU>, Const<NY>>,
        mpc: Mpc<NX, Const<NU>, S>,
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
    pub fn estimator(&self) -> &Kalman<NX, Const<NU>, Const<NY>> {
        &self.estimator
    }

    /// The MPC (its plan, settings, bounds).
    pub fn mpc(&self) -> &Mpc<NX, Const<NU>, S> {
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

    /// One cycle: predict with last cycle's applied input, update with `sensors`, solve the
    /// MPC from the estimate (or fall back to the saturated LQR), map, screen. A failed
    /// estimator update is returned as an error after the safety layer has been tripped.
    pub fn step(&mut self, sensors: &SensorFrame<NY>) -> Result<StepOutput<NX, NU>, KalmanError> {
        self.estimator.predict(&self.applied);
        let y = OVector::<f64, Const<NY>>::from_iterator_generic(
            Const::<NY>,
            U1,
            sensors.values.iter().copied(),
        );
        let update = match self.estimator.update(&y, &sensors.fresh) {
            Ok(report) => report,
            Err(e) => {
                self.safety.estop();
                self.applied.fill(0.0);
                return Err(e);
            }
        };
        let u = self.regulate();
        let requested: [f64; NU] = core::array::from_fn(|i| self.maps[i].to_actuator(u[i]));
        let (command, safety) = self.safety.check(sensors, &requested);
        for i in 0..NU {
            self.applied[i] = if command.enable {
                self.maps[i].to_model(command.values[i])
            } else {
                0.0
            };
        }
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
        match self.mpc.solve(x) {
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
        let b = self.mpc.bounds();
        for i in 0..NU {
            // NaN (an estimate gone bad) becomes 0 rather than reaching the actuators.
            u[i] = if u[i].is_finite() {
                u[i].clamp(b.u_min[i], b.u_max[i])
            } else {
                0.0
            };
        }
        u
    }
}
