//! The delayed-measurement filter as a [`crate::Controller`]'s estimator.

use super::error::DelayError;
use super::filter::DelayedKalman;
use crate::dims::SquareDim;
use crate::estimator::Estimator;
use crate::hardware::SensorFrame;
use crate::kalman::{KalmanAlloc, UpdateReport};
use nalgebra::{Const, DefaultAllocator, OVector};

impl<NX: SquareDim, const NU: usize, const NY: usize, const L: usize> Estimator<NX, NU, NY>
    for DelayedKalman<NX, NU, NY, L>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    type Error = DelayError;

    /// [`DelayedKalman::step_frame`], each fresh channel taken its nominal latency ago. A
    /// fresh non-finite value is left out, as the plain filter leaves it out (the safety layer
    /// sees it in the frame and trips): a controller's cycle does not fail on a sensor's NaN.
    fn estimate(
        &mut self,
        applied: &OVector<f64, Const<NU>>,
        sensors: &SensorFrame<NY>,
    ) -> Result<UpdateReport, DelayError> {
        let mut frame = *sensors;
        for (fresh, value) in frame.fresh.iter_mut().zip(&frame.values) {
            *fresh &= value.is_finite();
        }
        Ok(self.step_frame(applied, &frame)?.update)
    }

    fn state(&self) -> &OVector<f64, NX> {
        DelayedKalman::state(self)
    }
}
