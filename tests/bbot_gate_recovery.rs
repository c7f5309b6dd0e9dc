//! Issue #14: the estimator's outlier gate must reject spikes, never the truth. Bbot from
//! `robots/bbot.toml` at several loop rates, in lockstep, with the config's 0.2 N·s push and the
//! per-channel χ² gate on, must recover the push; with encoder spikes and sensor noise injected
//! into the simulation it must still recover, and the spikes must still be rejected.
//!
//! Before the fix the gate locked the truth out after the push: at 80 Hz the tilt reached 179°
//! (523 tripped cycles, 1936 rejections), at 200 Hz 179.6° (1241 tripped cycles).

mod common_cli;

use common_cli::{only_log, root, upright, Scratch};
use nalgebra::U5;
use upright::config::RobotConfig;
use upright::robot::{build_controller_discrete, BalanceStats};
use upright_core::{CommandFrame, Controller, Hardware, SensorFrame};
use upright_sim::RobotSim;

/// Sensor order of the sim and the config.
const PITCH: usize = 0;
const WHEELS: [usize; 2] = [3, 4];
/// Encoder spike height (rad/s: Doggo's, 500 σ of the encoder noise) and chance per sample.
const SPIKE: f64 = 5.0;
const SPIKE_PROBABILITY: f64 = 0.02;
/// Cycles after a real jump (the start from the configured tilt against an estimate at 0,
/// the push) during which a spike on an encoder may be re-admitted with the jump that the
/// other sensors see.
const JUMP_WINDOW: u64 = 4;
/// Run length (s): the push at 3 s, the verdict on the last second, as `upright run` judges.
const DURATION_S: f64 = 6.0;

/// `robots/bbot.toml` at `rate_hz` with `seed`, run for [`DURATION_S`].
fn config_text(rate_hz: f64, seed: u64) -> String {
    let text = std::fs::read_to_string(root().join("robots/bbot.toml")).expect("bbot.toml");
    let out = text
        .replace("rate_hz = 1000.0", &format!("rate_hz = {rate_hz:.1}"))
        .replace(
            "duration_s = 10.0",
            &format!("duration_s = {DURATION_S:.1}"),
        )
        .replace("seed = 1\n", &format!("seed = {seed}\n"));
    assert!(out.contains(&format!("rate_hz = {rate_hz:.1}")) && out.contains("gate_chi2 = 10.83"));
    out
}

#[test]
fn upright_run_recovers_the_configs_push_with_the_gate_on_at_80_and_200_hz() {
    let scratch = Scratch::new("gate", "push");
    let dir = scratch.path();
    // The robot file names its URDF beside it.
    std::fs::copy(root().join("robots/bbot.urdf"), dir.join("bbot.urdf")).expect("copy URDF");
    for rate in [80.0, 200.0] {
        let robot = dir.join(format!("bbot_{rate}.toml"));
        std::fs::write(&robot, config_text(rate, 1)).expect("write config");
        let out = upright()
            .args(["run", "--robot", &robot.display().to_string(), "--log"])
            .arg(dir.join(format!("log_{rate}")))
            .output()
            .expect("run upright");
        let stdout = String::from_utf8_lossy(&out.stdout);
        eprintln!("{rate} Hz:\n{stdout}");
        assert!(out.status.success(), "{rate} Hz: {stdout}");
        assert!(
            stdout.contains("recovered            yes") && stdout.contains(" 0 tripped cycles"),
            "{rate} Hz: the push was not recovered:\n{stdout}"
        );
        // The re-admissions are counted in the summary and logged per cycle in /timing.
        let counted: u64 = stdout
            .split("estimator rejections, ")
            .nth(1)
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no re-admission count:\n{stdout}"));
        assert!(
            counted > 0,
            "{rate} Hz: the push re-admits measurements:\n{stdout}"
        );
        let log = only_log(&dir.join(format!("log_{rate}")));
        let contents = upright::log::read_log(&log).expect("the log reads");
        let timing = &contents.channels["/timing"];
        let logged: f64 = timing
            .messages
            .iter()
            .filter_map(|m| m.get("readmitted").and_then(serde_json::Value::as_f64))
            .sum();
        assert_eq!(
            logged as u64, counted,
            "{rate} Hz: the log's /timing.readmitted"
        );
    }
}

/// What one run did.
#[derive(Clone, Copy, Debug, Default)]
struct Figures {
    balance: BalanceStats,
    tripped: u64,
    rejected: u64,
    readmitted: u64,
    /// Encoder samples the sim spiked (off the truth by more than half a spike).
    spikes: u64,
    /// Of those, the ones the gate rejected.
    spikes_rejected: u64,
    /// Spikes let through away from the run's two real jumps (the start, the push).
    spikes_admitted_elsewhere: u64,
}

impl Figures {
    /// `upright run`'s verdict: the last second settled and the safety layer never tripped.
    fn recovered(&self) -> bool {
        self.balance.settled() && self.tripped == 0
    }
}

impl std::fmt::Display for Figures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "peak after push {:.1}°, last second {:.4} rad, {} tripped cycles, {} rejections, \
             {} re-admissions, {} of {} spikes rejected",
            self.balance.peak_after_push.to_degrees(),
            self.balance.tail_peak,
            self.tripped,
            self.rejected,
            self.readmitted,
            self.spikes_rejected,
            self.spikes
        )
    }
}

/// Noise as the config's sensor variances say on every channel, and on both wheel encoders
/// (the sensors that read a joint's rate) [`SPIKE_PROBABILITY`] of the samples spiked by
/// ±[`SPIKE`]: `[sim] sensor_noise` and `velocity_spikes` of the robot file.
fn with_noise_and_spikes(text: &str) -> String {
    let out = text.replacen(
        "[sim]\n",
        &format!(
            "[sim]\nsensor_noise = true\nvelocity_spikes = {{ probability = {SPIKE_PROBABILITY}, \
             magnitude = {SPIKE} }}\n"
        ),
        1,
    );
    assert!(out.contains("velocity_spikes"));
    out
}

/// Runs Bbot at `rate_hz` with `seed` and the spikes in lockstep, as `upright run` would (the
/// simulation of its files with the file's push, the controller designed on its sampled
/// linearization), counting what the gate did to each spike.
fn run_with_spikes(rate_hz: f64, seed: u64) -> Figures {
    let path = root().join("robots/bbot.toml");
    let text = with_noise_and_spikes(&config_text(rate_hz, seed));
    let config = RobotConfig::from_str_at(&text, &path).expect("config");
    let mut hardware = RobotSim::new(&config).expect("sim");
    let model = hardware.linearize();
    let (mut controller, _): (Controller<U5, 2, 5>, _) =
        build_controller_discrete(&config, model.ad, model.bd).expect("controller");
    // The true value each sensor reads: the state it measures.
    let measured: Vec<Option<usize>> = config.sensors.iter().map(|s| s.state).collect();
    let cycles = (DURATION_S * rate_hz).round() as u64;
    let push = config.sim.push_at_s.map(|t| (t * rate_hz).round() as u64);
    let tail = cycles.saturating_sub(rate_hz as u64);
    let mut frame = SensorFrame::<5>::default();
    let mut figures = Figures::default();
    for cycle in 0..cycles {
        Hardware::<5, 2>::read(&mut hardware, &mut frame).expect("read");
        let state = hardware.plant().state();
        let before = *controller.estimator().rejections();
        let out = controller.step(&frame).expect("step");
        Hardware::<5, 2>::write(&mut hardware, &out.command).expect("write");
        for i in WHEELS {
            let truth = state[measured[i].expect("a wheel sensor measures a state")];
            if (frame.values[i] - truth).abs() > SPIKE / 2.0 {
                figures.spikes += 1;
                let rejected = controller.estimator().rejections()[i] > before[i];
                figures.spikes_rejected += u64::from(rejected);
                let near_jump = cycle < JUMP_WINDOW
                    || push.is_some_and(|p| (p..=p + JUMP_WINDOW).contains(&cycle));
                figures.spikes_admitted_elsewhere += u64::from(!rejected && !near_jump);
            }
        }
        figures.balance.add(cycle, frame.values[PITCH], push, tail);
        figures.tripped += u64::from(out.safety.tripped.is_some());
        figures.rejected += u64::from(out.update.rejected);
        figures.readmitted += u64::from(out.update.readmitted);
    }
    Hardware::<5, 2>::write(&mut hardware, &CommandFrame::SAFE).expect("safe");
    figures
}

/// The battery at one rate: three seeds, each must recover and reject every spike except one
/// that coincides with a real jump, which the other sensors see and the gate re-admits whole.
fn battery(rate_hz: f64) {
    let mut failures = Vec::new();
    for seed in [1, 2, 3] {
        let figures = run_with_spikes(rate_hz, seed);
        eprintln!("{rate_hz} Hz, seed {seed}: {figures}");
        let near_jumps =
            figures.spikes - figures.spikes_rejected - figures.spikes_admitted_elsewhere;
        if !figures.recovered()
            || figures.spikes == 0
            || figures.spikes_admitted_elsewhere > 0
            || near_jumps > 2
        {
            failures.push(format!("{rate_hz} Hz, seed {seed}: {figures}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn with_encoder_spikes_bbot_recovers_its_push_at_80_hz_and_the_spikes_are_rejected() {
    battery(80.0);
}

#[test]
fn with_encoder_spikes_bbot_recovers_its_push_at_100_hz_and_the_spikes_are_rejected() {
    battery(100.0);
}

#[test]
fn with_encoder_spikes_bbot_recovers_its_push_at_200_hz_and_the_spikes_are_rejected() {
    battery(200.0);
}

#[test]
fn with_encoder_spikes_bbot_recovers_its_push_at_500_hz_and_the_spikes_are_rejected() {
    battery(500.0);
}

#[test]
fn with_encoder_spikes_bbot_recovers_its_push_at_1000_hz_and_the_spikes_are_rejected() {
    battery(1000.0);
}

#[test]
fn the_spike_count_sees_the_injected_spikes() {
    // The battery's tally is only as good as its detector: at 2 % on two channels, 6 s at
    // 500 Hz hold about 120 spikes.
    let figures = run_with_spikes(500.0, 1);
    assert!(
        (60..=180).contains(&figures.spikes),
        "{} spikes detected",
        figures.spikes
    );
}
