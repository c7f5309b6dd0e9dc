//! upright's Zenoh telemetry received by independent code: the official Zenoh Python API
//! (PyPI `eclipse-zenoh`; tests/transport_zenoh_python/run.sh installs it, scripts/test.sh sets
//! `UPRIGHT_ZENOH_PYTHON`) subscribes to `upright/<robot>/*` from its own peer session while a
//! hardware node runs the cart over Zenoh in lockstep, and must receive every published message
//! under the documented key, with the `application/json` encoding and the values the cart had.
//!
//! Without a Python that imports `zenoh` the test prints why and passes without running, unless
//! `UPRIGHT_REQUIRE_PEERS` is set (as scripts/test.sh does), when it fails.

mod common_cart;
mod common_cli;

use common_cart::lockstep::{layout, node_options};
use common_cart::{cart_controller, cart_limits, Cart};
use common_cli::python_peer::PythonPeer;
use serde_json::Value;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};
use upright::transport::zenoh_link::{
    TelemetryOptions, ZenohController, ZenohEndpoints, ZenohHardware, ZenohHardwareOptions,
};
use upright::transport::{run_controller_node_on, run_hardware_node_on};
use upright_core::Safety;

/// The official Zenoh Python API (tests/transport_zenoh_python/run.sh installs it).
const SUBSCRIBER: PythonPeer = PythonPeer {
    env: "UPRIGHT_ZENOH_PYTHON",
    venv: "target/venv-zenoh",
    imports: "zenoh",
    setup: "tests/transport_zenoh_python/run.sh",
};

/// The Python that can subscribe, or a skip (a failure when peers are required).
fn subscriber_ready(test: &str) -> Option<PathBuf> {
    SUBSCRIBER.ready(test)
}

/// A loopback endpoint on a port that was free a moment ago.
fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    format!("tcp/127.0.0.1:{}", l.local_addr().expect("addr").port())
}

/// The cart's hardware node end of `session`, listening on `endpoint`, publishing every
/// `every`th cycle's telemetry.
fn hardware_link(session: &str, endpoint: &str, every: u64) -> ZenohHardware {
    let options = ZenohHardwareOptions {
        endpoints: ZenohEndpoints {
            listen: vec![endpoint.into()],
            ..ZenohEndpoints::default()
        },
        connect_timeout: Duration::from_secs(30),
        lockstep: true,
        telemetry: Some(TelemetryOptions {
            robot: "cart".into(),
            every,
            wait_for_watchers: false,
        }),
        command_loss: None,
    };
    ZenohHardware::open(session, &options, &layout()).expect("hardware link")
}

/// One message as the Python subscriber printed it.
struct Received {
    key: String,
    encoding: String,
    payload: Value,
}

fn parse_line(line: &str) -> Received {
    let v: Value = serde_json::from_str(line).expect("the subscriber's JSON line");
    let text = v["payload"].as_str().expect("payload text");
    Received {
        key: v["key"].as_str().expect("key").to_string(),
        encoding: v["encoding"].as_str().expect("encoding").to_string(),
        payload: serde_json::from_str(text).expect("the payload is JSON"),
    }
}

/// Two doubles printed by ryu and read back by serde_json agree to its last-digit rounding.
fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 2.0 * f64::EPSILON * want.abs()
}

#[test]
fn a_python_eclipse_zenoh_subscriber_receives_every_telemetry_message() {
    let Some(python) = subscriber_ready("a_python_eclipse_zenoh_subscriber_receives_every_...")
    else {
        return;
    };
    let (cycles, every) = (300u64, 3u64);
    let session = format!("zpy-{}", std::process::id());
    let endpoint = free_endpoint();
    let mut link = hardware_link(&session, &endpoint, every);

    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/transport_zenoh_python/subscribe.py");
    let mut child = Command::new(&python)
        .arg(script)
        .args([endpoint.as_str(), "upright/cart/*"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the Python subscriber");
    let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
    let first = lines.next().expect("a first line").expect("read");
    assert_eq!(first, "ready");
    // Its subscription must have reached this side before the first cycle, or the first
    // messages would go to no one; the bound only ends a hung test.
    let until = Instant::now() + Duration::from_secs(60);
    while !link.telemetry_watched() {
        assert!(
            Instant::now() < until,
            "the Python subscriber never matched"
        );
        std::thread::sleep(Duration::from_millis(5));
    }

    let stop = Arc::new(AtomicBool::new(false));
    let (name, connect) = (session.clone(), endpoint.clone());
    let s = stop.clone();
    let controller = std::thread::spawn(move || {
        let endpoints = ZenohEndpoints {
            connect: vec![connect],
            ..ZenohEndpoints::default()
        };
        let mut link = ZenohController::open(&name, 7, &endpoints)?;
        let mut ctl = cart_controller();
        run_controller_node_on::<_, _, 1, 1>(&mut link, &mut ctl, 7, Duration::from_secs(30), &s)
    });
    let mut cart = Cart::new(1.0);
    let mut safety = Safety::new(cart_limits()).expect("limits");
    let options = node_options(cycles, Duration::from_secs(30));
    let out = run_hardware_node_on(&mut link, &mut cart, &mut safety, &options, &stop, None)
        .expect("hardware node");
    controller.join().expect("join").expect("controller node");
    assert_eq!(out.cycles, cycles);
    let summary = link.finish_telemetry().expect("telemetry was on");
    let published_cycles = cycles.div_ceil(every);
    assert_eq!(summary.dropped, 0);
    assert_eq!(summary.queued, published_cycles);
    // 4 channels per published cycle, /safety once (the cart never trips).
    assert_eq!(summary.published, 4 * published_cycles + 1);

    let mut stdin = child.stdin.take().expect("stdin");
    writeln!(stdin, "{}", summary.published).expect("tell the count");
    drop(stdin);
    let got: Vec<Received> = lines
        .map(|l| parse_line(&l.expect("read")))
        .collect::<Vec<_>>();
    let status = child.wait().expect("wait");
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().expect("stderr"), &mut err).ok();
    drop(link);
    assert!(status.success(), "Python subscriber: {status}: {err}");
    assert_eq!(got.len() as u64, summary.published, "{err}");

    assert!(got.iter().all(|r| r.encoding == "application/json"));
    let on = |channel: &str| -> Vec<&Value> {
        let key = format!("upright/cart/{channel}");
        got.iter()
            .filter(|r| r.key == key)
            .map(|r| &r.payload)
            .collect()
    };
    let published: Vec<usize> = (0..cycles as usize).step_by(every as usize).collect();
    let timing: Vec<u64> = on("timing")
        .iter()
        .map(|v| v["cycle"].as_u64().expect("cycle"))
        .collect();
    assert_eq!(
        timing,
        published.iter().map(|&c| c as u64).collect::<Vec<_>>()
    );
    // The sensor at each published cycle: x before that cycle's write (1.0 at the start).
    let sensors = on("sensors");
    assert_eq!(sensors.len(), published.len());
    for (v, &cycle) in sensors.iter().zip(&published) {
        let x = if cycle == 0 {
            1.0
        } else {
            cart.trajectory[cycle - 1]
        };
        let got = v["x"].as_f64().expect("x");
        assert!(close(got, x), "cycle {cycle}: x {got} vs {x}");
        assert_eq!(v["x_fresh"], Value::Bool(true));
        assert!((v["t"].as_f64().expect("t") - cycle as f64 * 0.01).abs() < 1e-12);
    }
    let command = on("command");
    assert_eq!(command.len(), published.len());
    for (v, &cycle) in command.iter().zip(&published) {
        let (got, want) = (
            v["applied_push"].as_f64().expect("applied"),
            cart.writes[cycle].values[0],
        );
        assert!(close(got, want), "cycle {cycle}: {got} vs {want}");
        assert_eq!(v["enabled"], Value::Bool(true));
    }
    let estimate = on("estimate");
    assert_eq!(estimate.len(), published.len());
    assert!(estimate
        .iter()
        .all(|v| v["x"].as_f64().is_some() && v["v"].as_f64().is_some()));
    let safety = on("safety");
    assert_eq!(safety.len(), 1);
    assert_eq!(safety[0]["tripped"], Value::Bool(false));
    assert_eq!(safety[0]["cycle"].as_u64(), Some(0));
}
