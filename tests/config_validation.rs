//! Every numeric value of a robot config is range-checked when the file is read: a value out of
//! range is an error naming the file, the line of the value itself, the key, the value as written
//! and what is allowed; none of these configs may get as far as a run.

use std::path::{Path, PathBuf};
use upright::config::RobotConfig;

fn robots() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots")
}

/// One bad edit of a shipped config: `from` (its first occurrence) becomes `to`.
struct Case {
    robot: &'static str,
    from: &'static str,
    to: &'static str,
    /// The key the error must name.
    key: &'static str,
}

const fn bbot(from: &'static str, to: &'static str, key: &'static str) -> Case {
    Case {
        robot: "bbot.toml",
        from,
        to,
        key,
    }
}

const fn doggo(from: &'static str, to: &'static str, key: &'static str) -> Case {
    Case {
        robot: "doggo.toml",
        from,
        to,
        key,
    }
}

const CASES: &[Case] = &[
    bbot("duration_s = 10.0", "duration_s = -5.0", "loop.duration_s"),
    bbot("duration_s = 10.0", "duration_s = nan", "loop.duration_s"),
    bbot("duration_s = 10.0", "duration_s = inf", "loop.duration_s"),
    // 1e-5 s at 1 kHz rounds to no cycle at all.
    bbot("duration_s = 10.0", "duration_s = 1e-5", "loop.duration_s"),
    bbot("rate_hz = 1000.0", "rate_hz = 1e9", "loop.rate_hz"),
    bbot("rate_hz = 1000.0", "rate_hz = 1e300", "loop.rate_hz"),
    bbot("limit = 885.0", "limit = 0.0", "actuators.pwm_left.limit"),
    bbot(
        "limit = 885.0",
        "limit = -885.0",
        "actuators.pwm_left.limit",
    ),
    bbot("limit = 885.0", "limit = inf", "actuators.pwm_left.limit"),
    bbot("limit = 885.0", "limit = nan", "actuators.pwm_left.limit"),
    bbot(
        "limit = 885.0",
        "limit = 885.0\nrate_limit = -1.0",
        "actuators.pwm_left.rate_limit",
    ),
    bbot("scale = 1.0", "scale = 0.0", "actuators.pwm_left.scale"),
    bbot("scale = 1.0", "scale = nan", "actuators.pwm_left.scale"),
    bbot(
        "window = [-0.8, 0.8]",
        "window = [0.8, -0.8]",
        "sensors.pitch.window",
    ),
    bbot(
        "window = [-0.8, 0.8]",
        "window = [nan, 0.8]",
        "sensors.pitch.window",
    ),
    bbot(
        "window = [-0.8, 0.8]",
        "window = [-0.8, 0.8, 3.0]",
        "sensors.pitch.window",
    ),
    bbot(
        "noise_variance = 1e-6",
        "noise_variance = -1e-6",
        "sensors.pitch.noise_variance",
    ),
    bbot(
        "gate_chi2 = 10.83",
        "gate_chi2 = -1.0",
        "estimator.gate_chi2",
    ),
    bbot(
        "gate_chi2 = 10.83",
        "gate_chi2 = nan",
        "estimator.gate_chi2",
    ),
    bbot(
        "[0.0, 1e-8, 1e-6, 1e-4, 1e-4]",
        "[0.0, -1e-8, 1e-6, 1e-4, 1e-4]",
        "estimator.process_noise_diag[1]",
    ),
    bbot(
        "q_diag = [1.0, 100.0",
        "q_diag = [1.0, -100.0",
        "lqr.q_diag[1]",
    ),
    bbot("r_diag = [1e-4]", "r_diag = [0.0]", "lqr.r_diag[0]"),
    bbot(
        "initial_pitch = 0.05",
        "initial_pitch = nan",
        "sim.initial_pitch",
    ),
    bbot(
        "initial_pitch = 0.05",
        "initial_pitch = 1e300",
        "sim.initial_pitch",
    ),
    bbot(
        "push_impulse = 0.2",
        "push_impulse = nan",
        "sim.push_impulse",
    ),
    bbot(
        "push_impulse = 0.2",
        "push_impulse = 1e30",
        "sim.push_impulse",
    ),
    bbot("push_at_s = 3.0", "push_at_s = -1.0", "sim.push_at_s"),
    bbot(
        "push_impulse = 0.2",
        "push_impulse = 0.2\nundeclared_deadband = -3.0",
        "sim.undeclared_deadband",
    ),
    bbot("tilt_limit = 0.6", "tilt_limit = -0.6", "safety.tilt_limit"),
    bbot("tilt_limit = 0.6", "tilt_limit = nan", "safety.tilt_limit"),
    // Found before, but at line 1 (sensors.*.state, safety.tilt_channel) or at the r_diag line
    // (model_input): now at the value's own line.
    bbot("state = 1", "state = 99", "sensors.pitch.state"),
    bbot(
        "tilt_channel = \"pitch\"",
        "tilt_channel = \"roll\"",
        "safety.tilt_channel",
    ),
    bbot(
        "model_input = 0",
        "model_input = 3",
        "actuators.pwm_left.model_input",
    ),
    doggo(
        "deadband_compensation = 0.0",
        "deadband_compensation = -0.1",
        "actuators.current_knee.deadband_compensation",
    ),
    doggo(
        "deadband_compensation = 0.0",
        "deadband_compensation = nan",
        "actuators.current_knee.deadband_compensation",
    ),
    doggo(
        "[125, 125, -33, 0, 0, 0],",
        "[125, 125, nan, 0, 0, 0],",
        "model.A[3][2]",
    ),
    doggo(
        "[125, 125, -33, 0, 0, 0],",
        "[125, 125, -33],",
        "model.A[3]",
    ),
    doggo(
        "B = [[0, 0], [0, 0], [0, 0], [41, 39]",
        "B = [[0, 0], [0, 0], [41, 39]",
        "model.B",
    ),
    doggo(
        "window = [-1.0, 1.0]",
        "window = [1.0, 1.0]",
        "sensors.theta1.window",
    ),
];

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text.find(needle).expect("edited text");
    text[..at].matches('\n').count() + 1
}

#[test]
fn every_out_of_range_value_is_named_with_its_file_line_and_key() {
    let mut failures = Vec::new();
    for case in CASES {
        let good = std::fs::read_to_string(robots().join(case.robot)).expect("shipped config");
        assert!(
            good.contains(case.from),
            "{}: no {:?}",
            case.robot,
            case.from
        );
        let text = good.replacen(case.from, case.to, 1);
        // The line of the value itself (the last line of a multi-line edit).
        let line = line_of(&text, case.to) + case.to.matches('\n').count();
        let name = format!("edited-{}", case.robot);
        let expected = format!("{name}:{line}: key `{}`", case.key);
        match RobotConfig::from_str_at(&text, Path::new(&name)) {
            Ok(_) => failures.push(format!("{:?}: loaded", case.to)),
            Err(e) => {
                let message = e.to_string();
                if !message.starts_with(&expected) {
                    failures.push(format!("{:?}: {message} (expected {expected})", case.to));
                }
                if message.contains("Some(") || message.contains(" { ") {
                    failures.push(format!("{:?}: Debug text in {message}", case.to));
                }
                if e.line() != Some(line) {
                    failures.push(format!("{:?}: line() is {:?}", case.to, e.line()));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_range_error_says_the_value_as_written_and_what_is_allowed() {
    let good = std::fs::read_to_string(robots().join("bbot.toml")).expect("bbot.toml");
    let text = good.replacen("limit = 885.0", "limit = -885.0", 1);
    let e = RobotConfig::from_str_at(&text, Path::new("b.toml")).unwrap_err();
    let line = line_of(&good, "limit = 885.0");
    assert_eq!(
        e.to_string(),
        format!(
            "b.toml:{line}: key `actuators.pwm_left.limit` = -885.0: expected a finite number > 0"
        )
    );
    let text = good.replacen("rate_hz = 1000.0", "rate_hz = 1e9", 1);
    let e = RobotConfig::from_str_at(&text, Path::new("b.toml")).unwrap_err();
    let line = line_of(&good, "rate_hz = 1000.0");
    assert_eq!(
        e.to_string(),
        format!(
            "b.toml:{line}: key `loop.rate_hz` = 1e9: expected a finite number in (0, 100000] (Hz)"
        )
    );
    let text = good.replacen("window = [-0.8, 0.8]", "window = [-0.8, 0.8, 3.0]", 1);
    let e = RobotConfig::from_str_at(&text, Path::new("b.toml")).unwrap_err();
    let line = line_of(&good, "window = [-0.8, 0.8]");
    assert_eq!(
        e.to_string(),
        format!("b.toml:{line}: key `sensors.pitch.window` = [-0.8, 0.8, 3.0]: expected [min, max], two finite numbers with min < max")
    );
}

#[test]
fn the_shipped_configs_pass_every_check() {
    for robot in ["bbot.toml", "doggo.toml"] {
        let loaded = RobotConfig::from_path(&robots().join(robot));
        assert!(
            loaded.is_ok(),
            "{robot}: {:?}",
            loaded.err().map(|e| e.to_string())
        );
    }
}

/// Limits that bypass the file (set in code after loading) still fail with text, not Debug.
#[test]
fn unusable_safety_limits_are_explained_in_words() {
    let doggo = RobotConfig::from_path(&robots().join("doggo.toml")).expect("doggo.toml");
    let upright::config::ModelConfig::Matrices { a, b } = &doggo.model else {
        panic!("doggo has matrices")
    };
    let a = nalgebra::DMatrix::from_fn(6, 6, |i, j| a[i][j]);
    let b = nalgebra::DMatrix::from_fn(6, 2, |i, j| b[i][j]);
    let mut nan_limit = doggo.clone();
    nan_limit.actuators[0].limit = f64::NAN;
    let mut bad_tilt = doggo.clone();
    bad_tilt.safety.tilt_limit = Some(-0.4);
    for (config, says) in [
        (nan_limit, "actuator 0: its command window is empty or NaN"),
        (bad_tilt, "the tilt cutoff is unusable"),
    ] {
        let message = upright::robot::build_controller::<nalgebra::U6, 2, 5>(&config, &a, &b)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(message.starts_with("safety limits: "), "{message}");
        assert!(message.contains(says), "{message}");
        assert!(
            !message.contains("EmptyCommandWindow") && !message.contains("BadTilt"),
            "{message}"
        );
    }
}
