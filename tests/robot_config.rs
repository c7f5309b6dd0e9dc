//! Robot configs: the shipped ones load and design; bad ones name the file, line and key.

use std::path::{Path, PathBuf};
use upright::config::{ConfigError, ModelConfig, RobotConfig};

fn robots() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots")
}

#[test]
fn shipped_configs_load() {
    let bbot = RobotConfig::from_path(&robots().join("bbot.toml")).unwrap();
    assert_eq!(bbot.name, "bbot");
    assert_eq!(*bbot.loop_.rate_hz.get_ref(), 1000.0);
    assert_eq!(bbot.actuators.len(), 2);
    assert_eq!(bbot.sensors.len(), 5);
    let doggo = RobotConfig::from_path(&robots().join("doggo.toml")).unwrap();
    assert!(matches!(doggo.model, ModelConfig::Matrices { .. }));
    assert_eq!(doggo.actuators[0].scale, 39.5388);
}

#[test]
fn doggo_config_designs_the_reported_lqr() {
    let doggo = RobotConfig::from_path(&robots().join("doggo.toml")).unwrap();
    let ModelConfig::Matrices { a, b } = &doggo.model else {
        panic!("matrices")
    };
    let a = nalgebra::DMatrix::from_fn(6, 6, |i, j| a[i][j]);
    let b = nalgebra::DMatrix::from_fn(6, 2, |i, j| b[i][j]);
    let (_, design) =
        upright::robot::build_controller::<nalgebra::U6, 2, 5>(&doggo, &a, &b).unwrap();
    // 200 Hz exact ZOH: the golden gain's first entry (control-reference.md, table (b)).
    assert!(
        (design.lqr.k[(0, 2)] - 336.5771448).abs() < 1e-6,
        "K = {}",
        design.lqr.k
    );
}

/// 1-based line of the first `needle` in robots/bbot.toml.
fn line_of_bbot(needle: &str) -> usize {
    let text = std::fs::read_to_string(robots().join("bbot.toml")).unwrap();
    let at = text.find(needle).expect("in bbot.toml");
    text[..at].matches('\n').count() + 1
}

fn bad(name: &str, edit: impl Fn(String) -> String) -> ConfigError {
    let text = std::fs::read_to_string(robots().join("bbot.toml")).unwrap();
    RobotConfig::from_str_at(&edit(text), Path::new(name)).unwrap_err()
}

#[test]
fn unknown_key_is_rejected_with_file_and_line() {
    let e = bad("typo.toml", |t| {
        t.replace("duration_s = 10.0", "duration_s = 10.0\nduraton = 3")
    });
    let msg = e.to_string();
    assert!(msg.contains("typo.toml"), "{msg}");
    assert!(msg.contains("unknown field `duraton`"), "{msg}");
    let line = line_of_bbot("duration_s = 10.0") + 1;
    assert!(msg.contains(&format!("line {line}")), "{msg}");
}

#[test]
fn wrong_type_and_bad_values_name_the_key() {
    let msg = bad("type.toml", |t| {
        t.replace("rate_hz = 1000.0", "rate_hz = \"fast\"")
    })
    .to_string();
    assert!(
        msg.contains("type.toml") && msg.contains("rate_hz"),
        "{msg}"
    );
    let msg = bad("rate.toml", |t| {
        t.replace("rate_hz = 1000.0", "rate_hz = -1.0")
    })
    .to_string();
    let line = line_of_bbot("rate_hz = 1000.0");
    assert!(
        msg.contains(&format!("rate.toml:{line}: key `loop.rate_hz`")),
        "{msg}"
    );
    let e = bad("dir.toml", |t| {
        t.replacen("direction = 1 ", "direction = 2 ", 1)
    });
    assert!(
        e.to_string().contains("actuators.pwm_left.direction"),
        "{e}"
    );
    let e = bad("tilt.toml", |t| {
        t.replace("tilt_channel = \"pitch\"", "tilt_channel = \"roll\"")
    });
    assert!(e.to_string().contains("`roll` is not a sensor"), "{e}");
    let e = bad("noise.toml", |t| {
        t.replace("[0.0, 1e-8, 1e-6, 1e-4, 1e-4]", "[0.0, 1e-8]")
    });
    assert!(
        e.to_string().contains("estimator.process_noise_diag"),
        "{e}"
    );
}

#[test]
fn missing_file_names_it() {
    let e = RobotConfig::from_path(Path::new("robots/nope.toml")).unwrap_err();
    assert!(e.to_string().contains("robots/nope.toml"), "{e}");
}
