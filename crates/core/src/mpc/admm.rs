//! One ADMM iteration on the sparse (state-and-input) form of the MPC problem.
//!
//! The splitting is `(x, u) = z` with `z` in the box: the `(x, u)` step is an equality-
//! constrained LQR problem (the dynamics hold exactly) whose linear terms come from `z − y`;
//! it is solved by a backward sweep for the linear cost-to-go and a forward rollout, with the
//! gains cached by [`super::factor`]. The `z` step is a clip to the box, the `y` step a sum.

use super::stage::{Stage, StageAlloc};
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector};

/// Read-only data an iteration needs.
pub(crate) struct Problem<'a, NX: Dim, NU: Dim>
where
    DefaultAllocator: StageAlloc<NX, NU> + nalgebra::allocator::Allocator<NX, NU>,
{
    pub a: &'a OMatrix<f64, NX, NX>,
    pub b: &'a OMatrix<f64, NX, NU>,
    pub rho_x: &'a OVector<f64, NX>,
    pub rho_u: &'a OVector<f64, NU>,
    pub x_min: &'a OVector<f64, NX>,
    pub x_max: &'a OVector<f64, NX>,
    pub u_min: &'a OVector<f64, NU>,
    pub u_max: &'a OVector<f64, NU>,
    pub relaxation: f64,
}

/// Scratch vectors, owned by the solver so an iteration allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Scratch<NX: Dim, NU: Dim>
where
    DefaultAllocator: StageAlloc<NX, NU>,
{
    pub p: OVector<f64, NX>,
    pub p_prev: OVector<f64, NX>,
    pub x: OVector<f64, NX>,
    pub g: OVector<f64, NU>,
    pub r: OVector<f64, NU>,
}

/// Residuals of one iteration and the scales their tolerances are relative to (∞-norms).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Residuals {
    /// `max |(x, u) − z|` over bounded components.
    pub primal: f64,
    /// `max ρ |z − z_prev|`.
    pub dual: f64,
    /// `max(|(x, u)|, |z|)` over bounded components.
    pub primal_scale: f64,
    /// `max ρ |y|`.
    pub dual_scale: f64,
}

/// The linear term `−ρ (z − y)` of the penalty, where bounded (ρ = 0 elsewhere).
fn penalty_term<D: Dim>(
    out: &mut OVector<f64, D>,
    rho: &OVector<f64, D>,
    z: &OVector<f64, D>,
    y: &OVector<f64, D>,
) where
    DefaultAllocator: nalgebra::allocator::Allocator<D>,
{
    for i in 0..out.len() {
        out[i] = -rho[i] * (z[i] - y[i]);
    }
}

/// Backward sweep: feed-forwards `d_k` from the linear cost-to-go `p_{k+1}`.
pub(crate) fn backward<NX: Dim, NU: Dim>(
    pb: &Problem<'_, NX, NU>,
    stages: &mut [Stage<NX, NU>],
    s: &mut Scratch<NX, NU>,
) where
    DefaultAllocator: StageAlloc<NX, NU> + nalgebra::allocator::Allocator<NX, NU>,
{
    let n = stages.len();
    // Terminal linear term: x_N's penalty only (P has no linear term).
    let last = &stages[n - 1];
    penalty_term(&mut s.p, pb.rho_x, &last.z_x, &last.y_x);
    for k in (0..n).rev() {
        let st = &mut stages[k];
        penalty_term(&mut s.r, pb.rho_u, &st.z_u, &st.y_u);
        // g = Bᵀ p_{k+1} + r_k ; d_k = S_k⁻¹ g.
        s.g.gemv_tr(1.0, pb.b, &s.p, 0.0);
        s.g += &s.r;
        st.d.gemv(1.0, &st.s_inv, &s.g, 0.0);
        if k == 0 {
            break;
        }
        // p_k = q_k + (A − B K_k)ᵀ p_{k+1} − K_kᵀ r_k, q_k from x_k (held by stage k − 1).
        s.p_prev.gemv_tr(1.0, &st.closed, &s.p, 0.0);
        s.p_prev.gemv_tr(-1.0, &st.gain, &s.r, 1.0);
        core::mem::swap(&mut s.p, &mut s.p_prev);
        let before = &stages[k - 1];
        for i in 0..s.p.len() {
            s.p[i] -= pb.rho_x[i] * (before.z_x[i] - before.y_x[i]);
        }
    }
}

/// Forward rollout from `x0`: `u_k = −K_k x_k − d_k`, `x_{k+1} = A x_k + B u_k`.
pub(crate) fn forward<NX: Dim, NU: Dim>(
    pb: &Problem<'_, NX, NU>,
    x0: &OVector<f64, NX>,
    stages: &mut [Stage<NX, NU>],
    s: &mut Scratch<NX, NU>,
) where
    DefaultAllocator: StageAlloc<NX, NU> + nalgebra::allocator::Allocator<NX, NU>,
{
    s.x.copy_from(x0);
    for st in stages.iter_mut() {
        st.u.gemv(-1.0, &st.gain, &s.x, 0.0);
        st.u -= &st.d;
        st.x.gemv(1.0, pb.a, &s.x, 0.0);
        st.x.gemv(1.0, pb.b, &st.u, 1.0);
        s.x.copy_from(&st.x);
    }
}

/// The relaxed `z` and `y` steps of one block (an input or a state), accumulating residuals.
#[allow(clippy::too_many_arguments)]
fn project_block<D: Dim>(
    v: &OVector<f64, D>,
    z: &mut OVector<f64, D>,
    y: &mut OVector<f64, D>,
    rho: &OVector<f64, D>,
    lo: &OVector<f64, D>,
    hi: &OVector<f64, D>,
    alpha: f64,
    res: &mut Residuals,
) where
    DefaultAllocator: nalgebra::allocator::Allocator<D>,
{
    for i in 0..v.len() {
        if rho[i] == 0.0 {
            continue; // unbounded component: no copy, no multiplier
        }
        let relaxed = alpha * v[i] + (1.0 - alpha) * z[i];
        let z_new = (relaxed + y[i]).clamp(lo[i], hi[i]);
        y[i] += relaxed - z_new;
        res.dual = res.dual.max(rho[i] * (z_new - z[i]).abs());
        res.primal = res.primal.max((v[i] - z_new).abs());
        res.primal_scale = res.primal_scale.max(v[i].abs()).max(z_new.abs());
        res.dual_scale = res.dual_scale.max(rho[i] * y[i].abs());
        z[i] = z_new;
    }
}

/// The `z` and `y` steps over the horizon; returns the residuals.
pub(crate) fn project<NX: Dim, NU: Dim>(
    pb: &Problem<'_, NX, NU>,
    stages: &mut [Stage<NX, NU>],
) -> Residuals
where
    DefaultAllocator: StageAlloc<NX, NU> + nalgebra::allocator::Allocator<NX, NU>,
{
    let mut res = Residuals::default();
    for st in stages.iter_mut() {
        project_block(
            &st.u,
            &mut st.z_u,
            &mut st.y_u,
            pb.rho_u,
            pb.u_min,
            pb.u_max,
            pb.relaxation,
            &mut res,
        );
        project_block(
            &st.x,
            &mut st.z_x,
            &mut st.y_x,
            pb.rho_x,
            pb.x_min,
            pb.x_max,
            pb.relaxation,
            &mut res,
        );
    }
    res
}
