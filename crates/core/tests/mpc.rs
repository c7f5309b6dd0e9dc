//! The constrained MPC: exact LQR when no bound is active, bounds never violated, agreement
//! with an independent solver of the condensed QP, warm start, typed errors.

mod doggo_plant;

use doggo_plant::doggo;
use nalgebra::{DMatrix, DVector, SMatrix, SVector, U2, U6};
use upright_core::dlqr;
use upright_core::mpc::{Mpc, MpcBounds, MpcError, MpcModel, MpcSettings, Stage};

type DoggoMpc<const N: usize> = Mpc<U6, U2, [Stage<U6, U2>; N]>;

fn doggo_mpc<const N: usize>(
    limit: f64,
    settings: MpcSettings,
) -> (DoggoMpc<N>, SMatrix<f64, 2, 6>) {
    let (a, b, q, r) = doggo();
    let lqr = dlqr(&a, &b, &q, &r).expect("dlqr");
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &lqr.p,
    };
    let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(limit));
    let mpc = Mpc::new(&model, bounds, settings, N, Stage::array::<N>(U6, U2)).expect("mpc");
    (mpc, lqr.k)
}

/// A deterministic pseudo-random sequence in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn tight(max_iterations: u32) -> MpcSettings {
    MpcSettings {
        max_iterations,
        eps_abs: 1e-10,
        eps_rel: 1e-10,
        ..MpcSettings::default()
    }
}

fn random_state(rng: &mut Lcg, scale: f64) -> SVector<f64, 6> {
    SVector::<f64, 6>::from_fn(|i, _| rng.next() * if i < 3 { scale } else { 10.0 * scale })
}

#[test]
fn unconstrained_mpc_is_the_lqr_gain() {
    let mut rng = Lcg(1);
    for limit in [f64::INFINITY, 1e6] {
        let (mut mpc20, k) = doggo_mpc::<20>(limit, MpcSettings::default());
        let (mut mpc50, _) = doggo_mpc::<50>(limit, MpcSettings::default());
        for _ in 0..50 {
            let x0 = random_state(&mut rng, 0.05);
            let lqr = -(k * x0);
            for solution in [mpc20.solve(&x0).unwrap(), mpc50.solve(&x0).unwrap()] {
                assert!(solution.report.unconstrained && solution.report.converged);
                assert_eq!(solution.report.iterations, 0);
                let err = (solution.command - lqr).amax();
                assert!(err <= 1e-9 * lqr.amax().max(1.0), "|u - (-Kx)| = {err:e}");
            }
        }
    }
}

#[test]
fn the_command_never_leaves_the_input_box() {
    let mut rng = Lcg(2);
    // Budgets from 1 iteration (far from converged) to plenty; states far outside the
    // linear range so every input saturates.
    for budget in [1, 2, 5, 50, 500] {
        let (mut mpc, _) = doggo_mpc::<20>(0.5, tight(budget));
        for _ in 0..50 {
            let x0 = random_state(&mut rng, 0.5);
            let s = mpc.solve(&x0).unwrap();
            for u in s.command.iter() {
                assert!((-0.5..=0.5).contains(u), "command {u} outside ±0.5");
            }
        }
    }
}

/// An independent solver of the same problem: the condensed QP in the inputs alone, solved by
/// accelerated projected gradient (FISTA) to high accuracy. Input bounds only.
#[allow(clippy::too_many_arguments)]
fn condensed_qp(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
    x0: &DVector<f64>,
    n: usize,
    limit: &DVector<f64>,
) -> DVector<f64> {
    let (nx, nu) = b.shape();
    // x_k = Φ_k x0 + Γ_k u  for k = 0..=N.
    let mut phi = vec![DMatrix::<f64>::identity(nx, nx)];
    let mut gamma = vec![DMatrix::<f64>::zeros(nx, n * nu)];
    for k in 0..n {
        phi.push(a * &phi[k]);
        let mut g = a * &gamma[k];
        g.view_mut((0, k * nu), (nx, nu)).copy_from(b);
        gamma.push(g);
    }
    let mut h = DMatrix::<f64>::zeros(n * nu, n * nu);
    let mut f = DVector::<f64>::zeros(n * nu);
    for k in 1..=n {
        let w = if k == n { p } else { q };
        h += gamma[k].transpose() * w * &gamma[k];
        f += gamma[k].transpose() * w * &phi[k] * x0;
    }
    for k in 0..n {
        h.view_mut((k * nu, k * nu), (nu, nu)).add_assign(r);
    }
    let lipschitz = h.clone().symmetric_eigen().eigenvalues.amax();
    let clip = |v: &DVector<f64>| {
        DVector::from_fn(v.len(), |i, _| v[i].clamp(-limit[i % nu], limit[i % nu]))
    };
    let (mut u, mut v, mut t) = (DVector::zeros(n * nu), DVector::zeros(n * nu), 1.0f64);
    for _ in 0..200_000 {
        let next = clip(&(&v - (&h * &v + &f) / lipschitz));
        let t_next = (1.0 + (1.0 + 4.0 * t * t).sqrt()) / 2.0;
        v = &next + (&next - &u) * ((t - 1.0) / t_next);
        let change = (&next - &u).amax();
        u = next;
        t = t_next;
        if change < 1e-14 {
            break;
        }
    }
    u
}

use std::ops::AddAssign;

#[test]
fn constrained_plan_matches_an_independent_qp_solver() {
    use nalgebra::{Dyn, U1};
    let mut rng = Lcg(3);
    for case in 0..20 {
        let (nx, nu, n) = (2 + case % 4, 1 + case % 2, 8 + case % 5);
        // A random lightly unstable plant, random positive definite weights.
        let a = DMatrix::from_fn(nx, nx, |i, j| {
            (if i == j { 1.0 } else { 0.0 }) + 0.2 * rng.next()
        });
        let b = DMatrix::from_fn(nx, nu, |_, _| rng.next());
        let lq = DMatrix::from_fn(nx, nx, |_, _| rng.next());
        let q = &lq * lq.transpose() + DMatrix::identity(nx, nx) * 0.1;
        let r = DMatrix::from_diagonal(&DVector::from_fn(nu, |_, _| 0.5 + rng.next().abs()));
        let lqr = dlqr(&a, &b, &q, &r).expect("random plant is stabilizable");
        let x0 = DVector::from_fn(nx, |_, _| 3.0 * rng.next());
        let unconstrained = -(&lqr.k * &x0);
        // Limits at 30-80 % of the LQR's first move: the bound is active.
        let limit = DVector::from_fn(nu, |i, _| {
            (unconstrained[i].abs() * (0.55 + 0.25 * rng.next())).max(0.05)
        });
        let model = MpcModel {
            a: &a,
            b: &b,
            q: &q,
            r: &r,
            p: &lqr.p,
        };
        let bounds = MpcBounds::symmetric_inputs(Dyn(nx), limit.clone());
        let stages = vec![Stage::zeros(Dyn(nx), Dyn(nu)); n];
        let mut mpc = Mpc::new(&model, bounds, tight(20_000), n, stages).unwrap();
        let s = mpc.solve(&x0).unwrap();
        assert!(s.report.converged, "case {case}: {:?}", s.report);
        let truth = condensed_qp(&a, &b, &q, &r, &lqr.p, &x0, n, &limit);
        let scale = truth.amax().max(1.0);
        for (k, stage) in mpc.plan().iter().enumerate() {
            for i in 0..nu {
                let (mine, theirs) = (stage.input()[i], truth[k * nu + i]);
                assert!(
                    (mine - theirs).abs() <= 1e-6 * scale,
                    "case {case} u[{k}][{i}] = {mine} vs {theirs}"
                );
            }
        }
        let _ = U1;
    }
}

#[test]
fn state_bounds_hold_along_the_plan() {
    let (a, b, q, r) = doggo();
    let lqr = dlqr(&a, &b, &q, &r).unwrap();
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &lqr.p,
    };
    let mut bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(f64::INFINITY));
    // The LQR's plan moves the hip angle (state 2) up to `widest`; bound it at half that.
    let x0 = SVector::<f64, 6>::from_row_slice(&[0.01, 0.0, 0.0, 0.0, 0.0, -0.5]);
    let mut x = x0;
    let mut widest = 0.0f64;
    for _ in 0..20 {
        x = (a - b * lqr.k) * x;
        widest = widest.max(x[2].abs());
    }
    assert!(widest > 0.0);
    let bound = 0.5 * widest;
    (bounds.x_min[2], bounds.x_max[2]) = (-bound, bound);
    let mut mpc: DoggoMpc<20> = Mpc::new(
        &model,
        bounds,
        tight(20_000),
        20,
        Stage::array::<20>(U6, U2),
    )
    .unwrap();
    let s = mpc.solve(&x0).unwrap();
    println!("P diag {:?}", lqr.p.diagonal().as_slice());
    println!("REPORT {:?}", s.report);
    assert!(
        !s.report.unconstrained,
        "the bound must be active for the test to mean anything"
    );
    assert!(s.report.converged, "{:?}", s.report);
    for stage in mpc.plan() {
        assert!(
            stage.state()[2].abs() <= bound + 1e-8,
            "|x2| = {} above {bound}",
            stage.state()[2]
        );
        let _ = stage.input();
    }
}

/// Closed-loop iterations over a saturated recovery, warm or cold.
fn closed_loop_iterations(warm_start: bool) -> u32 {
    let settings = MpcSettings {
        warm_start,
        ..MpcSettings::default()
    };
    let (mut mpc, _) = doggo_mpc::<20>(0.5, settings);
    let (a, b, _, _) = doggo();
    let mut x = SVector::<f64, 6>::from_row_slice(&[0.006, -0.003, 0.003, 0.0, 0.0, 0.0]);
    let mut total = 0;
    for _ in 0..200 {
        let s = mpc.solve(&x).unwrap();
        total += s.report.iterations;
        x = a * x + b * s.command;
    }
    assert!(
        x[0].abs() < 1e-3 && x.amax() < 0.1,
        "the recovery succeeded: x = {x}"
    );
    total
}

#[test]
fn warm_start_reduces_iterations() {
    let (warm, cold) = (closed_loop_iterations(true), closed_loop_iterations(false));
    assert!(cold > 0, "the bounds were active");
    assert!(
        warm * 10 < cold * 7,
        "warm {warm} vs cold {cold} iterations"
    );
}

#[test]
fn bad_input_is_a_typed_error() {
    let (mut mpc, _) = doggo_mpc::<20>(0.5, MpcSettings::default());
    let mut x0 = SVector::<f64, 6>::repeat(0.01);
    x0[3] = f64::NAN;
    match mpc.solve(&x0) {
        Err(MpcError::NonFinite(e)) => assert_eq!((e.name, e.row), ("x0", 3)),
        other => panic!("{other:?}"),
    }
    x0[3] = f64::INFINITY;
    assert!(matches!(mpc.solve(&x0), Err(MpcError::NonFinite(_))));

    let (a, b, q, r) = doggo();
    let p = dlqr(&a, &b, &q, &r).unwrap().p;
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &p,
    };
    let ok = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(0.5));
    let build = |bounds: MpcBounds<U6, U2>, settings: MpcSettings, horizon: usize| {
        Mpc::new(
            &model,
            bounds,
            settings,
            horizon,
            Stage::array::<10>(U6, U2),
        )
        .map(|_| ())
    };
    let mut flipped = ok.clone();
    flipped.u_min[1] = 1.0;
    assert_eq!(
        build(flipped, MpcSettings::default(), 10),
        Err(MpcError::BadBound {
            kind: "input",
            index: 1
        })
    );
    let mut nan = ok.clone();
    nan.x_max[4] = f64::NAN;
    assert_eq!(
        build(nan, MpcSettings::default(), 10),
        Err(MpcError::BadBound {
            kind: "state",
            index: 4
        })
    );
    for horizon in [0, 11] {
        assert_eq!(
            build(ok.clone(), MpcSettings::default(), horizon),
            Err(MpcError::BadHorizon {
                horizon,
                capacity: 10
            })
        );
    }
    for (name, settings) in [
        (
            "max_iterations",
            MpcSettings {
                max_iterations: 0,
                ..MpcSettings::default()
            },
        ),
        (
            "rho",
            MpcSettings {
                rho: f64::NAN,
                ..MpcSettings::default()
            },
        ),
        (
            "relaxation",
            MpcSettings {
                relaxation: 2.0,
                ..MpcSettings::default()
            },
        ),
        (
            "eps_abs",
            MpcSettings {
                eps_abs: 0.0,
                ..MpcSettings::default()
            },
        ),
    ] {
        assert_eq!(
            build(ok.clone(), settings, 10),
            Err(MpcError::BadSetting { name })
        );
    }
    let mut bad_a = a;
    bad_a[(2, 3)] = f64::NAN;
    let model = MpcModel {
        a: &bad_a,
        b: &b,
        q: &q,
        r: &r,
        p: &p,
    };
    let e = Mpc::new(
        &model,
        ok,
        MpcSettings::default(),
        10,
        Stage::array::<10>(U6, U2),
    );
    assert!(matches!(e, Err(MpcError::NonFinite(e)) if e.name == "A"));
}

#[test]
fn dynamic_shapes_are_checked() {
    use nalgebra::Dyn;
    let a = DMatrix::<f64>::identity(3, 3);
    let b = DMatrix::<f64>::from_element(3, 1, 1.0);
    let q = DMatrix::<f64>::identity(3, 3);
    let r = DMatrix::<f64>::identity(2, 2); // wrong: one input
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &q,
    };
    let bounds = MpcBounds::symmetric_inputs(Dyn(3), DVector::from_element(1, 1.0));
    let stages = vec![Stage::zeros(Dyn(3), Dyn(1)); 5];
    let e = Mpc::new(&model, bounds, MpcSettings::default(), 5, stages);
    assert!(matches!(e, Err(MpcError::Shape(s)) if s.name == "R"));
}
