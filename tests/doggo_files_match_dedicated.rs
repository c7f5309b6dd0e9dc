//! Issue #12: Doggo from its files (the generic simulation of robots/doggo.toml and doggo.urdf:
//! a fixed base whose first joint is the passive foot pin, φ the body link's pitch, the knee's
//! hold current; the file's controller on its sampled model) against the dedicated Doggo path
//! it replaced (upright-sim's `Doggo` plant, `doggo_discrete_model` and the dedicated design),
//! by the figures that path gave on the same file and seed. The dedicated path is gone; its
//! figures below were measured by this test's earlier version, which ran both side by side in
//! lockstep (commit 952bfd3), and the files must keep reproducing them: a drift of the files'
//! model (the URDF's masses or lengths, the hold, the sampled linearization) or of the
//! simulation fails here.
//!
//! The two simulations were one physics: under the same commands they followed the same path
//! (within 1e-4 of each state's range), and linearized the same way (through the rates the
//! next step integrates) their sampled models' unstable poles and input matrices agreed within
//! 1 % (52.013/13.010/4.757 1/s), so under one controller their closed-loop figures agreed
//! within noise. The dedicated path's own design did not: it read the rates from the links,
//! one solver substep (1/40 of a 5 ms period) behind, so its sampled model's unstable poles
//! were 1.2 % low (51.36/12.85/4.70 1/s), its gain 1-3 % off, and on the same file its
//! figures differed by more than noise: body angle RMS from the shipped 0.004 rad 0.0156
//! against the files' 0.0147 rad (peak 0.0871 / 0.0869), the fall from 0.006 rad tripping at
//! cycle 72 against 62, and the largest start tilt recovered 0.0046 against 0.0042 rad. The
//! files' design is the correct one. The analytic Lagrangian of the bent leg (its holding
//! torque and unstable poles) is checked against robots/doggo.urdf in
//! crates/sim/tests/doggo_bent_leg.rs.

use std::path::PathBuf;
use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::config::RobotConfig;
use upright::robot::BalanceStats;
use upright::runner::LoopController;
use upright_core::{Hardware, SensorFrame};
use upright_sim::RobotSim;

/// What one run did.
#[derive(Clone, Copy, Debug)]
struct Figures {
    stats: BalanceStats,
    /// True knee and hip angles at the end (rad).
    theta: [f64; 2],
    tripped: u64,
    /// The first cycle the safety layer tripped on.
    first_trip: Option<u64>,
    rejected: u64,
}

/// What a run of the dedicated plant gave (commit 952bfd3).
#[derive(Clone, Copy, Debug)]
struct Recorded {
    /// Largest |φ| over the run, and after the push (rad).
    peak: f64,
    peak_after_push: f64,
    /// RMS of φ over the run (rad).
    rms: f64,
    /// True knee and hip angles at the end (rad).
    theta: [f64; 2],
    tripped: u64,
    rejected: u64,
    /// The last second within 0.02 rad.
    settled: bool,
}

/// The dedicated plant's sampled model through the generalized rates: its unstable growth
/// rates (1/s, largest first).
const DEDICATED_UNSTABLE: [f64; 3] = [52.01343441410109, 13.00974548883231, 4.756986339682865];
/// The dedicated design's own sampled model (the links' rates, one substep late).
const DEDICATED_DESIGN_UNSTABLE: [f64; 3] =
    [51.362493158754276, 12.846072724475793, 4.697239685842523];
/// The dedicated plant's sampled input matrix (inputs in N·m), state `[θ1 θ2 φ θ̇1 θ̇2 φ̇]`.
const DEDICATED_BD: [[f64; 2]; 6] = [
    [0.023458, -0.015966],
    [-0.015967, 0.011772],
    [-0.000436, 0.000825],
    [9.204822, -6.265158],
    [-6.265364, 4.617685],
    [-0.171288, 0.322522],
];
/// The largest |state| of the dedicated plant (generalized rates) over the 0.2 s path of
/// [`under_the_commands_of_the_dedicated_path_the_files_reach_the_same_extremes`].
const DEDICATED_PATH_EXTREMES: [f64; 6] = [
    2.000002003012393,
    1.5336721748723092,
    0.062134551256871944,
    19.84307861328125,
    14.326098442077637,
    1.0122435968369246,
];
/// The files' controller on the dedicated plant from the shipped 0.004 rad.
const ONE_CONTROLLER_SHIPPED: Recorded = Recorded {
    peak: 0.08574391762826893,
    peak_after_push: 0.0,
    rms: 0.014583562034224855,
    theta: [2.5033947821371854e-6, -2.7573725497087047e-5],
    tripped: 0,
    rejected: 0,
    settled: true,
};
/// The same with a 0.01 N·s push at 2 s from upright.
const ONE_CONTROLLER_PUSH: Recorded = Recorded {
    peak: 0.046445451176613334,
    peak_after_push: 0.046445451176613334,
    rms: 0.015351814416501778,
    theta: [4.529952462909527e-6, -4.330526796244787e-5],
    tripped: 0,
    rejected: 0,
    settled: true,
};
/// The same from 0.006 rad: the first tripped cycle and the cycles tripped in 2 s.
const ONE_CONTROLLER_FALL: (u64, u64) = (63, 337);
/// The dedicated design on the dedicated plant from the shipped 0.004 rad: its peak (rad).
const OWN_DESIGN_SHIPPED_PEAK: f64 = 0.08711669006430564;

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/doggo.toml")
}

fn doggo() -> String {
    std::fs::read_to_string(path()).expect("doggo.toml")
}

fn loaded(text: &str) -> LoadedRobot {
    LoadedRobot::from_text(text, &path(), &RunSettings::default()).expect("robot file")
}

/// Runs `hardware` under `controller` for the file's duration; `theta` reads the true joint
/// angles at the end.
fn run<H, C>(
    config: &RobotConfig,
    hardware: &mut H,
    controller: &mut C,
    theta: impl Fn(&H) -> [f64; 2],
) -> Figures
where
    H: Hardware<5, 2>,
    H::Error: std::fmt::Debug,
    C: LoopController<5, 2>,
{
    let rate = *config.loop_.rate_hz.get_ref();
    let cycles = (config.loop_.duration_s * rate).round() as u64;
    let push = config.sim.push_at_s.map(|t| (t * rate).round() as u64);
    let tail = cycles.saturating_sub(rate as u64);
    let mut frame = SensorFrame::<5>::default();
    let mut stats = BalanceStats::default();
    let (mut tripped, mut rejected, mut first_trip) = (0, 0, None);
    for cycle in 0..cycles {
        hardware.read(&mut frame).expect("read");
        stats.add(cycle, frame.values[0], push, tail);
        let out = controller.cycle(&frame).expect("cycle");
        if out.trip.is_some() {
            first_trip.get_or_insert(cycle);
        }
        tripped += u64::from(out.trip.is_some());
        rejected += u64::from(out.rejected);
        hardware.write(&out.command).expect("write");
    }
    Figures {
        stats,
        theta: theta(hardware),
        tripped,
        first_trip,
        rejected,
    }
}

/// The file's controller, designed on its simulation's sampled model, on that simulation.
fn from_files(text: &str) -> Figures {
    let robot = loaded(text);
    let mut sim = RobotSim::new(&robot.config).expect("sim");
    let (mut c, _) = file_controller::<5, 2>(&robot, &mut sim).expect("design");
    run(&robot.config, &mut sim, &mut c, |s: &RobotSim| {
        let x = s.plant().state();
        [x[0], x[1]]
    })
}

/// Each figure of `f` within `rel` of the recorded `d` (or `abs` for values near zero).
fn agree(what: &str, d: &Recorded, f: &Figures, rel: f64, abs: f64) {
    eprintln!("{what}:\n  dedicated  {d:?}\n  from files {f:?}");
    let close = |x: f64, y: f64| (x - y).abs() <= (rel * y.abs()).max(abs);
    assert!(
        close(f.stats.peak_after_push, d.peak_after_push),
        "{what}: peak after the push"
    );
    assert!(close(f.stats.peak, d.peak), "{what}: peak");
    assert!(close(f.stats.pitch_rms(), d.rms), "{what}: RMS");
    for j in 0..2 {
        assert!(
            close(f.theta[j], d.theta[j]),
            "{what}: joint {j} at the end"
        );
    }
    assert_eq!(f.stats.settled(), d.settled, "{what}: settled");
    assert_eq!(f.tripped, d.tripped, "{what}: tripped cycles");
    assert_eq!(f.rejected, d.rejected, "{what}: rejections");
}

/// The continuous growth rates (1/s) of a sampled model's unstable modes, largest first.
fn unstable_rates(ad: &nalgebra::DMatrix<f64>, rate_hz: f64) -> Vec<f64> {
    let mut rates: Vec<f64> = ad
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm().ln() * rate_hz)
        .filter(|&r| r > 1e-3)
        .collect();
    rates.sort_by(|a, b| b.total_cmp(a));
    rates
}

#[test]
fn under_the_commands_of_the_dedicated_path_the_files_reach_the_same_extremes() {
    let robot = loaded(&doggo());
    let mut sim = RobotSim::new(&robot.config).expect("sim");
    // From the shipped 0.004 rad: 0.2 s of knee and hip currents about the hold, the knee's
    // swinging through ±2 A and the hip's through ±1 A, the leg folding and the body tipping.
    // Side by side, the two simulations' states differed by at most 1e-4 of these extremes.
    let mut largest = [0.0f64; 6];
    for k in 0..40 {
        let t = k as f64 / 200.0;
        let values = [2.0 * (20.0 * t).sin(), -(13.0 * t).cos()];
        sim.advance(&values, true).expect("files step");
        for (l, x) in largest.iter_mut().zip(sim.plant().state()) {
            *l = l.max(x.abs());
        }
    }
    eprintln!("largest {largest:?}\ndedicated {DEDICATED_PATH_EXTREMES:?}");
    for (i, (f, d)) in largest.iter().zip(DEDICATED_PATH_EXTREMES).enumerate() {
        assert!((f - d).abs() <= 1e-4 * d, "state {i}: {f} against {d}");
    }
}

#[test]
fn the_sampled_models_unstable_poles_and_input_matrices_agree_within_1_percent() {
    let robot = loaded(&doggo());
    let rate = *robot.config.loop_.rate_hz.get_ref();
    let model = RobotSim::new(&robot.config).expect("sim").linearize();
    let files = unstable_rates(&model.ad, rate);
    eprintln!(
        "unstable rates (1/s): from files {files:?}, dedicated {DEDICATED_UNSTABLE:?}, \
         the dedicated design's {DEDICATED_DESIGN_UNSTABLE:?}"
    );
    // The leg collapsing, the body on the hip, the whole robot over the foot.
    assert_eq!(files.len(), 3, "{files:?}");
    for ((f, d), s) in files
        .iter()
        .zip(DEDICATED_UNSTABLE)
        .zip(DEDICATED_DESIGN_UNSTABLE)
    {
        assert!((f - d).abs() <= 0.01 * d, "unstable rate {f} against {d}");
        // The dedicated design read the rates one solver substep late: 1.2 % slow.
        assert!(
            s < *f && f - s <= 0.015 * f,
            "the dedicated design's {s} against {f}"
        );
    }
    let largest = DEDICATED_BD
        .iter()
        .flatten()
        .fold(0.0f64, |m, d| m.max(d.abs()));
    eprintln!("Bd from files {:.6}", model.bd);
    assert_eq!(model.bd.shape(), (6, 2));
    for (i, row) in DEDICATED_BD.iter().enumerate() {
        for (j, d) in row.iter().enumerate() {
            let f = model.bd[(i, j)];
            assert!(
                (f - d).abs() <= 0.01 * d.abs().max(0.01 * largest),
                "Bd ({i}, {j}): {f} against {d}"
            );
        }
    }
}

fn push_text() -> String {
    doggo()
        .replace("initial_pitch = 0.004", "initial_pitch = 0.0")
        .replace("duration_s = 10.0", "duration_s = 5.0")
        .replace("[sim]\n", "[sim]\npush_at_s = 2.0\npush_impulse = 0.01\n")
}

fn fall_text() -> String {
    doggo()
        .replace("initial_pitch = 0.004", "initial_pitch = 0.006")
        .replace("duration_s = 10.0", "duration_s = 2.0")
}

#[test]
fn under_one_controller_the_start_tilt_and_the_push_agree_within_noise() {
    // 2 %: the dedicated plant's encoder rates were the links' (one solver substep late), the
    // generic one's the generalized rates (peak 0.0857 against 0.0869 rad from the start tilt).
    let f = from_files(&doggo());
    agree("shipped 0.004 rad", &ONE_CONTROLLER_SHIPPED, &f, 0.02, 1e-4);
    assert_eq!(f.tripped, 0, "the shipped tilt is caught: {f:?}");
    let f = from_files(&push_text());
    agree("push 0.01 N·s at 2 s", &ONE_CONTROLLER_PUSH, &f, 0.02, 1e-4);
    assert!(f.stats.peak_after_push > 0.01, "{f:?}");
}

#[test]
fn under_one_controller_a_tilt_beyond_the_current_limit_trips_alike() {
    // Both motors saturate from the first cycle and the robot tips over its foot: the safety
    // layer must trip within one MoCap sample (two cycles: φ is read at 100 Hz in the 200 Hz
    // loop, so a trip falls on one cycle of two). What the limp chain does after that (a triple
    // pendulum swinging about the pin) is chaotic, so only the fall is compared.
    let f = from_files(&fall_text());
    let (first, tripped) = ONE_CONTROLLER_FALL;
    eprintln!("0.006 rad: dedicated first trip {first}, {tripped} tripped; from files {f:?}");
    let ff = f.first_trip.expect("the files trip");
    assert!(
        first.abs_diff(ff) <= 2,
        "first trip at cycle {ff} against {first}"
    );
    assert!(
        tripped.abs_diff(f.tripped) <= 2,
        "{} against {tripped}",
        f.tripped
    );
}

#[test]
fn each_paths_own_design_balances_the_shipped_tilt_and_falls_from_the_same_one() {
    // The figures differ by the dedicated design's late rates (see the module's doc), not
    // within noise: here only what both must do.
    let f = from_files(&doggo());
    eprintln!("shipped: dedicated peak {OWN_DESIGN_SHIPPED_PEAK}; from files {f:?}");
    assert_eq!(f.tripped, 0);
    assert!(f.stats.settled());
    assert!((OWN_DESIGN_SHIPPED_PEAK - f.stats.peak).abs() <= 0.01 * OWN_DESIGN_SHIPPED_PEAK);
    let f = from_files(&fall_text());
    eprintln!("0.006 rad: from files {f:?}");
    assert!(f.tripped > 0);
}
