//! `upright robustness --robot FILE` (issues #14, #15): each margin it prints is checked against
//! independent runs of `upright run` on the same file with that disturbance alone: a run at the
//! value it says the robot recovers from recovers, a run at the value it says it falls at does
//! not.

mod common_cli;

use common_cli::{root, run, text, Scratch};
use std::path::Path;

/// `upright ARGS`: exit code, stdout followed by stderr.
fn upright(args: &[&str]) -> (Option<i32>, String) {
    let out = run(args);
    (out.status.code(), text(&out.stdout) + &text(&out.stderr))
}

/// The `(recovers, falls at)` values of the table's row `name`.
fn row(table: &str, name: &str) -> (f64, Option<f64>) {
    let line = table
        .lines()
        .find(|l| l.trim_start().starts_with(name))
        .unwrap_or_else(|| panic!("no `{name}` row in\n{table}"));
    let numbers: Vec<f64> = line[name.len() + 2..]
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|w| w.parse().ok())
        .collect();
    (numbers[0], numbers.get(1).copied())
}

/// `upright run` of `file` with `[sim]` replaced by `sim`, in a scratch folder beside its URDF,
/// for 7 s as robustness runs it (a push at 3 s, 4 s to settle); whether it says it recovered.
fn recovers(dir: &Path, file: &str, sim: &str) -> bool {
    let text = std::fs::read_to_string(root().join(file)).unwrap();
    let at = text.find("[sim]").expect("a [sim] table");
    let edited = format!("{}[sim]\n{sim}\n", &text[..at]);
    let urdf = file.replace(".toml", ".urdf");
    std::fs::copy(
        root().join(&urdf),
        dir.join(Path::new(&urdf).file_name().unwrap()),
    )
    .unwrap();
    let path = dir.join("robot.toml");
    std::fs::write(&path, edited).unwrap();
    let log = dir.join("logs").display().to_string();
    let (_, out) = upright(&[
        "run",
        "--robot",
        &path.display().to_string(),
        "--duration",
        "7",
        "--log",
        &log,
    ]);
    out.contains("recovered            yes")
}

#[test]
fn the_cartpoles_margins_hold_in_independent_runs() {
    let (code, table) = upright(&["robustness", "--robot", "robots/cartpole.toml"]);
    println!("{table}");
    assert_eq!(code, Some(0), "{table}");
    let dir = Scratch::new("robustness-test", "cartpole");
    let (tilt, tilt_fails) = row(&table, "initial tilt");
    let tilt_fails = tilt_fails.expect("the cart-pole falls from some tilt");
    assert!(tilt > 0.05 && tilt < tilt_fails, "{tilt} {tilt_fails}");
    assert!(recovers(
        &dir,
        "robots/cartpole.toml",
        &format!("seed = 1\ninitial_pitch = {tilt}")
    ));
    assert!(!recovers(
        &dir,
        "robots/cartpole.toml",
        &format!("seed = 1\ninitial_pitch = {tilt_fails}")
    ));
    let (push, push_fails) = row(&table, "push");
    let push_fails = push_fails.expect("the cart-pole falls at some push");
    // It is configured to survive its own push (0.05 N·s).
    assert!(push >= 0.05 && push < push_fails, "{push} {push_fails}");
    let pushed = |p: f64| format!("seed = 1\npush_at_s = 3.0\npush_impulse = {p}");
    assert!(recovers(&dir, "robots/cartpole.toml", &pushed(push)));
    assert!(!recovers(&dir, "robots/cartpole.toml", &pushed(push_fails)));
    // A fixed base has no centre of mass to shift; a robot file's sensor can be late.
    assert!(table.contains("CoM forward          n/a"), "{table}");
    let (latency, _) = row(&table, "tilt sensor latency");
    assert!(latency > 0.0, "{table}");
}

#[test]
fn a_file_that_does_not_load_is_an_error_naming_it() {
    let (code, out) = upright(&["robustness", "--robot", "robots/nothing.toml"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("robots/nothing.toml"), "{out}");
}
