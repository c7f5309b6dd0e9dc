//! `upright sysid` end to end: the real EMPS data against the published IDIM-LS figures, an
//! upright MCAP log with an injected deadband, and bad input (exit status and message).

mod common_cli;
mod common_signal;

use common_cli::{text, upright, Scratch};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;
use upright::log::{CycleRecord, LogHandle, LogLayout};

const EMPS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/emps/");
/// gtau from the kit's constants.json: force per controller volt.
const GTAU: &str = "35.15065188248547";

fn emps(file: &str) -> PathBuf {
    let path = PathBuf::from(format!("{EMPS}{file}"));
    assert!(
        path.exists(),
        "EMPS data absent: expected {} (see shared/data/SOURCES.md)",
        path.display()
    );
    path
}

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("cli-sysid", name)
}

fn sysid(args: &[&std::ffi::OsStr]) -> Output {
    upright()
        .arg("sysid")
        .args(args)
        .output()
        .expect("run the upright binary")
}

fn read_json(path: &Path) -> serde_json::Value {
    let body = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&body).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

#[test]
fn emps_cross_test_matches_the_published_idim_ls() {
    let dir = scratch("emps");
    let (json, html) = (dir.join("emps.json"), dir.join("emps.html"));
    let model = format!("idim:gain={GTAU}");
    let out = sysid(&[
        emps("emps_estimation.csv").as_os_str(),
        "--input".as_ref(),
        "qm".as_ref(),
        "--output".as_ref(),
        "vir".as_ref(),
        "--model".as_ref(),
        model.as_ref(),
        "--validate".as_ref(),
        emps("emps_validation_pulses.csv").as_os_str(),
        "--json".as_ref(),
        json.as_os_str(),
        "--report".as_ref(),
        html.as_os_str(),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", text(&out.stderr));
    assert!(
        stdout.contains("declared")
            && stdout.contains("identified")
            && stdout.contains("coulomb_friction"),
        "{stdout}"
    );

    let v = read_json(&json);
    for key in [
        "samples", "dt", "model", "before", "after", "effects", "residual",
    ] {
        assert!(!v[key].is_null(), "missing key {key}");
    }
    assert_eq!(v["samples"], 24841);
    assert!((number(&v["dt"]) - 1e-3).abs() < 1e-7, "dt {}", v["dt"]);
    for side in ["before", "after"] {
        assert!(
            v[side]["fit_percent"].is_number() && v[side]["rmse"].is_number(),
            "{side}"
        );
        assert!(v["residual"][side].is_object(), "residual.{side}");
    }
    assert!(number(&v["after"]["fit_percent"]) > number(&v["before"]["fit_percent"]));

    let first = &v["effects"][0];
    assert_eq!(first["kind"], "coulomb_friction", "{}", v["effects"]);
    assert!(first["evidence"].is_object());
    // Published Fc = 20.3935 N.
    let level = number(&first["parameters"]["level"]);
    assert!((level - 20.3935).abs() < 0.5, "Coulomb level {level}");

    // Without friction about 17 % (independent reproduction 17.06 %, cross-test 16.97 %);
    // published IDIM-LS with friction 4.0834 % on estimation data, 5.9824 % cross-test.
    // (Bounds for the symmetric model; the asymmetric one must do at least as well.)
    let relerr = |set: &str, when: &str| number(&v["model"]["relative_error_percent"][set][when]);
    assert!((16.0..18.0).contains(&relerr("estimation", "before")));
    assert!((16.0..18.0).contains(&relerr("validation", "before")));
    assert!(
        relerr("estimation", "after") <= 4.2,
        "{}",
        relerr("estimation", "after")
    );
    assert!(
        relerr("validation", "after") <= 6.1,
        "{}",
        relerr("validation", "after")
    );
    // The tracer goes on to asymmetric viscous friction (published: 3.1117 %), so the viscous
    // coefficient splits by the sign of the velocity around the published Fv = 203.5034 N s/m;
    // M (published 95.1089 kg) and Fc (20.3935 N) stay.
    assert_eq!(
        v["effects"][1]["kind"], "asymmetric_friction",
        "{}",
        v["effects"]
    );
    assert!(relerr("estimation", "after") <= 3.2);
    let identified = |name: &str| number(&v["model"]["identified"][name]);
    assert!(
        (identified("M") / 95.1089 - 1.0).abs() < 0.01,
        "M {}",
        identified("M")
    );
    assert!(
        (identified("Fc") / 20.3935 - 1.0).abs() < 0.02,
        "Fc {}",
        identified("Fc")
    );
    let (fv_pos, fv_neg) = (identified("Fv"), identified("Fv_negative"));
    assert!(
        fv_pos < 203.5034 && 203.5034 < fv_neg,
        "Fv+ {fv_pos}, Fv- {fv_neg}"
    );

    let page = std::fs::read_to_string(&html).unwrap_or_default();
    assert!(
        page.starts_with("<!DOCTYPE html>") && page.contains("<svg"),
        "HTML report"
    );
}

#[test]
fn a_missing_column_names_the_file_and_lists_the_columns() {
    let out = sysid(&[
        emps("emps_estimation.csv").as_os_str(),
        "--input".as_ref(),
        "position".as_ref(),
        "--output".as_ref(),
        "vir".as_ref(),
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("emps_estimation.csv"), "{stderr}");
    assert!(
        stderr.contains("no column `position`") && stderr.contains("qm, qg, vir"),
        "{stderr}"
    );
}

#[test]
fn a_nan_row_names_the_file_row_and_column() {
    let dir = scratch("nan");
    let path = dir.join("nan.csv");
    let mut csv = String::from("t,u,y\n");
    for k in 0..200 {
        // The header is line 1, so sample k is on line k + 2: line 52 holds the NaN.
        let u = if k == 50 {
            "NaN".to_string()
        } else {
            ((k * 7) % 5).to_string()
        };
        csv.push_str(&format!("{},{u},{}\n", k as f64 * 0.01, (k % 3) as f64));
    }
    std::fs::write(&path, csv).expect("write the CSV");
    let out = sysid(&[path.as_os_str()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("nan.csv") && stderr.contains("row 52") && stderr.contains("`u`"),
        "{stderr}"
    );
}

#[test]
fn a_missing_file_and_a_bad_model_are_reported() {
    let dir = scratch("absent");
    let missing = dir.join("absent.csv");
    let out = sysid(&[missing.as_os_str()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot read") && stderr.contains("absent.csv"),
        "{stderr}"
    );

    let out = sysid(&[
        missing.as_os_str(),
        "--model".as_ref(),
        "arx:na=two".as_ref(),
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("invalid model spec"), "{stderr}");
}

/// y[k] = 0.8 y[k-1] + dz(u[k-1]; 0.25) + noise, logged as the loop logs it.
fn write_deadband_log(path: &Path) {
    let layout = LogLayout {
        robot: "plant".into(),
        sensors: vec!["speed".into()],
        states: vec!["speed".into()],
        actuators: vec!["left".into()],
    };
    let mut log =
        LogHandle::start(path, layout, "name = \"plant\"\n", "{}").expect("start the log");
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut y, mut u_prev, mut level, mut hold) = (0.0, 0.0, 0.0, 0);
    for k in 0..2000u64 {
        if hold == 0 {
            level = 2.0 * uniform() - 1.0;
            hold = 3 + (uniform() * 25.0) as usize;
        }
        hold -= 1;
        let drive: f64 = if f64::abs(u_prev) <= 0.25 {
            0.0
        } else {
            u_prev - 0.25 * f64::signum(u_prev)
        };
        y = 0.8 * y + drive + 0.02 * (uniform() - 0.5);
        let mut r = CycleRecord {
            cycle: k,
            t_ns: k * 10_000_000,
            enabled: true,
            ..Default::default()
        };
        r.applied[0] = level;
        r.requested[0] = level;
        r.sensors[0] = y;
        r.fresh[0] = true;
        assert!(log.push(r), "queue full at {k}");
        u_prev = level;
    }
    let summary = log.finish().expect("finish the log");
    assert_eq!(summary.dropped, 0);
}

#[test]
fn an_mcap_log_is_read_by_channel_field_and_the_deadband_is_found() {
    let dir = scratch("plant");
    let log = dir.join("plant.mcap");
    write_deadband_log(&log);
    // Named without the .mcap extension too: the magic bytes tell.
    let renamed = dir.join("plant.bin");
    std::fs::copy(&log, &renamed).expect("copy the log");
    for path in [&log, &renamed] {
        let json = dir.join("plant.json");
        let out = sysid(&[
            path.as_os_str(),
            "--input".as_ref(),
            "command.applied_left".as_ref(),
            "--output".as_ref(),
            "sensors.speed".as_ref(),
            "--json".as_ref(),
            json.as_os_str(),
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let v = read_json(&json);
        assert_eq!(v["samples"], 2000);
        assert!((number(&v["dt"]) - 0.01).abs() < 1e-9);
        assert_eq!(v["effects"][0]["kind"], "deadband", "{}", v["effects"]);
        let width = number(&v["effects"][0]["parameters"]["width"]);
        assert!(
            (width - 0.25).abs() < 0.0125,
            "injected 0.25, found {width}"
        );
    }

    let out = sysid(&[
        log.as_os_str(),
        "--input".as_ref(),
        "command.applied_left".as_ref(),
        "--output".as_ref(),
        "sensors.pitch".as_ref(),
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("plant.mcap")
            && stderr.contains("no field `pitch`")
            && stderr.contains("speed"),
        "{stderr}"
    );

    let out = sysid(&[log.as_os_str()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("needs --input and --output") && stderr.contains("command ("),
        "{stderr}"
    );
}

/// `rows` rows of `t,u,y` from a first-order plant sampled every `dt` (`t` column unless
/// `with_time` is false), `t` jumping by `jump` seconds halfway.
fn plant_csv(rows: usize, dt: f64, jump: f64, with_time: bool) -> String {
    let mut s = String::from(if with_time { "t,u,y\n" } else { "u,y\n" });
    let mut y = 0.0;
    let mut u_prev = 0.0;
    for k in 0..rows {
        let u = (((k / 9) * 7919) % 200) as f64 / 100.0 - 1.0;
        y = 0.8 * y + 0.5 * u_prev + 1e-3 * (((k * 37) % 11) as f64 - 5.0);
        u_prev = u;
        let t = k as f64 * dt + if k >= rows / 2 { jump } else { 0.0 };
        if with_time {
            s.push_str(&format!("{t},{u},{y}\n"));
        } else {
            s.push_str(&format!("{u},{y}\n"));
        }
    }
    s
}

fn sysid_on(name: &str, csv: &str, extra: &[&str]) -> (Option<i32>, String, String) {
    let dir = scratch(name);
    let path = dir.join(name);
    std::fs::write(&path, csv).expect("write the CSV");
    let mut args: Vec<&std::ffi::OsStr> = vec![path.as_os_str()];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    let out = sysid(&args);
    (out.status.code(), text(&out.stdout), text(&out.stderr))
}

#[test]
fn a_jump_in_time_is_refused_before_it_is_resampled() {
    // 2000 rows whose t jumps by 1e6 s halfway: a 1e9-point grid, 7.9 GB, then an abort.
    let (code, _, stderr) = sysid_on("jump.csv", &plant_csv(2000, 1e-3, 1e6, true), &[]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("jump.csv") && stderr.contains("jump in the `t` column"),
        "{stderr}"
    );
    assert!(stderr.contains("limit of 1000000"), "{stderr}");
}

#[test]
fn a_tiny_dt_on_uneven_time_is_refused() {
    let mut csv = plant_csv(600, 0.01, 0.0, true);
    csv = csv.replacen("\n0.03,", "\n0.035,", 1);
    let (code, _, stderr) = sysid_on("tiny-dt.csv", &csv, &["--dt", "1e-12"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("tiny-dt.csv") && stderr.contains("dt = 1.000e-12 s"),
        "{stderr}"
    );
}

#[test]
fn a_csv_with_a_byte_order_mark_is_read() {
    // Used to say "invalid sample time NaN s": the first column was read as "\u{feff}t".
    let csv = format!("\u{feff}{}", plant_csv(600, 0.01, 0.0, true));
    let (code, stdout, stderr) = sysid_on("bom.csv", &csv, &[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains("identified"), "{stdout}");
}

#[test]
fn a_csv_without_time_needs_dt_and_says_so() {
    let csv = plant_csv(600, 0.01, 0.0, false);
    let (code, _, stderr) = sysid_on("no-t.csv", &csv, &[]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("no-t.csv")
            && stderr.contains("no `t` column")
            && stderr.contains("--dt")
            && !stderr.contains("NaN"),
        "{stderr}"
    );
    // With --dt the rows are evenly spaced samples, as the help says.
    let (code, stdout, stderr) = sysid_on("no-t-dt.csv", &csv, &["--dt", "0.01"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains("identified"), "{stdout}");
}

#[test]
fn a_csv_without_rows_says_it_is_empty() {
    // Used to say "too few samples" (with t) or "not persistently exciting" (without).
    for (name, csv, extra) in [
        ("empty-t.csv", "t,u,y\n", &[][..]),
        ("empty-dt.csv", "u,y\n", &["--dt", "0.01"][..]),
    ] {
        let (code, _, stderr) = sysid_on(name, csv, extra);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains(name) && stderr.contains("no data rows"),
            "{name}: {stderr}"
        );
    }
}

#[test]
fn a_signal_stops_a_long_identification_at_once() {
    // 300,000 samples take tens of seconds to identify; SIGINT or SIGTERM ends the command
    // (it used to go on for 20 s after SIGINT in Python and die by the signal here).
    let dir = scratch("long");
    let path = dir.join("long.csv");
    std::fs::write(&path, plant_csv(300_000, 1e-3, 0.0, true)).expect("write the CSV");
    let data = path.to_string_lossy().into_owned();
    for signal in [2, 15] {
        let out = common_signal::interrupt(&["sysid", &data], signal, Duration::from_millis(300));
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "signal {signal}: {stderr}");
        assert!(stderr.contains("upright sysid: interrupted"), "{stderr}");
        assert!(out.stdout.is_empty(), "{}", text(&out.stdout));
    }
}

#[test]
fn the_cascaded_tanks_overflow_is_named_output_saturation() {
    // Real data: the level sensor reads exactly 10.0 V while the lower tank overflows.
    let data = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/cascaded_tanks/dataBenchmark.csv"
    ));
    assert!(
        data.exists(),
        "Cascaded Tanks data absent: expected {} (see shared/data/SOURCES.md)",
        data.display()
    );
    let dir = scratch("tanks");
    let json = dir.join("tanks.json");
    let out = sysid(&[
        data.as_os_str(),
        "--dt".as_ref(),
        "4".as_ref(),
        "--input".as_ref(),
        "uEst".as_ref(),
        "--output".as_ref(),
        "yEst".as_ref(),
        "--model".as_ref(),
        "arx:na=2,nb=2,nk=1".as_ref(),
        "--json".as_ref(),
        json.as_os_str(),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", text(&out.stderr));
    assert!(
        stdout.contains("1. output_saturation high = 10"),
        "{stdout}"
    );
    let v = read_json(&json);
    assert_eq!(v["effects"][0]["kind"], "output_saturation");
    assert_eq!(number(&v["effects"][0]["parameters"]["high"]), 10.0);
    assert!(number(&v["after"]["rmse"]) < number(&v["before"]["rmse"]));
    // The report always carries the noise verdict and the unexplained part (null or not).
    assert!(v["noise"]["distribution"].is_string());
    assert!(v.get("unexplained").is_some());
}
