//! `upright lqr` end to end: golden gains, the report's gain rejected, bad files named.

mod common_cli;
mod common_signal;

use common_cli::{root, run, text, Scratch};
use serde_json::Value;
use std::time::Duration;

/// `upright ARGS`: exit code, stdout, stderr.
fn upright(args: &[&str]) -> (i32, String, String) {
    let out = run(args);
    (
        out.status.code().unwrap_or(-1),
        text(&out.stdout),
        text(&out.stderr),
    )
}

fn reference() -> Value {
    let path = root().join("../shared/reference/control-reference.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("golden values missing at {}: {e}", path.display()));
    serde_json::from_str(&text).expect("reference JSON")
}

fn num(v: &Value) -> f64 {
    v.as_f64()
        .or_else(|| v.as_str().and_then(|s| s.parse().ok()))
        .expect("number")
}

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("cli-lqr", name)
}

/// `text` written to `dir/name`; its path.
fn write(dir: &Scratch, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write temp file");
    path.to_string_lossy().into_owned()
}

#[test]
fn json_design_matches_golden_doggo_200hz() {
    let (code, out, err) = upright(&["lqr", "robots/doggo_report.toml", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).expect("JSON on stdout");
    for key in ["K", "P", "poles", "stable"] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["stable"], true);
    let golden = &reference()["b_doggo_dlqr"]["200Hz"]["K_highprec_exact_zoh_matrices"];
    for r in 0..2 {
        for c in 0..6 {
            let (got, want) = (num(&v["K"][r][c]), num(&golden[r][c]));
            assert!(
                (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                "K[{r}][{c}] {got} vs {want}"
            );
        }
    }
    assert_eq!(v["poles"].as_array().map(Vec::len), Some(6));
}

#[test]
fn report_gain_is_rejected_with_exit_3() {
    let (code, out, _) = upright(&[
        "lqr",
        "robots/doggo_report.toml",
        "--check-gain",
        "robots/doggo_report_gain.toml",
        "--json",
    ]);
    assert_eq!(code, 3);
    let v: Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["stable"], false);
    assert_eq!(v["stable_with_opposite_sign"], false);
}

#[test]
fn continuous_design_without_rate() {
    let text = std::fs::read_to_string(root().join("robots/doggo_report.toml")).expect("read");
    let dir = scratch("care");
    let path = write(&dir, "care.toml", &text.replace("rate_hz = 200.0", ""));
    let (code, out, err) = upright(&["lqr", &path, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).expect("JSON");
    let golden = &reference()["a_doggo_care"]["K_highprec_40digit_newton"];
    let (got, want) = (num(&v["K"][1][2]), num(&golden[1][2]));
    assert!((got - want).abs() <= 1e-6 * want.abs(), "{got} vs {want}");
}

#[test]
fn bad_files_name_the_key() {
    let cases = [
        ("missing.toml", "A=[[1]]\nB=[[1]]\nQ=[[1]]\n", "R"),
        (
            "shape.toml",
            "A=[[1,2]]\nB=[[1]]\nQ=[[1]]\nR=[[1]]\n",
            "`A`",
        ),
        (
            "ragged.toml",
            "A=[[1,0],[0]]\nB=[[1],[1]]\nQ=[[1,0],[0,1]]\nR=[[1]]\n",
            "row 2",
        ),
        (
            "string.toml",
            "A=[[1]]\nB=[[1]]\nQ=[[\"x\"]]\nR=[[1]]\n",
            "line 3",
        ),
        (
            "notpsd.toml",
            "A=[[1]]\nB=[[1]]\nQ=[[-1]]\nR=[[1]]\n",
            "Q is not positive semidefinite",
        ),
        (
            "unknown.toml",
            "A=[[1]]\nB=[[1]]\nQ=[[1]]\nR=[[1]]\nS=[[1]]\n",
            "unknown field `S`",
        ),
        (
            "rate.toml",
            "rate_hz=-5\nA=[[1]]\nB=[[1]]\nQ=[[1]]\nR=[[1]]\n",
            "rate_hz",
        ),
    ];
    let dir = scratch("bad");
    for (name, text, needle) in cases {
        let path = write(&dir, name, text);
        let (code, _, err) = upright(&["lqr", &path]);
        assert_eq!(code, 1, "{name}: exit {code}");
        assert!(err.contains(needle), "{name}: `{needle}` not in: {err}");
        assert!(err.contains(name), "{name}: file not named in: {err}");
    }
}

#[test]
fn embedded_lqr_table_in_a_robot_config() {
    let dir = scratch("robot");
    let path = write(
        &dir,
        "robot.toml",
        "name = \"pendulum\"\n[lqr]\nA=[[1]]\nB=[[1]]\nQ=[[1]]\nR=[[1]]\n",
    );
    let (code, out, err) = upright(&["lqr", &path, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).expect("JSON");
    // Continuous scalar a=b=q=r=1: K = 1 + √2.
    assert!((num(&v["K"][0][0]) - (1.0 + 2f64.sqrt())).abs() < 1e-12);
}

/// A TOML matrix of `rows × cols` from `entry(i, j)`.
fn toml_matrix(rows: usize, cols: usize, entry: impl Fn(usize, usize) -> f64) -> String {
    let body: Vec<String> = (0..rows)
        .map(|i| {
            let row: Vec<String> = (0..cols).map(|j| format!("{:?}", entry(i, j))).collect();
            format!("[{}]", row.join(", "))
        })
        .collect();
    format!("[\n{}\n]", body.join(",\n"))
}

/// A continuous problem: `n` states with the pseudo-random `A`, `m` inputs, `Q = I`, `R = I`.
fn random_problem(n: usize, m: usize) -> String {
    let mut seed = 7u64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let a: Vec<f64> = (0..n * n).map(|_| next()).collect();
    let b: Vec<f64> = (0..n * m).map(|_| next()).collect();
    let eye = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    format!(
        "A = {}\nB = {}\nQ = {}\nR = {}\n",
        toml_matrix(n, n, |i, j| a[i * n + j]),
        toml_matrix(n, m, |i, j| b[i * m + j]),
        toml_matrix(n, n, eye),
        toml_matrix(m, m, eye),
    )
}

#[test]
fn a_problem_over_the_size_limit_is_refused_at_once() {
    // 200 states ran for 128 s and ended "after 0 iterations (closed-loop margin inf)".
    let dir = scratch("big");
    let path = write(&dir, "big.toml", &random_problem(200, 2));
    let (code, _, err) = upright(&["lqr", &path]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("big.toml:1: key `A`")
            && err.contains("200 states")
            && err.contains("at most 100"),
        "{err}"
    );
}

#[test]
fn a_care_without_a_starting_gain_says_what_failed() {
    // Four unstable modes 0.01 apart driven by one input: stabilizable, but not in double
    // precision for the starting-gain search.
    let eye = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    let text = format!(
        "A = {}\nB = {}\nQ = {}\nR = [[1.0]]\n",
        toml_matrix(4, 4, |i, j| eye(i, j) * (1.0 + 0.01 * i as f64)),
        toml_matrix(4, 1, |_, _| 1.0),
        toml_matrix(4, 4, eye),
    );
    let dir = scratch("near");
    let path = write(&dir, "near.toml", &text);
    let (code, _, err) = upright(&["lqr", &path]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("near.toml") && err.contains("no stabilizing gain to start"),
        "{err}"
    );
    assert!(
        !err.contains("0 iterations") && !err.contains("inf)"),
        "{err}"
    );
}

#[test]
fn a_signal_stops_a_long_design_at_once() {
    // A 100-state CARE that fails runs for seconds (minutes in a debug build): SIGINT or
    // SIGTERM ends it with exit 130 (it used to kill the process by the signal).
    let dir = scratch("long");
    let path = write(&dir, "long.toml", &random_problem(100, 2));
    for signal in [2, 15] {
        let out = common_signal::interrupt(&["lqr", &path], signal, Duration::from_millis(200));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "signal {signal}: {err}");
        assert!(err.contains("upright lqr: interrupted"), "{err}");
    }
}
