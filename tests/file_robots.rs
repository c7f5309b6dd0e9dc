//! Robots that are files only (robots/reaction_wheel.*, robots/cartpole.*, and variants that
//! exist only in a test's temporary folder): run, checked and refused from their TOML and URDF,
//! with no Rust written for them.

use std::path::{Path, PathBuf};

use std::sync::atomic::AtomicBool;

use upright::app::{run_inproc, InprocSummary, LoadedRobot, RunSettings};

#[cfg(unix)]
mod common_cli;
mod common_emulator;
use common_cli::{root, run as upright, text, Scratch};

/// A fresh folder for one test, removed when the test ends.
fn scratch(name: &str) -> Scratch {
    Scratch::new("file-robots", name)
}

/// The robot at `path` run in one process on the simulation, logging under `logs`.
fn run(path: &Path, logs: &Path) -> InprocSummary {
    let settings = RunSettings {
        log_dir: logs.to_path_buf(),
        ..RunSettings::default()
    };
    let robot = LoadedRobot::from_path(path, &settings).unwrap_or_else(|e| panic!("{e}"));
    run_inproc(&robot, &settings, &AtomicBool::new(false)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn each_new_robot_balances_10_s_through_its_push_in_one_process() {
    let logs = scratch("runs");
    for (file, tilt_limit) in [
        ("robots/reaction_wheel.toml", 0.5),
        ("robots/cartpole.toml", 0.5),
    ] {
        let s = run(&root().join(file), &logs);
        println!(
            "{file}: peak after the push {:.4} rad, last second {:.5} rad, {} records",
            s.balance.peak_after_push, s.balance.tail_peak, s.log.records
        );
        assert!(s.recovered, "{file}");
        assert_eq!(s.tripped_cycles, 0, "{file}");
        assert!(s.balance.after_push > 0, "{file}: the push came");
        // The push moved the robot, and it came back upright.
        assert!(s.balance.peak_after_push > 0.01, "{file}");
        assert!(s.balance.peak_after_push < tilt_limit / 2.0, "{file}");
        assert!(s.balance.tail_peak < 0.005, "{file}");
    }
    std::fs::remove_dir_all(&logs).unwrap();
}

#[test]
fn each_new_robot_passes_upright_check_on_the_simulation() {
    for file in ["robots/reaction_wheel.toml", "robots/cartpole.toml"] {
        let out = upright(&["check", "--robot", file]);
        let stdout = text(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{file}: {stdout}{}",
            text(&out.stderr)
        );
        assert!(
            stdout.contains("verdict: can run (0 warning(s))"),
            "{file}: {stdout}"
        );
        assert!(
            stdout.contains("1 unstable open-loop mode(s)"),
            "{file}: {stdout}"
        );
    }
}

/// robots/cartpole.urdf with the cart, the pole's mass and its length changed by 40 %, and
/// the TOML pointed at it, in `dir`; the TOML's path.
fn cartpole_variant(dir: &Path, toml_edits: &[(&str, &str)]) -> PathBuf {
    let urdf = std::fs::read_to_string(root().join("robots/cartpole.urdf")).unwrap();
    let edits = [
        // Cart 0.60 -> 0.84 kg.
        ("<mass value=\"0.60\"/>", "<mass value=\"0.84\"/>"),
        // Pole 0.15 -> 0.21 kg, 0.50 -> 0.70 m: centre of mass 0.35 m up, I = m l² / 12.
        (
            "<origin xyz=\"0 0 0.25\" rpy=\"0 0 0\"/>\n      <mass value=\"0.15\"/>",
            "<origin xyz=\"0 0 0.35\" rpy=\"0 0 0\"/>\n      <mass value=\"0.21\"/>",
        ),
        (
            "ixx=\"0.003125\" ixy=\"0\" ixz=\"0\" iyy=\"0.003125\"",
            "ixx=\"0.008575\" ixy=\"0\" ixz=\"0\" iyy=\"0.008575\"",
        ),
    ];
    let mut variant = urdf.clone();
    for (from, to) in edits {
        assert!(variant.contains(from), "cartpole.urdf has no `{from}`");
        variant = variant.replacen(from, to, 1);
    }
    std::fs::write(dir.join("variant.urdf"), variant).unwrap();
    let mut toml = std::fs::read_to_string(root().join("robots/cartpole.toml")).unwrap();
    for (from, to) in [("urdf = \"cartpole.urdf\"", "urdf = \"variant.urdf\"")]
        .iter()
        .chain(toml_edits)
    {
        assert!(toml.contains(from), "cartpole.toml has no `{from}`");
        toml = toml.replacen(from, to, 1);
    }
    let path = dir.join("variant.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

#[test]
fn a_robot_that_exists_only_in_a_temporary_folder_runs_on_its_own_linearization() {
    let dir = scratch("variant");
    let path = cartpole_variant(&dir, &[]);
    // Its own mechanics: λ² = m l g (M + m) / ((M + m)(I_c + m l²) − m² l²).
    let (cart, m, l, ic): (f64, f64, f64, f64) = (0.84, 0.21, 0.35, 0.008575);
    let growth =
        (m * l * 9.81 * (cart + m) / ((cart + m) * (ic + m * l * l) - (m * l).powi(2))).sqrt();
    let out = upright(&["check", "--robot", &path.display().to_string()]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains(&format!("{growth:.2} rad/s")),
        "{growth:.2}: {stdout}"
    );
    let s = run(&path, &dir.join("runs"));
    assert!(s.recovered, "the variant recovers");
    assert_eq!(s.tripped_cycles, 0);
    assert!(s.balance.peak_after_push > 0.01 && s.balance.tail_peak < 0.005);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_impossible_variant_is_refused_by_check_and_by_run() {
    let dir = scratch("impossible");
    // A drive 1000 times too weak: the LQR asks about 0.5 A for the file's own tilt.
    let path = cartpole_variant(&dir, &[("limit = 2.3 ", "limit = 0.0005 ")]);
    let arg = path.display().to_string();
    let out = upright(&["check", "--robot", &arg]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(2), "{stdout}");
    assert!(
        stdout.contains("FAIL     actuator belt_current"),
        "{stdout}"
    );
    assert!(stdout.contains("verdict: cannot run"), "{stdout}");
    let out = upright(&[
        "run",
        "--robot",
        &arg,
        "--log",
        &dir.join("runs").display().to_string(),
    ]);
    let stderr = text(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("variant.toml"), "{stderr}");
    assert!(
        stderr.contains("cannot run as configured: actuator belt_current"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn each_new_robot_balances_over_shared_memory_exactly_as_in_one_process() {
    let logs = scratch("shm");
    for file in ["robots/reaction_wheel.toml", "robots/cartpole.toml"] {
        let inproc = run(&root().join(file), &logs);
        let log = logs.display().to_string();
        let out = upright(&["run", "--robot", file, "--transport", "shm", "--log", &log]);
        let stdout = text(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{file}: {stdout}{}",
            text(&out.stderr)
        );
        assert!(
            stdout.contains("0 commands ignored, 0 tripped cycles"),
            "{stdout}"
        );
        assert!(stdout.contains("watchdog: not tripped"), "{stdout}");
        // Lockstep over iceoryx2 is the same loop on the same simulation: the same figures.
        let peak = inproc.balance.peak_after_push;
        let line = format!("peak after the push  {peak:.4} rad");
        assert!(
            stdout.contains(&line),
            "{file}: expected `{line}` in\n{stdout}"
        );
    }
    std::fs::remove_dir_all(&logs).unwrap();
}

#[cfg(unix)]
#[test]
fn the_cartpole_balances_through_its_emulated_dynamixel_bus() {
    let logs = scratch("dynamixel");
    let (emulator, pty) = common_emulator::start(&["--robot", "robots/cartpole.toml"]);
    let log = logs.display().to_string();
    let file = "robots/cartpole.toml";
    let out = upright(&[
        "run",
        "--robot",
        file,
        "--backend",
        "dynamixel",
        "--port",
        &pty,
        "--log",
        &log,
    ]);
    let emulated = common_emulator::stop(emulator);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    assert!(stdout.contains("on the Dynamixel bus at"), "{stdout}");
    assert!(stdout.contains("recovered            yes"), "{stdout}");
    assert!(stdout.contains("0 tripped cycles"), "{stdout}");
    // The emulator stepped the simulation once per command: 10 s at 200 Hz, and the setup's.
    let said = text(&emulated.stderr);
    assert!(emulated.status.success(), "{said}");
    assert!(said.contains("control periods simulated"), "{said}");
    // Through 4096-count encoders the push's peak is the simulated run's within 2 mrad.
    let sim = run(&root().join(file), &logs).balance.peak_after_push;
    let line = stdout
        .lines()
        .find(|l| l.contains("peak after the push"))
        .expect("a peak line");
    let bus: f64 = line
        .split_whitespace()
        .nth(4)
        .and_then(|v| v.parse().ok())
        .expect("a number");
    assert!((bus - sim).abs() < 2e-3, "bus {bus} vs simulation {sim}");
    std::fs::remove_dir_all(&logs).unwrap();
}

/// `upright probe` of `toml` against the cart-pole's emulated bus with `flip` servo IDs mounted
/// the other way round: its exit code and report.
#[cfg(unix)]
fn probe_against(toml: &str, flip: &[&str]) -> (Option<i32>, String) {
    let mut args = vec!["--robot", "robots/cartpole.toml"];
    for id in flip {
        args.extend(["--flip-id", id]);
    }
    let (emulator, pty) = common_emulator::start(&args);
    let out = upright(&["probe", "--robot", toml, "--port", &pty]);
    common_emulator::stop(emulator);
    (
        out.status.code(),
        format!("{}{}", text(&out.stdout), text(&out.stderr)),
    )
}

#[cfg(unix)]
#[test]
fn probe_finds_a_flipped_encoder_and_its_fix_makes_it_agree() {
    let (code, report) = probe_against("robots/cartpole.toml", &[]);
    assert_eq!(code, Some(0), "{report}");
    assert!(report.contains("pole_angle moved -0.0"), "{report}");
    assert!(
        report.contains("verdict: every direction agrees"),
        "{report}"
    );
    // The pole's servo mounted the other way round: its readings oppose the model's.
    let (code, report) = probe_against("robots/cartpole.toml", &["2"]);
    assert_eq!(code, Some(3), "{report}");
    assert!(report.contains("pole_angle moved +0.0"), "{report}");
    assert!(report.contains("cart_position moved +0.0"), "{report}");
    let fix = "backend.encoders.pole_servo.direction = -1";
    assert!(report.contains(fix), "{report}");
    // Writing the fix into a copy of the file makes the same robot agree.
    let dir = scratch("probe-fix");
    std::fs::copy(
        root().join("robots/cartpole.urdf"),
        dir.join("cartpole.urdf"),
    )
    .unwrap();
    let toml = std::fs::read_to_string(root().join("robots/cartpole.toml")).unwrap();
    let fixed = toml.replacen(
        "dynamixel_id = 2\n",
        "dynamixel_id = 2\ndirection = -1\n",
        1,
    );
    assert_ne!(fixed, toml);
    let path = dir.join("cartpole.toml");
    std::fs::write(&path, fixed).unwrap();
    let (code, report) = probe_against(&path.display().to_string(), &["2"]);
    assert_eq!(code, Some(0), "{report}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn the_reaction_wheel_balances_through_its_emulated_odrive() {
    let logs = scratch("odrive");
    let file = "robots/reaction_wheel.toml";
    let (emulator, board) = common_emulator::start(&["--robot", file]);
    let log = logs.display().to_string();
    let out = upright(&[
        "run",
        "--robot",
        file,
        "--backend",
        "odrive",
        "--port",
        &board,
        "--log",
        &log,
    ]);
    let emulated = common_emulator::stop(emulator);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    assert!(stdout.contains("on the ODrive boards at"), "{stdout}");
    assert!(stdout.contains("recovered            yes"), "{stdout}");
    assert!(stdout.contains("0 tripped cycles"), "{stdout}");
    let said = text(&emulated.stderr);
    assert!(emulated.status.success(), "{said}");
    // The encoders carry f32 turns: the push's peak is the simulation's to 1e-4 rad.
    let sim = run(&root().join(file), &logs).balance.peak_after_push;
    let line = stdout
        .lines()
        .find(|l| l.contains("peak after the push"))
        .expect("a peak line");
    let bus: f64 = line
        .split_whitespace()
        .nth(4)
        .and_then(|v| v.parse().ok())
        .expect("a number");
    assert!((bus - sim).abs() < 1e-4, "bus {bus} vs simulation {sim}");
    std::fs::remove_dir_all(&logs).unwrap();
}

/// robots/cartpole.toml without the `[[sensors]]` entries named in `drop`, with `edits` applied,
/// beside a copy of its URDF in `dir`; the TOML's path.
fn cartpole_without(dir: &Path, drop: &[&str], edits: &[(&str, &str)]) -> PathBuf {
    std::fs::copy(
        root().join("robots/cartpole.urdf"),
        dir.join("cartpole.urdf"),
    )
    .unwrap();
    let mut toml = std::fs::read_to_string(root().join("robots/cartpole.toml")).unwrap();
    for name in drop {
        let start = toml
            .find(&format!("[[sensors]]\nname = \"{name}\""))
            .unwrap_or_else(|| panic!("no sensor {name}"));
        let end = start + 1 + toml[start + 1..].find("\n[[").expect("a next table");
        toml.replace_range(start..end, "");
    }
    for (from, to) in edits {
        assert!(toml.contains(from), "cartpole.toml has no `{from}`");
        toml = toml.replacen(from, to, 1);
    }
    let path = dir.join("robot.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

#[test]
fn a_bus_too_slow_for_the_loop_is_refused_on_the_hardware_with_the_key_to_change() {
    let dir = scratch("slow-bus");
    let slow = ("latency_timer_ms = 1 ", "latency_timer_ms = 16 ");
    let path = cartpole_without(&dir, &[], &[slow]);
    let arg = path.display().to_string();
    let out = upright(&["check", "--robot", &arg, "--backend", "dynamixel"]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(stderr.contains(&format!("{arg}: bus:")), "{stderr}");
    assert!(stdout.contains("at most 60 Hz"), "{stdout}");
    assert!(stdout.contains("backend.latency_timer_ms = 1"), "{stdout}");
    // The encoder servo is a sensor: the check never suggests reading it only once.
    assert!(!stdout.contains("backend.leg_ids"), "{stdout}");
    // On the simulation the same bus is only a warning.
    let out = upright(&["check", "--robot", &arg]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stdout));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn with_their_declared_sensor_noise_both_robots_recover_on_every_seed() {
    // `[sim] sensor_noise = true`: each reading carries white noise of the sensor's declared
    // `noise_variance`, the variance the Kalman filter assumes. A battery of 8 seeds per robot.
    let dir = scratch("noisy");
    let mut recovered = 0;
    let mut runs = 0;
    for name in ["reaction_wheel", "cartpole"] {
        std::fs::copy(
            root().join(format!("robots/{name}.urdf")),
            dir.join(format!("{name}.urdf")),
        )
        .unwrap();
        let toml = std::fs::read_to_string(root().join(format!("robots/{name}.toml"))).unwrap();
        let noisy = toml.replacen("[sim]\n", "[sim]\nsensor_noise = true\n", 1);
        assert_ne!(noisy, toml);
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, noisy).unwrap();
        for seed in 1..=8 {
            let settings = RunSettings {
                log_dir: dir.join("runs"),
                seed: Some(seed),
                ..RunSettings::default()
            };
            let robot = LoadedRobot::from_path(&path, &settings).unwrap();
            let s = run_inproc(&robot, &settings, &AtomicBool::new(false)).unwrap();
            runs += 1;
            if s.recovered && s.tripped_cycles == 0 && s.balance.peak_after_push < 0.25 {
                recovered += 1;
            } else {
                println!("{name} seed {seed}: {}", s.balance);
            }
        }
    }
    println!("recovered {recovered} of {runs} noisy runs");
    assert_eq!(recovered, runs);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn probe_on_odrive_boards_finds_an_encoder_the_file_mounts_the_wrong_way() {
    // The emulator mounts the pivot's encoder as robots/reaction_wheel.toml says; the probed
    // copy claims it is reversed. The wheel's own encoder agrees either way, the pivot's not.
    let dir = scratch("probe-odrive");
    std::fs::copy(
        root().join("robots/reaction_wheel.urdf"),
        dir.join("reaction_wheel.urdf"),
    )
    .unwrap();
    let toml = std::fs::read_to_string(root().join("robots/reaction_wheel.toml")).unwrap();
    let wrong = toml.replacen(
        "board = 0\naxis = 1\n",
        "board = 0\naxis = 1\ndirection = -1\n",
        1,
    );
    assert_ne!(wrong, toml);
    let path = dir.join("reaction_wheel.toml");
    std::fs::write(&path, wrong).unwrap();
    let step = ["--fraction", "0.05", "--seconds", "0.2"];
    for (file, code) in [
        ("robots/reaction_wheel.toml".to_string(), 0),
        (path.display().to_string(), 3),
    ] {
        let (emulator, board) = common_emulator::start(&["--robot", "robots/reaction_wheel.toml"]);
        let mut args = vec!["probe", "--robot", &file, "--port", &board];
        args.extend(step);
        let out = upright(&args);
        common_emulator::stop(emulator);
        let report = text(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(code),
            "{file}: {report}{}",
            text(&out.stderr)
        );
        assert!(report.contains("wheel_angle moved +"), "{report}");
        if code == 3 {
            assert!(report.contains("pendulum_angle moved +0.0"), "{report}");
            assert!(
                report.contains("backend.encoders.pivot_encoder.direction = 1"),
                "{report}"
            );
        } else {
            assert!(report.contains("pendulum_angle moved -0.0"), "{report}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn two_motors_on_one_odrive_axis_are_refused_naming_both() {
    let dir = scratch("odrive-twice");
    std::fs::copy(
        root().join("robots/reaction_wheel.urdf"),
        dir.join("reaction_wheel.urdf"),
    )
    .unwrap();
    let toml = std::fs::read_to_string(root().join("robots/reaction_wheel.toml")).unwrap();
    let second = "[[backend.odrive.motors]]\nname = \"twin\"\nboard = 0\naxis = 0\nactuator = \"wheel_current\"\ndirection = 1\nencoder_direction = 1\n\n[[backend.encoders]]";
    let twice = toml.replacen("[[backend.encoders]]", second, 1);
    let path = dir.join("reaction_wheel.toml");
    std::fs::write(&path, twice).unwrap();
    let arg = path.display().to_string();
    let out = upright(&[
        "run",
        "--robot",
        &arg,
        "--backend",
        "odrive",
        "--port",
        "/dev/null",
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(
            "backend.odrive.motors.twin: board 0 axis 0 already drives motor `wheel_motor`"
        ),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bbot's own robot file under another name, so that only its data is used: the floating base on
/// two wheels is built from bbot.urdf by the generic simulation, the gain designed on that
/// simulation's sampled model; no Bbot code runs.
fn bbot_as_data(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("robots/bbot.toml")).unwrap();
    let urdf = root().join("robots/bbot.urdf");
    let text = text
        .replacen("name = \"bbot\"", "name = \"wheelbot\"", 1)
        .replacen(
            "urdf = \"bbot.urdf\"",
            &format!("urdf = {:?}", urdf.display().to_string()),
            1,
        );
    let path = dir.join("wheelbot.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn bbot_as_data_balances_through_its_push_as_the_dedicated_bbot_does() {
    let dir = scratch("bbot-data");
    let path = bbot_as_data(&dir);
    let files = run(&path, &dir);
    let dedicated = run(&root().join("robots/bbot.toml"), &dir);
    for (what, s) in [("files", &files), ("dedicated", &dedicated)] {
        println!(
            "{what}: peak after the push {:.4} rad, last second {:.5} rad",
            s.balance.peak_after_push, s.balance.tail_peak
        );
    }
    assert!(files.recovered);
    assert_eq!(files.tripped_cycles, 0);
    assert!(files.balance.after_push > 0, "the push came");
    assert!(
        files.balance.tail_peak < 0.001,
        "{}",
        files.balance.tail_peak
    );
    // The gain differs a little: the files' model samples the simulation, the dedicated one adds
    // the back-EMF analytically (crates/sim/tests/robot_files.rs): 0.0829 against 0.0737 rad.
    let ratio = files.balance.peak_after_push / dedicated.balance.peak_after_push;
    assert!((0.8..1.25).contains(&ratio), "{ratio}");
    // Over iceoryx2, the same loop on the same simulation: the same figures.
    let (file, log) = (path.display().to_string(), dir.display().to_string());
    let out = upright(&["run", "--robot", &file, "--transport", "shm", "--log", &log]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    let line = format!(
        "peak after the push  {:.4} rad",
        files.balance.peak_after_push
    );
    assert!(stdout.contains(&line), "expected `{line}` in\n{stdout}");
    std::fs::remove_dir_all(&dir).unwrap();
}
