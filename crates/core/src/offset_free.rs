//! The loop's controller with optional integral action: a [`Controller`] whose input reference
//! carries the integrator's feedback, so a constant unknown disturbance is regulated away.
//!
//! Each step sets the controller's reference to `(x_ref, u_ref − k_z z)`, runs the controller
//! (estimate, `u = u_ref − k_z z − K (x̂ − x_ref)`, maps, safety), then advances `z` by the
//! regulated state's error, frozen while the safety layer limited any actuator (anti-windup, see
//! [`crate::integral`]). Without an integrator it is the plain controller, step for step.

use crate::controller::{Controller, StepOutput};
use crate::dims::SquareDim;
use crate::hardware::SensorFrame;
use crate::integral::{IntegralAction, IntegralError};
use crate::kalman::{Kalman, KalmanAlloc, KalmanError};
use crate::safety::Safety;
use nalgebra::{Const, DefaultAllocator, OVector, U1};

/// A [`Controller`] with an optional [`IntegralAction`] on one state of its estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct OffsetFreeController<NX: SquareDim, const NU: usize, const NY: usize>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    controller: Controller<NX, NU, NY>,
    integral: Option<IntegralAction<NU>>,
    x_ref: OVector<f64, NX>,
    u_ref: OVector<f64, Const<NU>>,
}

impl<NX: SquareDim, const NU: usize, const NY: usize> OffsetFreeController<NX, NU, NY>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    /// Wraps `controller` (regulating to zero) with `integral`, or with none. The integrated
    /// state must be a state of the controller's estimate.
    pub fn new(
        controller: Controller<NX, NU, NY>,
        integral: Option<IntegralAction<NU>>,
    ) -> Result<Self, IntegralError> {
        let x_ref = controller.estimator().state() * 0.0;
        if let Some(i) = &integral {
            if i.state() >= x_ref.len() {
                return Err(IntegralError::BadState {
                    state: i.state(),
                    states: x_ref.len(),
                });
            }
        }
        Ok(Self {
            controller,
            integral,
            x_ref,
            u_ref: OVector::zeros_generic(Const::<NU>, U1),
        })
    }

    /// Sets the operating point the regulator holds (the integrator drives the regulated state
    /// to its entry of `x_ref`).
    pub fn set_reference(&mut self, x_ref: OVector<f64, NX>, u_ref: OVector<f64, Const<NU>>) {
        self.x_ref = x_ref;
        self.u_ref = u_ref;
    }

    /// The integrator, if any.
    pub fn integral(&self) -> Option<&IntegralAction<NU>> {
        self.integral.as_ref()
    }

    /// The integrator, mutably (to reset it), if any.
    pub fn integral_mut(&mut self) -> Option<&mut IntegralAction<NU>> {
        self.integral.as_mut()
    }

    /// The safety layer (to re-arm or e-stop).
    pub fn safety_mut(&mut self) -> &mut Safety<NY, NU> {
        self.controller.safety_mut()
    }

    /// The estimator.
    pub fn estimator(&self) -> &Kalman<NX, Const<NU>, Const<NY>> {
        self.controller.estimator()
    }

    /// The controller inside.
    pub fn controller(&self) -> &Controller<NX, NU, NY> {
        &self.controller
    }

    /// One cycle, as [`Controller::step`], with the integrator's feedback added to the input
    /// reference and the integrator advanced after the safety layer has spoken.
    pub fn step(&mut self, sensors: &SensorFrame<NY>) -> Result<StepOutput<NX, NU>, KalmanError> {
        let Some(integral) = self.integral.as_mut() else {
            return self.controller.step(sensors);
        };
        let feedback = integral.feedback();
        let mut u_ref = self.u_ref.clone();
        for (u, f) in u_ref.iter_mut().zip(feedback) {
            *u += f;
        }
        self.controller.set_reference(self.x_ref.clone(), u_ref);
        let out = self.controller.step(sensors)?;
        let state = integral.state();
        let saturated = out.safety.tripped.is_some() || out.safety.limited.iter().any(|&l| l);
        integral.advance(out.estimate[state] - self.x_ref[state], saturated);
        Ok(out)
    }
}
