//! Times the fixed-size MPC (the loop's instantiation, no allocation) on problems given as JSON,
//! for `scripts/bench_mpc.py`, which runs TinyMPC and OSQP on the same problems.
//!
//! `cargo run --release -p upright-core --example mpc_bench -- problems.json > timings.json`
//!
//! Input: a list of problems `{name, nx, nu, horizon, A, B, Q, R, P (row-major lists), u_min,
//! u_max, x_min, x_max (null = unbounded), max_iterations, eps_abs, eps_rel, states: [[..]]}`.
//! Each problem is solved warm-started along `states` twice; the second pass is timed (the
//! first warms the caches). Then the same states are solved with the tolerances out of reach, so
//! every solve spends the whole iteration budget: the worst case the budget allows.
//! Output: one JSON object per problem with the per-solve times (ns), iterations and first
//! inputs.

use nalgebra::{DefaultAllocator, DimName, OMatrix, OVector, U1, U2, U5, U6};
use serde_json::{json, Value};
use std::time::Instant;
use upright_core::dims::{Alloc, SquareDim};
use upright_core::mpc::{Mpc, MpcBounds, MpcModel, MpcSettings, Stage};

fn numbers(v: &Value, what: &str) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{what} must be a list"))
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::INFINITY))
        .collect()
}

fn matrix<R: DimName, C: DimName>(v: &Value, what: &str) -> OMatrix<f64, R, C>
where
    DefaultAllocator: nalgebra::allocator::Allocator<R, C>,
{
    OMatrix::from_row_slice_generic(R::name(), C::name(), &numbers(v, what))
}

fn vector<D: DimName>(v: &Value, what: &str, default: f64) -> OVector<f64, D>
where
    DefaultAllocator: nalgebra::allocator::Allocator<D>,
{
    if v.is_null() {
        return OVector::from_element_generic(D::name(), U1, default);
    }
    // JSON has no infinity: null entries are unbounded.
    let raw: Vec<f64> = v
        .as_array()
        .unwrap_or_else(|| panic!("{what} must be a list"))
        .iter()
        .map(|x| x.as_f64().unwrap_or(default))
        .collect();
    OVector::from_row_slice_generic(D::name(), U1, &raw)
}

/// Solves along the states with the given settings; per-solve times, iterations, first inputs.
fn pass<NX: SquareDim + DimName, NU: DimName, S>(
    mpc: &mut Mpc<NX, NU, S>,
    states: &[OVector<f64, NX>],
) -> (Vec<u64>, Vec<u32>, Vec<Vec<f64>>)
where
    DefaultAllocator: Alloc<NX, NU>,
    S: AsRef<[Stage<NX, NU>]> + AsMut<[Stage<NX, NU>]>,
{
    let (mut times, mut iterations, mut inputs) = (vec![], vec![], vec![]);
    for x in states {
        let start = Instant::now();
        let solution = mpc.solve(std::hint::black_box(x));
        let elapsed = start.elapsed().as_nanos() as u64;
        let solution = solution.expect("solve");
        times.push(elapsed);
        iterations.push(solution.report.iterations);
        inputs.push(solution.command.iter().copied().collect());
    }
    (times, iterations, inputs)
}

fn run<NX: SquareDim + DimName, NU: DimName, const N: usize>(p: &Value) -> Value
where
    DefaultAllocator: Alloc<NX, NU>,
{
    let a = matrix::<NX, NX>(&p["A"], "A");
    let b = matrix::<NX, NU>(&p["B"], "B");
    let q = matrix::<NX, NX>(&p["Q"], "Q");
    let r = matrix::<NU, NU>(&p["R"], "R");
    let terminal = matrix::<NX, NX>(&p["P"], "P");
    let bounds = MpcBounds {
        u_min: vector::<NU>(&p["u_min"], "u_min", f64::NEG_INFINITY),
        u_max: vector::<NU>(&p["u_max"], "u_max", f64::INFINITY),
        x_min: vector::<NX>(&p["x_min"], "x_min", f64::NEG_INFINITY),
        x_max: vector::<NX>(&p["x_max"], "x_max", f64::INFINITY),
    };
    let settings = MpcSettings {
        max_iterations: p["max_iterations"].as_u64().expect("max_iterations") as u32,
        eps_abs: p["eps_abs"].as_f64().expect("eps_abs"),
        eps_rel: p["eps_rel"].as_f64().expect("eps_rel"),
        ..MpcSettings::default()
    };
    let states: Vec<OVector<f64, NX>> = p["states"]
        .as_array()
        .expect("states")
        .iter()
        .map(|x| vector::<NX>(x, "state", 0.0))
        .collect();
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &terminal,
    };
    let build = |settings| {
        let stages = Stage::array::<N>(NX::name(), NU::name());
        Mpc::new(&model, bounds.clone(), settings, N, stages).expect("problem")
    };
    let mut mpc = build(settings);
    let _ = pass(&mut mpc, &states); // warm the caches
    mpc.reset();
    let (times, iterations, inputs) = pass(&mut mpc, &states);
    // Tolerances out of reach: every solve runs the whole budget (the bounded worst case).
    let mut exhaust = build(MpcSettings {
        eps_abs: f64::MIN_POSITIVE,
        eps_rel: 0.0,
        ..settings
    });
    let _ = pass(&mut exhaust, &states);
    exhaust.reset();
    let (budget_times, budget_iterations, _) = pass(&mut exhaust, &states);
    json!({
        "name": p["name"],
        "times_ns": times,
        "iterations": iterations,
        "inputs": inputs,
        "budget_times_ns": budget_times,
        "budget_iterations": budget_iterations,
        "work_bound": mpc.work_bound(),
    })
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: mpc_bench problems.json");
    let text = std::fs::read_to_string(&path).expect("read the problems");
    let problems: Vec<Value> = serde_json::from_str(&text).expect("problems JSON");
    let mut out = vec![];
    for p in &problems {
        let dims = (
            p["nx"].as_u64().unwrap_or(0),
            p["nu"].as_u64().unwrap_or(0),
            p["horizon"].as_u64().unwrap_or(0),
        );
        out.push(match dims {
            (6, 2, 20) => run::<U6, U2, 20>(p),
            (6, 2, 50) => run::<U6, U2, 50>(p),
            (5, 1, 20) => run::<U5, U1, 20>(p),
            (5, 1, 50) => run::<U5, U1, 50>(p),
            other => panic!("no fixed-size instantiation for (nx, nu, N) = {other:?}"),
        });
    }
    println!("{}", serde_json::to_string(&out).expect("JSON"));
}
