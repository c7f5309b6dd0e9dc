//! [`Planner`]: what [`super::MpcController`] needs of a constrained solver, so the loop runs
//! the plain [`Mpc`] and the rate-limited [`RateMpc`] alike.

use super::error::MpcError;
use super::rate::{RateDim, RateMpc};
use super::solver::{Mpc, MpcSolution};
use super::stage::Stage;
use crate::dims::{Alloc, SquareDim};
use nalgebra::{DefaultAllocator, Dim, DimAdd, OVector};

/// A constrained planner on `NX` states and `NU` inputs.
pub trait Planner<NX: Dim, NU: Dim>
where
    DefaultAllocator: nalgebra::allocator::Allocator<NX> + nalgebra::allocator::Allocator<NU>,
{
    /// Plans from `x0`, `u_prev` being the input applied last step, and returns the first
    /// input (within every input constraint).
    fn plan(
        &mut self,
        x0: &OVector<f64, NX>,
        u_prev: &OVector<f64, NU>,
    ) -> Result<MpcSolution<NU>, MpcError>;

    /// Clips a fallback input `u` to what the constraints allow next (the input box, and the
    /// rate window around `u_prev` when rates are limited).
    fn saturate(&self, u: &mut OVector<f64, NU>, u_prev: &OVector<f64, NU>);
}

impl<NX: SquareDim, NU: Dim, S> Planner<NX, NU> for Mpc<NX, NU, S>
where
    DefaultAllocator: Alloc<NX, NU>,
    S: AsRef<[Stage<NX, NU>]> + AsMut<[Stage<NX, NU>]>,
{
    fn plan(
        &mut self,
        x0: &OVector<f64, NX>,
        _u_prev: &OVector<f64, NU>,
    ) -> Result<MpcSolution<NU>, MpcError> {
        self.solve(x0)
    }

    fn saturate(&self, u: &mut OVector<f64, NU>, _u_prev: &OVector<f64, NU>) {
        let b = self.bounds();
        for i in 0..u.len() {
            u[i] = u[i].clamp(b.u_min[i], b.u_max[i]);
        }
    }
}

impl<NX, NU, S> Planner<NX, NU> for RateMpc<NX, NU, S>
where
    NX: SquareDim + DimAdd<NU>,
    NU: Dim,
    RateDim<NX, NU>: SquareDim,
    DefaultAllocator: Alloc<NX, NU> + Alloc<RateDim<NX, NU>, NU>,
    S: AsRef<[Stage<RateDim<NX, NU>, NU>]> + AsMut<[Stage<RateDim<NX, NU>, NU>]>,
{
    fn plan(
        &mut self,
        x0: &OVector<f64, NX>,
        u_prev: &OVector<f64, NU>,
    ) -> Result<MpcSolution<NU>, MpcError> {
        self.solve(x0, u_prev)
    }

    fn saturate(&self, u: &mut OVector<f64, NU>, u_prev: &OVector<f64, NU>) {
        RateMpc::saturate(self, u, u_prev);
    }
}
