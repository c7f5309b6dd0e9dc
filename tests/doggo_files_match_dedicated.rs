//! Issue #12: Doggo from its files (the generic simulation of robots/doggo.toml and doggo.urdf:
//! a fixed base whose first joint is the passive foot pin, φ the body link's pitch, the knee's
//! hold current; the file's controller on its sampled model) against the dedicated Doggo path
//! (upright-sim's `Doggo`, `doggo_discrete_model`, `build_controller_discrete`), same file, same
//! seed, in lockstep.
//!
//! The two simulations are one physics: under the same commands they follow the same path, and
//! linearized the same way (through the rates the next step integrates) their sampled models'
//! unstable poles and input matrices agree within 1 %, so under one controller their
//! closed-loop figures agree within noise. The dedicated path's own design does not: it reads
//! the rates from the links, one solver substep (1/40 of a 5 ms period) behind, so its sampled
//! model's unstable poles are 1.2 % low (51.36/12.85/4.70 against 52.01/13.01/4.76 1/s, the
//! Lagrangian's), its gain 1-3 % off, and on the same file the figures differ by more than
//! noise: body angle RMS from the shipped 0.004 rad 0.0156 against 0.0147 rad (peak 0.0871 /
//! 0.0869), peak after a 0.01 N·s push 0.0541 against 0.0469 rad, the fall from 0.006 rad
//! tripping at cycle 72 against 62, and the largest start tilt recovered 0.0046 against
//! 0.0042 rad. The files' design is the correct one; the dedicated figures stay as they are
//! until a change of them is decided.

use nalgebra::DMatrix;
use std::path::PathBuf;
use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::backend::doggo_sim::doggo_sim;
use upright::config::RobotConfig;
use upright::robot::controller_builder::build_controller_discrete;
use upright::robot::BalanceStats;
use upright::runner::LoopController;
use upright_core::{CommandFrame, Controller, Hardware, SensorFrame};
use upright_sim::linearize_discrete;
use upright_sim::rapier3d::math::{Real, Vector};
use upright_sim::{Doggo, DoggoPlant, DoggoState, RobotSim, SimError};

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

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/doggo.toml")
}

fn doggo() -> String {
    std::fs::read_to_string(path()).expect("doggo.toml")
}

/// The dedicated simulation with the file's `[sim]` push, which it does not apply itself:
/// `impulse` N·s forward on the body over the first physics step of cycle `at`'s period, as the
/// generic simulation applies it.
struct PushedDoggo {
    bot: Doggo,
    push: Option<(u64, f64)>,
    cycle: u64,
}

impl Hardware<5, 2> for PushedDoggo {
    type Error = SimError;

    fn read(&mut self, sensors: &mut SensorFrame<5>) -> Result<(), SimError> {
        self.bot.read(sensors)
    }

    fn write(&mut self, command: &CommandFrame<2>) -> Result<(), SimError> {
        if let Some((at, impulse)) = self.push {
            if self.cycle == at {
                let world = self.bot.plant_mut().world_mut();
                let body = world.link("body")?;
                let force = Vector::new((impulse / world.dt()) as Real, 0.0, 0.0);
                world.body_mut(body).add_force(force, true);
            }
        }
        self.cycle += 1;
        self.bot.write(command)
    }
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

/// `bot` with the push of `config`'s `[sim]`.
fn pushed(bot: Doggo, config: &RobotConfig) -> PushedDoggo {
    let rate = *config.loop_.rate_hz.get_ref();
    let push = config
        .sim
        .push_at_s
        .zip(config.sim.push_impulse)
        .map(|(t, impulse)| ((t * rate).round() as u64, impulse));
    PushedDoggo {
        bot,
        push,
        cycle: 0,
    }
}

/// The dedicated path's simulation and its sampled model (Ad, Bd; inputs in N·m).
fn dedicated_model(config: &RobotConfig) -> (Doggo, DMatrix<f64>, DMatrix<f64>) {
    doggo_sim(config).expect("dedicated sim")
}

fn dedicated(text: &str) -> Figures {
    let config = RobotConfig::from_str_at(text, &path()).expect("config");
    let (bot, a, b) = dedicated_model(&config);
    let (mut c, _): (Controller<nalgebra::U6, 2, 5>, _) =
        build_controller_discrete(&config, a, b).expect("design");
    let mut hardware = pushed(bot, &config);
    run(&config, &mut hardware, &mut c, |h: &PushedDoggo| {
        h.bot.plant().state().theta
    })
}

fn from_files(text: &str) -> Figures {
    let robot = LoadedRobot::from_text(text, &path(), &RunSettings::default()).expect("config");
    let mut sim = RobotSim::new(&robot.config).expect("sim");
    let (mut c, _) = file_controller::<5, 2>(&robot, &mut sim).expect("design");
    run(&robot.config, &mut sim, &mut c, |s: &RobotSim| {
        let x = s.plant().state();
        [x[0], x[1]]
    })
}

/// Each figure of `f` within `rel` of `d`'s (or `abs` for values near zero).
fn agree(what: &str, d: &Figures, f: &Figures, rel: f64, abs: f64) {
    eprintln!("{what}:\n  dedicated  {d:?}\n  from files {f:?}");
    let close = |x: f64, y: f64| (x - y).abs() <= (rel * y.abs()).max(abs);
    assert!(
        close(f.stats.peak_after_push, d.stats.peak_after_push),
        "{what}: peak after the push"
    );
    assert!(close(f.stats.peak, d.stats.peak), "{what}: peak");
    assert!(
        close(f.stats.pitch_rms(), d.stats.pitch_rms()),
        "{what}: RMS"
    );
    for j in 0..2 {
        assert!(
            close(f.theta[j], d.theta[j]),
            "{what}: joint {j} at the end"
        );
    }
    assert_eq!(f.stats.settled(), d.stats.settled(), "{what}: settled");
    assert_eq!(f.tripped, d.tripped, "{what}: tripped cycles");
    assert_eq!(f.rejected, d.rejected, "{what}: rejections");
}

/// The continuous growth rates (1/s) of a sampled model's unstable modes, largest first.
fn unstable_rates(ad: &DMatrix<f64>, rate_hz: f64) -> Vec<f64> {
    let mut rates: Vec<f64> = ad
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm().ln() * rate_hz)
        .filter(|&r| r > 1e-3)
        .collect();
    rates.sort_by(|a, b| b.total_cmp(a));
    rates
}

/// The dedicated plant's sampled model over one period as `doggo_discrete_model` takes it
/// (the same steps, about the hold, inputs in N·m), but each state read through the rates the
/// next step integrates ([`generalized_state`]).
fn dedicated_generalized_model(bot: &mut Doggo, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let plant = bot.plant_mut();
    let hold = plant.holding_torque();
    let hx = [1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2];
    let model = linearize_discrete(&[0.0; 6], &hold, &hx, 0.1, dt, |x, u| {
        let state = DoggoState {
            theta: [x[0], x[1]],
            phi: x[2],
            theta_rate: [x[3], x[4]],
            phi_rate: x[5],
        };
        plant.advance_state(&state, [u[0], u[1]], dt);
        generalized_state(plant)
    });
    (model.ad, model.bd)
}

/// The dedicated plant's state with the rates the next step integrates, its multibody's
/// generalized velocities (what the generic simulation reads as its state), in the report's
/// order. Every joint of the chain turns about +y, so the body's pitch rate is their sum.
fn generalized_state(plant: &DoggoPlant) -> Vec<f64> {
    let s = plant.state();
    let [foot, knee, hip] = plant.joint_rates();
    vec![s.theta[0], s.theta[1], s.phi, knee, hip, foot + knee + hip]
}

fn loaded(text: &str) -> LoadedRobot {
    LoadedRobot::from_text(text, &path(), &RunSettings::default()).expect("robot file")
}

#[test]
fn under_the_same_commands_both_simulations_follow_the_same_path() {
    let robot = loaded(&doggo());
    let (mut bot, _, _) = dedicated_model(&robot.config);
    let mut sim = RobotSim::new(&robot.config).expect("sim");
    // From the shipped 0.004 rad: 0.2 s of knee and hip currents about the hold, the knee's
    // swinging through ±2 A and the hip's through ±1 A, the leg folding and the body tipping.
    let mut largest = [0.0f64; 6];
    let mut worst = [0.0f64; 6];
    for k in 0..40 {
        let t = k as f64 / 200.0;
        let values = [2.0 * (20.0 * t).sin(), -(13.0 * t).cos()];
        bot.write(&CommandFrame {
            values,
            enable: true,
        })
        .expect("dedicated step");
        sim.advance(&values, true).expect("files step");
        let d = generalized_state(bot.plant());
        let f = sim.plant().state();
        for i in 0..6 {
            largest[i] = largest[i].max(d[i].abs());
            worst[i] = worst[i].max((f[i] - d[i]).abs());
        }
    }
    eprintln!("largest {largest:?}\nlargest difference {worst:?}");
    for i in 0..6 {
        assert!(largest[i] > 1e-3, "state {i} moved: {largest:?}");
        assert!(
            worst[i] <= 1e-4 * largest[i],
            "state {i}: {worst:?} of {largest:?}"
        );
    }
}

#[test]
fn the_sampled_models_unstable_poles_and_input_matrices_agree_within_1_percent() {
    let robot = loaded(&doggo());
    let rate = *robot.config.loop_.rate_hz.get_ref();
    let (mut bot, shipped_ad, _) = dedicated_model(&robot.config);
    let (ad, bd) = dedicated_generalized_model(&mut bot, 1.0 / rate);
    let model = RobotSim::new(&robot.config).expect("sim").linearize();
    let (dedicated, files) = (unstable_rates(&ad, rate), unstable_rates(&model.ad, rate));
    let shipped = unstable_rates(&shipped_ad, rate);
    eprintln!("unstable rates (1/s): dedicated {dedicated:?}, from files {files:?}, the dedicated design's {shipped:?}");
    // The leg collapsing, the body on the hip, the whole robot over the foot.
    assert_eq!(dedicated.len(), 3, "{dedicated:?}");
    assert_eq!(files.len(), 3, "{files:?}");
    assert_eq!(shipped.len(), 3, "{shipped:?}");
    for ((f, d), s) in files.iter().zip(&dedicated).zip(&shipped) {
        assert!((f - d).abs() <= 0.01 * d, "unstable rate {f} against {d}");
        // The dedicated design reads the rates one solver substep late: 1.2 % slow.
        assert!(
            s < d && d - s <= 0.015 * d,
            "the dedicated design's {s} against {d}"
        );
    }
    let largest = bd.amax();
    eprintln!("Bd dedicated {bd:.6}Bd from files {:.6}", model.bd);
    for (f, d) in model.bd.iter().zip(bd.iter()) {
        assert!(
            (f - d).abs() <= 0.01 * d.abs().max(0.01 * largest),
            "Bd entry {f} against {d}"
        );
    }
}

/// The file's controller (designed on the generic simulation's model) on the dedicated
/// simulation and on the generic one.
fn one_controller(text: &str) -> (Figures, Figures) {
    let robot = loaded(text);
    let mut sim = RobotSim::new(&robot.config).expect("sim");
    let (mut on_dedicated, _) = file_controller::<5, 2>(&robot, &mut sim).expect("design");
    let (mut on_files, _) = file_controller::<5, 2>(&robot, &mut sim).expect("design");
    let (bot, _, _) = dedicated_model(&robot.config);
    let mut hardware = pushed(bot, &robot.config);
    let d = run(
        &robot.config,
        &mut hardware,
        &mut on_dedicated,
        |h: &PushedDoggo| h.bot.plant().state().theta,
    );
    let f = run(&robot.config, &mut sim, &mut on_files, |s: &RobotSim| {
        let x = s.plant().state();
        [x[0], x[1]]
    });
    (d, f)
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
    // 2 %: the dedicated plant's encoder rates are the links' (one solver substep late), the
    // generic one's the generalized rates (peak 0.0857 against 0.0869 rad from the start tilt).
    let (d, f) = one_controller(&doggo());
    agree("shipped 0.004 rad", &d, &f, 0.02, 1e-4);
    assert_eq!(d.tripped, 0, "the shipped tilt is caught: {d:?}");
    assert!(d.stats.settled(), "{d:?}");
    let (d, f) = one_controller(&push_text());
    agree("push 0.01 N·s at 2 s", &d, &f, 0.02, 1e-4);
    assert_eq!(d.tripped, 0, "the push is recovered: {d:?}");
    assert!(d.stats.peak_after_push > 0.01, "{d:?}");
}

#[test]
fn under_one_controller_a_tilt_beyond_the_current_limit_trips_alike() {
    // Both motors saturate from the first cycle and the robot tips over its foot: the safety
    // layer must trip within one MoCap sample (two cycles: φ is read at 100 Hz in the 200 Hz
    // loop, so a trip falls on one cycle of two). What the limp chain does after that (a triple
    // pendulum swinging about the pin) is chaotic, so only the fall is compared.
    let (d, f) = one_controller(&fall_text());
    eprintln!("0.006 rad:\n  dedicated  {d:?}\n  from files {f:?}");
    let (Some(fd), Some(ff)) = (d.first_trip, f.first_trip) else {
        panic!("both trip: {d:?} {f:?}");
    };
    assert!(
        fd.abs_diff(ff) <= 2,
        "first trip at cycle {ff} against {fd}"
    );
    assert!(
        d.tripped.abs_diff(f.tripped) <= 2,
        "{} against {}",
        f.tripped,
        d.tripped
    );
}

#[test]
fn each_paths_own_design_balances_the_shipped_tilt_and_falls_from_the_same_one() {
    // The figures differ by the dedicated design's late rates (see the module's doc), not
    // within noise: here only what both must do.
    let text = doggo();
    let (d, f) = (dedicated(&text), from_files(&text));
    eprintln!("shipped:\n  dedicated  {d:?}\n  from files {f:?}");
    assert_eq!((d.tripped, f.tripped), (0, 0));
    assert!(d.stats.settled() && f.stats.settled());
    assert!((d.stats.peak - f.stats.peak).abs() <= 0.01 * d.stats.peak);
    let text = fall_text();
    let (d, f) = (dedicated(&text), from_files(&text));
    eprintln!("0.006 rad:\n  dedicated  {d:?}\n  from files {f:?}");
    assert!(d.tripped > 0 && f.tripped > 0);
}
