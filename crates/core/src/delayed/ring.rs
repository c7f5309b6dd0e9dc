//! The fixed-lag buffer: for each of the last `L` cycles, the filter's state before that
//! cycle's update, the input applied after it, and the measurements taken in it.

use crate::dims::SquareDim;
use crate::kalman::{Kalman, KalmanAlloc, Snapshot};
use nalgebra::{Const, DefaultAllocator, OVector, U1};

/// One cycle of history.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Slot<NX: SquareDim, const NU: usize, const NY: usize>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    /// The filter after this cycle's prediction, before its update.
    pub prior: Snapshot<NX, Const<NY>>,
    /// The input applied from this cycle to the next (known one cycle later).
    pub input: OVector<f64, Const<NU>>,
    /// The measurements taken in this cycle (zero where absent).
    pub y: OVector<f64, Const<NY>>,
    /// Which channels have a measurement taken in this cycle.
    pub fresh: [bool; NY],
}

/// `L` slots, the slot of cycle `c` at `c mod L`; cycles are counted from 1 (the first step).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Ring<NX: SquareDim, const NU: usize, const NY: usize, const L: usize>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    slots: [Slot<NX, NU, NY>; L],
}

impl<NX: SquareDim, const NU: usize, const NY: usize, const L: usize> Ring<NX, NU, NY, L>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    /// An empty ring, every slot shaped like `filter`'s state.
    pub fn new(filter: &Kalman<NX, Const<NU>, Const<NY>>) -> Self {
        let template = Slot {
            prior: filter.snapshot(),
            input: OVector::zeros_generic(Const::<NU>, U1),
            y: OVector::zeros_generic(Const::<NY>, U1),
            fresh: [false; NY],
        };
        Self {
            slots: core::array::from_fn(|_| template.clone()),
        }
    }

    /// The oldest cycle still held when `now` is the newest (cycle 0 is before the start and
    /// never held).
    pub fn oldest(now: u64) -> u64 {
        (now + 1).saturating_sub(L as u64).max(1)
    }

    /// Whether cycle `c` is held when `now` is the newest.
    pub fn holds(now: u64, c: u64) -> bool {
        c >= Self::oldest(now) && c <= now
    }

    fn index(c: u64) -> usize {
        (c % L as u64) as usize
    }

    /// The slot of cycle `c` (the caller checks [`Self::holds`]).
    pub fn get(&self, c: u64) -> &Slot<NX, NU, NY> {
        &self.slots[Self::index(c)]
    }

    /// The slot of cycle `c`, to change.
    pub fn get_mut(&mut self, c: u64) -> &mut Slot<NX, NU, NY> {
        &mut self.slots[Self::index(c)]
    }
}
