//! Issue #15: `[[actuators]] hold_current`, the feed-forward a bent leg stands on, is data. The
//! file's value is range-checked with its key and line; the simulation of Doggo from its files
//! stands still on it with zero command (and folds without it); the ODrive backends read it.

use std::path::{Path, PathBuf};

use upright::backend::FileOdriveBus;
use upright::config::RobotConfig;
use upright_sim::RobotSim;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn study_text() -> String {
    std::fs::read_to_string(root().join("robots/doggo_report_conditions.toml")).unwrap()
}

const HOLD: &str = "hold_current = 10.2777";

fn parse(text: &str) -> Result<RobotConfig, String> {
    let path = root().join("robots/doggo_report_conditions.toml");
    RobotConfig::from_str_at(text, &path).map_err(|e| e.to_string())
}

/// The largest |θ1| (the knee, rad) over `seconds` of zero command from rest upright.
fn drift_at_zero_command(config: &RobotConfig, seconds: f64) -> f64 {
    let mut sim = RobotSim::new(config).unwrap();
    let rate = *config.loop_.rate_hz.get_ref();
    let mut peak = 0.0_f64;
    for _ in 0..(seconds * rate) as usize {
        if sim.advance(&[0.0, 0.0], true).is_err() {
            return f64::INFINITY;
        }
        peak = peak.max(sim.plant().state()[0].abs());
    }
    peak
}

#[test]
fn the_bent_knee_stands_on_its_hold_current_and_folds_without_it() {
    let text = study_text();
    let held = parse(&text).unwrap();
    assert_eq!(held.actuators[0].hold_current, 10.2777);
    assert_eq!(held.actuators[1].hold_current, 0.0, "absent: 0");
    let with = drift_at_zero_command(&held, 0.2);
    let line = format!("{HOLD}   # A");
    assert!(text.contains(&line));
    let without = parse(&text.replacen(&line, "# A", 1)).unwrap();
    let folded = drift_at_zero_command(&without, 0.2);
    println!("largest |θ1| over 0.2 s at zero command: with the hold {with:.2e} rad, without {folded:.3} rad");
    // Held, only the fifth digit of the hold is off the equilibrium (10.27765 A): the 52 1/s
    // mode grows from there to 0.017 rad in 0.2 s. Without it the knee folds to its 2 rad limit.
    assert!(with < 0.05, "{with}");
    assert!(folded > 1.0, "{folded}");
}

#[test]
fn a_hold_current_out_of_range_or_on_a_pwm_actuator_names_its_key_and_line() {
    let text = study_text();
    let line = text.lines().position(|l| l.starts_with(HOLD)).unwrap() + 1;
    for bad in ["1000.0", "nan"] {
        let e = parse(&text.replacen(HOLD, &format!("hold_current = {bad}"), 1)).unwrap_err();
        assert!(
            e.contains("actuators.current_knee.hold_current") && e.contains(&format!(":{line}:")),
            "{e}"
        );
    }
    let pwm = text.replacen(
        "kind = \"current\"\njoint = \"knee\"\nmotor = \"odrive_current\"",
        "kind = \"pwm\"\njoint = \"knee\"\nmotor = \"xm430_pwm\"",
        1,
    );
    assert_ne!(pwm, text);
    let e = parse(&pwm).unwrap_err();
    assert!(
        e.contains("hold_current") && e.contains("kind = \"current\""),
        "{e}"
    );
}

/// Wheel rate (rad/s) after `cycles` enabled zero commands through the reaction wheel's
/// emulated ODrive board, its backend holding `hold` A on the wheel (the emulated simulation adds
/// none of its own).
#[cfg(unix)]
fn wheel_rate_through_the_board(config: &RobotConfig, holds: Vec<f64>, cycles: usize) -> f64 {
    use upright::backend::{FileOdrive, FileOdriveEmulator};
    use upright_core::{CommandFrame, Hardware, SensorFrame};
    use upright_drivers::odrive::{ClientConfig, Framing, SerialTransport};
    let mut bus = FileOdriveBus::from_robot(config).unwrap_or_else(|e| panic!("{e}"));
    let emulator = FileOdriveEmulator::start(RobotSim::new(config).unwrap(), &bus, config).unwrap();
    bus.holds = holds;
    let path = emulator.board_path(0).unwrap().display().to_string();
    let transport = SerialTransport::open(&path, 115_200).unwrap();
    let client = ClientConfig {
        response_timeout: std::time::Duration::from_secs(5),
        ..ClientConfig::new(Framing::Stream)
    };
    let mut board = FileOdrive::connect(vec![transport], bus, &client).unwrap();
    let mut frame = SensorFrame::<4>::default();
    let zero = CommandFrame {
        values: [0.0],
        enable: true,
    };
    for _ in 0..cycles {
        Hardware::<4, 1>::read(&mut board, &mut frame).unwrap();
        Hardware::<4, 1>::write(&mut board, &zero).unwrap();
    }
    Hardware::<4, 1>::read(&mut board, &mut frame).unwrap();
    board.shutdown().unwrap();
    emulator.stop().unwrap();
    frame.values[3]
}

#[cfg(unix)]
#[test]
fn the_file_odrive_backend_adds_the_hold_the_emulated_board_does_not() {
    let path = root().join("robots/reaction_wheel.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let limit = "limit = 30.0               # A: motor.config.current_lim\n";
    assert!(text.contains(limit));
    let text = text.replacen(limit, &format!("{limit}hold_current = 1.0\n"), 1);
    let config = RobotConfig::from_str_at(&text, &path).unwrap();
    let bus = FileOdriveBus::from_robot(&config).unwrap();
    assert_eq!(bus.holds, vec![1.0]);
    // The simulation alone stands for the drive and adds the hold itself.
    let cycles = 50;
    let simulate = |config: &RobotConfig| {
        let mut sim = RobotSim::new(config).unwrap();
        for _ in 0..cycles {
            sim.advance(&[0.0], true).unwrap();
        }
        sim.plant().state()[3]
    };
    let simulated = simulate(&config);
    let mut unheld_config = config.clone();
    unheld_config.actuators[0].hold_current = 0.0;
    let simulated_unheld = simulate(&unheld_config);
    let through = wheel_rate_through_the_board(&config, bus.holds.clone(), cycles);
    let unheld = wheel_rate_through_the_board(&config, vec![0.0], cycles);
    println!(
        "wheel rate after {cycles} cycles at zero command (the pendulum falling from 0.05 rad): \
         1 A held: simulated {simulated:.4}, through the board {through:.4}; no hold: \
         simulated {simulated_unheld:.4}, backend without it {unheld:.4} rad/s"
    );
    assert!(
        (simulated - simulated_unheld).abs() > 1.0,
        "1 A spins the wheel"
    );
    let tolerance = 1e-3 * simulated.abs();
    assert!(
        (through - simulated).abs() < tolerance,
        "{through} vs {simulated}"
    );
    // A backend that adds no hold gets none from the board: the emulated drive adds nothing.
    assert!(
        (unheld - simulated_unheld).abs() < tolerance,
        "{unheld} vs {simulated_unheld}"
    );
}

#[test]
fn the_doggo_boards_carry_the_knees_hold() {
    let text = std::fs::read_to_string(root().join("robots/doggo.toml")).unwrap();
    let config = RobotConfig::from_str_at(&text, Path::new("robots/doggo.toml")).unwrap();
    let boards = FileOdriveBus::from_robot(&config).unwrap();
    assert_eq!(boards.holds, [10.2777, 0.0]);
}
