//! Issue #14: why Bbot's constrained MPC recovers no larger push than its clipped LQR, with the
//! figures that prove no controller can do measurably better on this plant.
//!
//! Bbot has one unstable mode (the body falling). In the linear model's modal coordinates it
//! evolves as `z⁺ = μ z + β u` with `μ > 1`, the other modes stable or marginal (the wheel
//! angle), so with `|u| ≤ u_max` a state is recoverable exactly when `|z| < |β| u_max / (μ − 1)`
//! (the null-controllable region is that slab), and `u = sign(β) u_max` keeps `z` lowest on
//! every step: whatever a bounded controller commands, its `z` is at least the full-PWM one's.
//! So the largest push any controller can catch is the largest one after which full PWM, held
//! from the first cycle that sees the push, brings the body back. The tests find that bound on
//! the nonlinear simulation and on the linear slab, and show that the LQR (clipped) and the MPC
//! (planning within the limit) both command exactly full PWM through the whole catch and both
//! reach the bound to within the bisection's resolution.

mod common_cli;

use common_cli::{root, Scratch};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use nalgebra::{DMatrix, DVector};
use upright::app::{run_inproc, InprocSummary, LoadedRobot, RunSettings};
use upright_sim::RobotSim;

/// Bbot's PWM limit (both wheels, `robots/bbot.toml`).
const LIMIT: f64 = 885.0;
/// The pitch state (`[[states]]` order: wheel angle, pitch, wheel rate, pitch rate, voltage).
const PITCH: usize = 1;
/// When the push lands (s), as `[sim] push_at_s` says.
const PUSH_AT: f64 = 3.0;

/// `robots/bbot_mpc.toml` at `rate_hz`, with the LQR instead when `lqr`, pushed by `impulse`
/// from upright, in a scratch folder of its own (tests run in parallel) beside its URDF; the
/// folder goes when the returned `Scratch` is dropped.
fn bbot(tag: &str, rate_hz: f64, lqr: bool, impulse: f64) -> (LoadedRobot, Scratch) {
    static FOLDERS: AtomicUsize = AtomicUsize::new(0);
    let n = FOLDERS.fetch_add(1, Ordering::Relaxed);
    let dir = Scratch::new("push-bound", &format!("{tag}-{n}"));
    std::fs::copy(root().join("robots/bbot.urdf"), dir.join("bbot.urdf")).unwrap();
    let mut text = std::fs::read_to_string(root().join("robots/bbot_mpc.toml")).unwrap();
    let swap = |text: &mut String, from: &str, to: String| {
        assert!(text.contains(from), "robots/bbot_mpc.toml has no `{from}`");
        *text = text.replacen(from, &to, 1);
    };
    swap(
        &mut text,
        "rate_hz = 80.0",
        format!("rate_hz = {rate_hz:?}"),
    );
    swap(
        &mut text,
        "initial_pitch = 0.05",
        "initial_pitch = 0.0".into(),
    );
    swap(
        &mut text,
        "push_impulse = 0.2",
        format!("push_impulse = {impulse:?}"),
    );
    if lqr {
        swap(&mut text, "kind = \"mpc\"", "kind = \"lqr\"".into());
    }
    let path = dir.join("bbot.toml");
    std::fs::write(&path, text).unwrap();
    let settings = RunSettings {
        log_dir: dir.join("logs"),
        ..RunSettings::default()
    };
    (LoadedRobot::from_path(&path, &settings).unwrap(), dir)
}

/// Whether full PWM forward on both wheels, from the first cycle after the push (the first one
/// whose sensors see it) on, brings the body back through upright before it falls forward past
/// the tilt limit: the best any causal controller within ±885 PWM can do.
fn full_pwm_catches(rate_hz: f64, impulse: f64) -> bool {
    let (robot, dir) = bbot("bang", rate_hz, true, impulse);
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let at = (PUSH_AT * rate_hz).round() as u64;
    let limit = robot.config.safety.tilt_limit.unwrap();
    let mut caught = None;
    for k in 0..(at + (10.0 * rate_hz) as u64) {
        let u = if k <= at { 0.0 } else { LIMIT };
        sim.advance(&[u, u], true).unwrap();
        let pitch = sim.plant().state()[PITCH];
        if k > at && pitch < 0.0 {
            caught = Some(true);
            break;
        }
        if pitch > limit {
            caught = Some(false);
            break;
        }
    }
    drop(dir);
    caught.expect("the body neither came back nor fell in 10 s")
}

/// The largest push full PWM catches, to `1e-4` of its value, by bisection.
fn full_pwm_bound(rate_hz: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (0.1, 0.5);
    assert!(full_pwm_catches(rate_hz, lo) && !full_pwm_catches(rate_hz, hi));
    while hi - lo > 1e-4 * lo {
        let mid = 0.5 * (lo + hi);
        if full_pwm_catches(rate_hz, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo, hi)
}

/// The linear model's bound: the push whose unstable-mode coordinate, one cycle after it lands,
/// is at the edge of the slab `|z| < |β| u_max / (μ − 1)`.
fn linear_bound(rate_hz: f64) -> f64 {
    let probe = 0.01;
    let (robot, dir) = bbot("linear", rate_hz, true, probe);
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let model = sim.linearize();
    let at = (PUSH_AT * rate_hz).round() as u64;
    for _ in 0..=at {
        sim.advance(&[0.0, 0.0], true).unwrap();
    }
    let x = DVector::from_vec(sim.plant().state());
    drop(dir);
    let (mu, w) = unstable_left_eigenvector(&model.ad);
    // Both wheels realize the one model input (common-mode PWM, scale 1).
    let beta = (w.transpose() * &model.bd)[(0, 0)];
    let edge = beta.abs() * LIMIT / (mu - 1.0);
    probe * edge / w.dot(&x).abs()
}

/// The one real eigenvalue of `a` outside the unit circle and its left eigenvector.
fn unstable_left_eigenvector(a: &DMatrix<f64>) -> (f64, DVector<f64>) {
    let unstable: Vec<f64> = a
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.norm() > 1.0 + 1e-6)
        .map(|z| {
            assert!(z.im.abs() < 1e-9, "a complex unstable pair {z}");
            z.re
        })
        .collect();
    assert_eq!(unstable.len(), 1, "one unstable mode: {unstable:?}");
    let mu = unstable[0];
    let n = a.nrows();
    let shifted = a.transpose() - DMatrix::identity(n, n) * mu;
    let svd = shifted.svd(false, true);
    let v_t = svd.v_t.unwrap();
    let (smallest, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    assert!(svd.singular_values[smallest] < 1e-8 * svd.singular_values.max());
    (mu, v_t.row(smallest).transpose())
}

/// A whole run of `robot` (7 s: the push at 3 s, 4 s to settle, as `upright robustness` runs
/// it) and its log.
fn run(robot: &LoadedRobot, dir: &Path) -> (InprocSummary, upright::log::LogContents) {
    let settings = RunSettings {
        duration_s: Some(PUSH_AT + 4.0),
        log_dir: dir.join("logs"),
        ..RunSettings::default()
    };
    let s = run_inproc(robot, &settings, &AtomicBool::new(false)).unwrap();
    let log = upright::log::read_log(&s.log.path).unwrap();
    (s, log)
}

fn column(log: &upright::log::LogContents, topic: &str, field: &str) -> Vec<f64> {
    log.channels[topic].column(field).unwrap()
}

/// The applied and requested PWM of both wheels, cycle by cycle.
fn commands(log: &upright::log::LogContents) -> Vec<[f64; 4]> {
    let c = |f| column(log, "/command", f);
    let (a, b, c_, d) = (
        c("applied_pwm_left"),
        c("applied_pwm_right"),
        c("requested_pwm_left"),
        c("requested_pwm_right"),
    );
    (0..a.len()).map(|k| [a[k], b[k], c_[k], d[k]]).collect()
}

#[test]
fn full_pwm_from_the_first_cycle_bounds_every_controllers_push_and_the_lqr_reaches_it() {
    for rate in [80.0, 1000.0] {
        let (lo, hi) = full_pwm_bound(rate);
        let linear = linear_bound(rate);
        println!(
            "{rate} Hz: full PWM catches {lo:.5} N·s, not {hi:.5}; the linear slab's edge {linear:.5} N·s"
        );
        // The linear slab's edge is within 5 % of the simulation's (2 % at 80 Hz, 4 % at
        // 1 kHz): the bound is the model's, not an artefact of the simulation.
        assert!((linear / lo - 1.0).abs() < 0.05, "{linear} vs {lo}");
        // `upright robustness` (BENCHMARKS.md) finds the LQR's and the MPC's largest pushes
        // just below the bound: at 80 Hz 0.24902 N·s (falls 0.24964, the bound in between);
        // 1 kHz: 0.26855 N·s recovered (the bound is 0.14 % above it).
        let lqr = if rate == 80.0 { 0.24902 } else { 0.26855 };
        assert!(lo > lqr && lo < 1.005 * lqr, "{lo} vs {lqr}");
    }
}

#[test]
fn at_80_hz_the_lqr_and_the_mpc_both_hold_full_pwm_through_the_catch_and_never_exceed_it() {
    let (lo, hi) = full_pwm_bound(80.0);
    for (impulse, catchable) in [(0.995 * lo, true), (1.002 * hi, false)] {
        let (lqr_robot, lqr_dir) = bbot("lqr", 80.0, true, impulse);
        let (mpc_robot, mpc_dir) = bbot("mpc", 80.0, false, impulse);
        let (lqr, lqr_log) = run(&lqr_robot, &lqr_dir);
        let (mpc, mpc_log) = run(&mpc_robot, &mpc_dir);
        println!(
            "push {impulse:.5} N·s: LQR recovered {} (peak {:.4} rad), MPC recovered {} (peak {:.4} rad, {:?})",
            lqr.recovered,
            lqr.balance.peak_after_push,
            mpc.recovered,
            mpc.balance.peak_after_push,
            mpc.solver
        );
        assert_eq!(lqr.recovered, catchable);
        assert_eq!(mpc.recovered, catchable);
        let (lqr_u, mpc_u) = (commands(&lqr_log), commands(&mpc_log));
        // The PWM limit is never exceeded: applied by both, and planned by the MPC (the LQR's
        // request is clipped by the safety layer).
        for u in &mpc_u {
            assert!(u.iter().all(|v| v.abs() <= LIMIT + 1e-9), "{u:?}");
        }
        for u in &lqr_u {
            assert!(u[..2].iter().all(|v| v.abs() <= LIMIT + 1e-9), "{u:?}");
        }
        // From the first cycle that sees the push until the body is back through upright (or
        // falls), both apply full PWM forward on every cycle: the bang-bang input that bounds
        // every controller.
        let pitch = column(&lqr_log, "/sensors", "pitch");
        let first = (PUSH_AT * 80.0).round() as usize + 1;
        let back = (first..pitch.len())
            .find(|&k| pitch[k] < 0.0 || pitch[k].abs() > 0.6)
            .expect("the body comes back or falls");
        assert!(back > first + 20, "{first} {back}");
        for k in first..back {
            assert_eq!(lqr_u[k][..2], [LIMIT, LIMIT], "LQR at cycle {k}");
            assert_eq!(mpc_u[k][..2], [LIMIT, LIMIT], "MPC at cycle {k}");
        }
        assert!(
            lqr_u[first][2] > 2.0 * LIMIT,
            "the LQR asks far beyond the limit"
        );
    }
}
