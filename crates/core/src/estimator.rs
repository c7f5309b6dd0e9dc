//! What a [`crate::Controller`] needs from its state estimator: one cycle from the input the
//! hardware received and a sensor frame, and the estimate. The plain [`Kalman`] filter is one;
//! the delayed-measurement filter ([`crate::delayed::DelayedKalman`]), which fuses each sample
//! against the cycle it was taken in, is the other.

use crate::dims::SquareDim;
use crate::hardware::SensorFrame;
use crate::kalman::{Kalman, KalmanAlloc, KalmanError, UpdateReport};
use nalgebra::allocator::Allocator;
use nalgebra::{Const, DefaultAllocator, OVector, U1};

/// A state estimator the loop's controller can drive.
pub trait Estimator<NX: SquareDim, const NU: usize, const NY: usize>
where
    DefaultAllocator: Allocator<NX>,
{
    /// Why a cycle failed (the controller trips its safety layer and returns it).
    type Error: core::fmt::Debug + core::fmt::Display;

    /// One cycle: predict with `applied`, the input the hardware received over the last
    /// period (model units), then fuse the frame's fresh, finite channels.
    fn estimate(
        &mut self,
        applied: &OVector<f64, Const<NU>>,
        sensors: &SensorFrame<NY>,
    ) -> Result<UpdateReport, Self::Error>;

    /// The current estimate.
    fn state(&self) -> &OVector<f64, NX>;
}

impl<NX: SquareDim, const NU: usize, const NY: usize> Estimator<NX, NU, NY>
    for Kalman<NX, Const<NU>, Const<NY>>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    type Error = KalmanError;

    fn estimate(
        &mut self,
        applied: &OVector<f64, Const<NU>>,
        sensors: &SensorFrame<NY>,
    ) -> Result<UpdateReport, KalmanError> {
        self.predict(applied);
        let y = OVector::<f64, Const<NY>>::from_iterator_generic(
            Const::<NY>,
            U1,
            sensors.values.iter().copied(),
        );
        self.update(&y, &sensors.fresh)
    }

    fn state(&self) -> &OVector<f64, NX> {
        Kalman::state(self)
    }
}
