//! [`MpcProblem`]: the data one constrained MPC is built on (model, weights, bounds), checked
//! once and owned by value, so the plain solver and the rate-limited one (which builds the
//! augmented problem) hold and check it the same way.

use super::bounds::MpcBounds;
use super::error::MpcError;
use super::solver::MpcModel;
use crate::dims::{expect_finite, expect_shape, Alloc, SquareDim};
use nalgebra::{DefaultAllocator, Dim, OMatrix};

/// `x+ = A x + B u`, stage cost `xᵀQx + uᵀRu`, terminal cost `xᵀPx`, within `bounds`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MpcProblem<NX: SquareDim, NU: Dim>
where
    DefaultAllocator: Alloc<NX, NU>,
{
    pub a: OMatrix<f64, NX, NX>,
    pub b: OMatrix<f64, NX, NU>,
    pub q: OMatrix<f64, NX, NX>,
    pub r: OMatrix<f64, NU, NU>,
    pub p: OMatrix<f64, NX, NX>,
    pub bounds: MpcBounds<NX, NU>,
}

impl<NX: SquareDim, NU: Dim> MpcProblem<NX, NU>
where
    DefaultAllocator: Alloc<NX, NU>,
{
    /// A copy of `model` within `bounds`, after checking shapes, finiteness and windows.
    pub fn new(model: &MpcModel<'_, NX, NU>, bounds: MpcBounds<NX, NU>) -> Result<Self, MpcError> {
        let problem = Self {
            a: model.a.clone(),
            b: model.b.clone(),
            q: model.q.clone(),
            r: model.r.clone(),
            p: model.p.clone(),
            bounds,
        };
        problem.check()?;
        Ok(problem)
    }

    /// Shapes and finiteness of the model and weights, shapes and windows of the bounds.
    pub fn check(&self) -> Result<(), MpcError> {
        let (n, k) = self.b.shape();
        expect_shape("A", &self.a, n, n)?;
        expect_shape("Q", &self.q, n, n)?;
        expect_shape("R", &self.r, k, k)?;
        expect_shape("P", &self.p, n, n)?;
        expect_finite("A", &self.a)?;
        expect_finite("B", &self.b)?;
        expect_finite("Q", &self.q)?;
        expect_finite("R", &self.r)?;
        expect_finite("P", &self.p)?;
        let b = &self.bounds;
        expect_shape("u_min", &b.u_min, k, 1)?;
        expect_shape("u_max", &b.u_max, k, 1)?;
        expect_shape("x_min", &b.x_min, n, 1)?;
        expect_shape("x_max", &b.x_max, n, 1)?;
        b.validate()
    }

    /// States `n_x`.
    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// Inputs `n_u`.
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }
}
