//! Everything about a filter that changes from one cycle to the next, saved and restored as a
//! whole, so that a filter can be rewound to an earlier cycle and run forward again
//! ([`crate::delayed`]) and land on exactly the numbers it would have reached had every
//! measurement been on time.
//!
//! The gate's memory and the per-channel counters are part of it: a replayed update must see
//! the same run of rejections as the first pass did, and a rejection counted on the first pass
//! must not be counted again when the update is replayed.

use super::{Kalman, KalmanAlloc};
use crate::dims::SquareDim;
use crate::gate::GateState;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector};

/// The mutable part of a [`Kalman`]: estimate, covariance, gate memory, counters.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Snapshot<NX: Dim, NY: Dim>
where
    DefaultAllocator: nalgebra::allocator::Allocator<NX, NX>
        + nalgebra::allocator::Allocator<NX>
        + nalgebra::allocator::Allocator<NY>,
{
    x: OVector<f64, NX>,
    p: OMatrix<f64, NX, NX>,
    screen: GateState,
    rejections: OVector<u32, NY>,
    readmissions: OVector<u32, NY>,
}

impl<NX: SquareDim, NU: Dim, NY: Dim> Kalman<NX, NU, NY>
where
    DefaultAllocator: KalmanAlloc<NX, NU, NY>,
{
    /// A copy of the filter's mutable state.
    pub(crate) fn snapshot(&self) -> Snapshot<NX, NY> {
        Snapshot {
            x: self.x.clone(),
            p: self.p.clone(),
            screen: self.screen.clone(),
            rejections: self.rejections.clone(),
            readmissions: self.readmissions.clone(),
        }
    }

    /// Saves the mutable state into `into` in place (no allocation with fixed sizes).
    pub(crate) fn save(&self, into: &mut Snapshot<NX, NY>) {
        into.x.copy_from(&self.x);
        into.p.copy_from(&self.p);
        into.screen.clone_from(&self.screen);
        into.rejections.copy_from(&self.rejections);
        into.readmissions.copy_from(&self.readmissions);
    }

    /// Puts the filter back in the state `from` was saved in.
    pub(crate) fn restore(&mut self, from: &Snapshot<NX, NY>) {
        self.x.copy_from(&from.x);
        self.p.copy_from(&from.p);
        self.screen.clone_from(&from.screen);
        self.rejections.copy_from(&from.rejections);
        self.readmissions.copy_from(&from.readmissions);
    }
}
