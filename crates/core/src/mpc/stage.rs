//! One stage of the horizon: the cached factorization for input `u_k` and state `x_{k+1}`, and
//! the ADMM iterates that belong to them. The caller owns the stages (a fixed array in the loop,
//! a `Vec` in the bindings), so the horizon's memory is sized at compile time and never grows.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector, U1};

/// The allocations a stage needs.
pub trait StageAlloc<NX: Dim, NU: Dim>:
    Allocator<NX, NX> + Allocator<NU, NX> + Allocator<NU, NU> + Allocator<NX> + Allocator<NU>
{
}

impl<NX: Dim, NU: Dim> StageAlloc<NX, NU> for DefaultAllocator where
    DefaultAllocator:
        Allocator<NX, NX> + Allocator<NU, NX> + Allocator<NU, NU> + Allocator<NX> + Allocator<NU>
{
}

/// Stage `k` of the horizon (see the module docs of [`super`]). Build a buffer of them with
/// [`Stage::zeros`] or [`Stage::array`]; the solver fills them.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage<NX: Dim, NU: Dim>
where
    DefaultAllocator: StageAlloc<NX, NU>,
{
    /// ADMM subproblem gain `K_k = S_k⁻¹ BᵀP̃_{k+1}A`.
    pub(crate) gain: OMatrix<f64, NU, NX>,
    /// Its closed loop `A − B K_k`.
    pub(crate) closed: OMatrix<f64, NX, NX>,
    /// `S_k⁻¹ = (R̃ + BᵀP̃_{k+1}B)⁻¹`.
    pub(crate) s_inv: OMatrix<f64, NU, NU>,
    /// The unconstrained problem's gain at this stage (the LQR gain when `P` solves the DARE).
    pub(crate) plain_gain: OMatrix<f64, NU, NX>,
    /// Feed-forward `d_k` of the subproblem: `u_k = −K_k x_k − d_k`.
    pub(crate) d: OVector<f64, NU>,
    /// Input iterate `u_k` (satisfies the dynamics).
    pub(crate) u: OVector<f64, NU>,
    /// Its projection onto the input box.
    pub(crate) z_u: OVector<f64, NU>,
    /// Its scaled multiplier.
    pub(crate) y_u: OVector<f64, NU>,
    /// State iterate `x_{k+1}`.
    pub(crate) x: OVector<f64, NX>,
    /// Its projection onto the state box.
    pub(crate) z_x: OVector<f64, NX>,
    /// Its scaled multiplier.
    pub(crate) y_x: OVector<f64, NX>,
}

impl<NX: Dim, NU: Dim> Stage<NX, NU>
where
    DefaultAllocator: StageAlloc<NX, NU>,
{
    /// An empty stage for `nx` states and `nu` inputs.
    pub fn zeros(nx: NX, nu: NU) -> Self {
        Self {
            gain: OMatrix::zeros_generic(nu, nx),
            closed: OMatrix::zeros_generic(nx, nx),
            s_inv: OMatrix::zeros_generic(nu, nu),
            plain_gain: OMatrix::zeros_generic(nu, nx),
            d: OVector::zeros_generic(nu, U1),
            u: OVector::zeros_generic(nu, U1),
            z_u: OVector::zeros_generic(nu, U1),
            y_u: OVector::zeros_generic(nu, U1),
            x: OVector::zeros_generic(nx, U1),
            z_x: OVector::zeros_generic(nx, U1),
            y_x: OVector::zeros_generic(nx, U1),
        }
    }

    /// A fixed buffer of `N` empty stages (the loop's horizon, on the stack or in a static).
    pub fn array<const N: usize>(nx: NX, nu: NU) -> [Self; N] {
        core::array::from_fn(|_| Self::zeros(nx, nu))
    }

    /// The planned input `u_k` (the dynamics-consistent iterate).
    pub fn input(&self) -> &OVector<f64, NU> {
        &self.u
    }

    /// The planned state `x_{k+1}`.
    pub fn state(&self) -> &OVector<f64, NX> {
        &self.x
    }
}
