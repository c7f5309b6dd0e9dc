//! Box constraints: every input within its actuator limits, optionally every state within a
//! window (leg angle limits). An infinite end is no bound.

use super::error::MpcError;
use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OVector};

/// The windows `u_min ≤ u_k ≤ u_max` (k = 0..N−1) and `x_min ≤ x_k ≤ x_max` (k = 1..N), in
/// model units. Infinite ends are allowed (no bound); NaN is not.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcBounds<NX: Dim, NU: Dim>
where
    DefaultAllocator: Allocator<NX> + Allocator<NU>,
{
    /// Lowest input, per input.
    pub u_min: OVector<f64, NU>,
    /// Highest input, per input.
    pub u_max: OVector<f64, NU>,
    /// Lowest state, per state (−∞: none).
    pub x_min: OVector<f64, NX>,
    /// Highest state, per state (+∞: none).
    pub x_max: OVector<f64, NX>,
}

impl<NX: Dim, NU: Dim> MpcBounds<NX, NU>
where
    DefaultAllocator: Allocator<NX> + Allocator<NU>,
{
    /// Symmetric input limits `|u_i| ≤ limit_i` and no state bound.
    pub fn symmetric_inputs(nx: NX, limit: OVector<f64, NU>) -> Self {
        let u_min = -&limit;
        Self {
            u_min,
            u_max: limit,
            x_min: OVector::from_element_generic(nx, nalgebra::U1, f64::NEG_INFINITY),
            x_max: OVector::from_element_generic(nx, nalgebra::U1, f64::INFINITY),
        }
    }

    /// Checks that no end is NaN and every window is non-empty.
    pub(crate) fn validate(&self) -> Result<(), MpcError> {
        check_windows("input", &self.u_min, &self.u_max)?;
        check_windows("state", &self.x_min, &self.x_max)
    }
}

fn check_windows<D: Dim>(
    kind: &'static str,
    lo: &OVector<f64, D>,
    hi: &OVector<f64, D>,
) -> Result<(), MpcError>
where
    DefaultAllocator: Allocator<D>,
{
    for (index, (l, h)) in lo.iter().zip(hi.iter()).enumerate() {
        // An unordered pair (NaN at either end) is as bad as an empty window.
        let ordered = matches!(
            l.partial_cmp(h),
            Some(core::cmp::Ordering::Less | core::cmp::Ordering::Equal)
        );
        if !ordered || *l == f64::INFINITY || *h == f64::NEG_INFINITY {
            return Err(MpcError::BadBound { kind, index });
        }
    }
    Ok(())
}

/// Whether a window constrains at all.
pub(crate) fn bounded(lo: f64, hi: f64) -> bool {
    lo > f64::NEG_INFINITY || hi < f64::INFINITY
}
