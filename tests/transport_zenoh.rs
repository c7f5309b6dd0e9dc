//! The two-node split over Zenoh on 127.0.0.1 (peer mode, explicit endpoints, no scouting):
//! the same lockstep trajectory as in process and over shared memory, the same watchdog (a
//! silent controller trips it after the same cycles as over iceoryx2), lost commands counted and
//! survived, a second hardware node refused, a vanished hardware node noticed, the telemetry a
//! subscriber receives; and the CLI: the simulated Bbot balancing 10 s with the same figures as
//! over shm, a killed controller tripping the watchdog (exit 3), a killed hardware node ending
//! the controller (exit 4).

mod common_cart;
mod common_cli;

use common_cart::lockstep::{inproc_trajectory, layout, node_options};
use common_cart::{cart_controller, cart_limits, Cart};
use common_cli::running::{kill_the_controller, signal, spawn_piped, wait_for_log_growth};
use common_cli::{only_log, text, upright, Scratch};
use std::path::Path;
use std::process::Output;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use upright::log::{read_log, LogContents};
use upright::transport::zenoh_link::{
    CommandLoss, TelemetryOptions, ZenohController, ZenohEndpoints, ZenohHardware,
    ZenohHardwareOptions,
};
use upright::transport::{
    run_controller_node, run_controller_node_on, run_hardware_node, run_hardware_node_on,
    ControllerNodeError, ControllerNodeOutcome, HardwareNodeOptions, HardwareNodeOutcome,
};
use upright_core::{Safety, TripReason};
use zenoh::Wait;

fn session(name: &str) -> String {
    format!("ztest-{}-{name}", std::process::id())
}

/// A loopback endpoint on a port that was free a moment ago.
fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    format!("tcp/127.0.0.1:{}", l.local_addr().expect("addr").port())
}

fn hw_options(cycles: u64) -> HardwareNodeOptions {
    node_options(cycles, Duration::from_secs(30))
}

/// The hardware node's end of `name`, listening on `endpoint`.
fn hardware_link(
    name: &str,
    endpoint: &str,
    telemetry: Option<u64>,
    loss: Option<CommandLoss>,
) -> ZenohHardware {
    let options = ZenohHardwareOptions {
        endpoints: ZenohEndpoints {
            listen: vec![endpoint.into()],
            ..ZenohEndpoints::default()
        },
        connect_timeout: Duration::from_secs(30),
        lockstep: true,
        telemetry: telemetry.map(|every| TelemetryOptions {
            robot: "cart".into(),
            every,
            wait_for_watchers: false,
        }),
        command_loss: loss,
    };
    ZenohHardware::open(name, &options, &layout()).expect("hardware link")
}

fn connect_to(endpoint: &str) -> ZenohEndpoints {
    ZenohEndpoints {
        connect: vec![endpoint.into()],
        ..ZenohEndpoints::default()
    }
}

/// The cart's controller as controller `id` of `name` over Zenoh, on its own thread; its end of
/// the session closes when the node returns.
fn zenoh_controller(
    name: &str,
    endpoint: &str,
    id: u64,
    silence: Duration,
    stop: Arc<AtomicBool>,
) -> JoinHandle<Result<ControllerNodeOutcome, ControllerNodeError>> {
    let (name, endpoints) = (name.to_string(), connect_to(endpoint));
    std::thread::spawn(move || {
        let mut link = ZenohController::open(&name, id, &endpoints)?;
        let mut ctl = cart_controller();
        run_controller_node_on::<_, _, 1, 1>(&mut link, &mut ctl, id, silence, &stop)
    })
}

/// The cart from 1.0 for `cycles` over Zenoh: the hardware node's outcome and the cart.
fn zenoh_run(
    name: &str,
    cycles: u64,
    loss: Option<CommandLoss>,
) -> (HardwareNodeOutcome, Cart, u64) {
    let endpoint = free_endpoint();
    let mut link = hardware_link(&session(name), &endpoint, None, loss);
    let stop = Arc::new(AtomicBool::new(false));
    let controller = zenoh_controller(
        &session(name),
        &endpoint,
        42,
        Duration::from_secs(30),
        stop.clone(),
    );
    let mut cart = Cart::new(1.0);
    let mut safety = Safety::new(cart_limits()).expect("limits");
    let out = run_hardware_node_on(
        &mut link,
        &mut cart,
        &mut safety,
        &hw_options(cycles),
        &stop,
        None,
    )
    .expect("hardware node");
    let dropped = link.commands_dropped();
    drop(link); // as the node does when it ends
    let ctl = controller.join().expect("join").expect("controller node");
    assert!(ctl.cycles > 0);
    (out, cart, dropped)
}

#[test]
fn zenoh_lockstep_follows_the_inproc_and_shm_trajectory() {
    let inproc = inproc_trajectory(300);

    let (out, cart, _) = zenoh_run("same", 300, None);
    assert_eq!(out.cycles, 300);
    assert_eq!(out.controller_id, 42);
    assert_eq!(out.watchdog_trip_cycle, None);
    assert_eq!(out.ignored_commands, 0);

    // The same split over shared memory, in the same run.
    let name = session("same-shm");
    let stop = Arc::new(AtomicBool::new(false));
    let (n2, s2) = (name.clone(), stop.clone());
    let controller = std::thread::spawn(move || {
        let mut ctl = cart_controller();
        run_controller_node::<_, 1, 1>(&mut ctl, &n2, 42, Duration::from_secs(30), &s2)
    });
    let mut shm_cart = Cart::new(1.0);
    let mut safety = Safety::new(cart_limits()).expect("limits");
    run_hardware_node(
        &mut shm_cart,
        &mut safety,
        &name,
        &hw_options(300),
        &stop,
        None,
    )
    .expect("shm hardware node");
    controller.join().expect("join").expect("shm controller");

    assert_eq!(cart.trajectory.len(), inproc.len());
    assert_eq!(
        cart.trajectory, inproc,
        "zenoh and inproc trajectories differ"
    );
    assert_eq!(
        cart.trajectory, shm_cart.trajectory,
        "zenoh and shm trajectories differ"
    );
    // The trajectory is the regulated one (it could not match an unregulated cart).
    assert!(cart.x[0].abs() < 0.1, "x = {}", cart.x[0]);
}

/// The cycles from the last command to the watchdog's trip when the controller goes silent
/// after 50 cycles: over Zenoh (`zenoh = true`) or iceoryx2.
fn silent_controller_trip(zenoh: bool) -> (u64, u64, Cart) {
    let name = session(if zenoh { "silent-z" } else { "silent-shm" });
    let stop = Arc::new(AtomicBool::new(false));
    let ctl_stop = Arc::new(AtomicBool::new(false));
    let endpoint = free_endpoint();
    let mut link = zenoh.then(|| hardware_link(&name, &endpoint, None, None));
    let controller = if zenoh {
        zenoh_controller(
            &name,
            &endpoint,
            7,
            Duration::from_secs(30),
            ctl_stop.clone(),
        )
    } else {
        let (n2, s2) = (name.clone(), ctl_stop.clone());
        std::thread::spawn(move || {
            let mut ctl = cart_controller();
            run_controller_node::<_, 1, 1>(&mut ctl, &n2, 7, Duration::from_secs(30), &s2)
        })
    };
    let mut cart = Cart::new(0.2);
    cart.on_write = Some(Box::new(move |writes: usize| {
        if writes == 50 {
            ctl_stop.store(true, Ordering::Relaxed); // the controller stops after ~50 cycles
        }
    }));
    let mut safety = Safety::new(cart_limits()).expect("limits");
    let out = match link.as_mut() {
        Some(link) => {
            run_hardware_node_on(link, &mut cart, &mut safety, &hw_options(120), &stop, None)
        }
        None => run_hardware_node(&mut cart, &mut safety, &name, &hw_options(120), &stop, None),
    }
    .expect("hardware node");
    controller.join().expect("join").expect("controller node");
    assert!(matches!(
        safety.tripped(),
        Some(TripReason::CommandTimeout { .. })
    ));
    let last = out.last_command_cycle.expect("commands arrived");
    let trip = out.watchdog_trip_cycle.expect("the watchdog must trip");
    (last, trip, cart)
}

#[test]
fn a_silent_controller_trips_the_watchdog_after_the_same_cycles_as_over_shm() {
    let (z_last, z_trip, cart) = silent_controller_trip(true);
    let (s_last, s_trip, _) = silent_controller_trip(false);
    assert_eq!(
        z_trip - z_last,
        s_trip - s_last,
        "zenoh: last command {z_last}, trip {z_trip}; shm: last {s_last}, trip {s_trip}"
    );
    assert_eq!(z_trip - z_last, 3, "the third missed cycle trips");
    // After the trip every write is the disabled safe command.
    assert!(cart.writes[(z_trip as usize + 1)..]
        .iter()
        .all(|w| !w.enable));
}

#[test]
fn one_command_in_ten_lost_is_counted_and_survived() {
    let (out, cart, dropped) = zenoh_run("loss10", 300, Some(CommandLoss::Every(10)));
    assert_eq!(out.cycles, 300);
    assert_eq!(dropped, 30, "commands 9, 19, ..., 299 are lost");
    assert_eq!(
        out.watchdog_trip_cycle, None,
        "one lost command never trips"
    );
    assert_eq!(out.last_command_cycle, Some(298));
    // A lost cycle repeats the command held from the cycle before, screened again.
    for k in (9..300).step_by(10) {
        assert_eq!(
            cart.writes[k].values,
            cart.writes[k - 1].values,
            "cycle {k} did not hold the last command"
        );
    }
    // From 1.0 (where an unregulated cart stays) to near 0, as without losses.
    assert!(cart.x[0].abs() < 0.1, "still regulated: x = {}", cart.x[0]);
}

#[test]
fn three_commands_lost_in_a_row_trip_the_watchdog_at_the_third() {
    let burst = CommandLoss::Burst { from: 50, count: 3 };
    let (out, cart, dropped) = zenoh_run("burst", 100, Some(burst));
    assert_eq!(dropped, 3);
    assert_eq!(out.watchdog_trip_cycle, Some(52));
    // Latched safe: commands after the trip are not taken.
    assert_eq!(out.last_command_cycle, Some(49));
    assert!(cart.writes[53..].iter().all(|w| !w.enable));
}

#[test]
fn a_second_hardware_node_on_a_session_is_refused() {
    let name = session("twohw");
    let first_endpoint = free_endpoint();
    let _first = hardware_link(&name, &first_endpoint, None, None);
    // The second listens elsewhere but reaches the first: it sees the session's hardware token.
    let options = ZenohHardwareOptions {
        endpoints: ZenohEndpoints {
            listen: vec![free_endpoint()],
            connect: vec![first_endpoint],
            ..ZenohEndpoints::default()
        },
        connect_timeout: Duration::from_secs(30),
        lockstep: true,
        telemetry: None,
        command_loss: None,
    };
    // Its connection is made in the background: ask until it is up (a refusal is final).
    let until = Instant::now() + Duration::from_secs(60);
    let message = loop {
        match ZenohHardware::open(&name, &options, &layout()) {
            Err(e) => break e.to_string(),
            Ok(_) if Instant::now() < until => std::thread::sleep(Duration::from_millis(50)),
            Ok(_) => panic!("a second hardware node was accepted for 60 s"),
        }
    };
    assert!(message.contains("already has a hardware node"), "{message}");
}

#[test]
fn a_controller_notices_at_once_that_its_hardware_node_is_gone() {
    let name = session("hwgone");
    let endpoint = free_endpoint();
    let mut link = hardware_link(&name, &endpoint, None, None);
    let never = Arc::new(AtomicBool::new(false));
    // A silence timeout no test waits out: only the hardware node's absence can end the run.
    let controller = zenoh_controller(&name, &endpoint, 3, Duration::from_secs(3600), never);
    let hw_stop = Arc::new(AtomicBool::new(false));
    let stopper = hw_stop.clone();
    let mut cart = Cart::new(0.1);
    cart.on_write = Some(Box::new(move |writes: usize| {
        if writes == 20 {
            stopper.store(true, Ordering::Relaxed); // stops without a `done` state
        }
    }));
    let mut safety = Safety::new(cart_limits()).expect("limits");
    let out = run_hardware_node_on(
        &mut link,
        &mut cart,
        &mut safety,
        &hw_options(u64::MAX),
        &hw_stop,
        None,
    )
    .expect("hardware node");
    assert!(out.stopped);
    drop(link); // the node's end closes: its token goes
    let lost = controller
        .join()
        .expect("join")
        .expect_err("the controller must notice");
    assert!(
        matches!(lost, ControllerNodeError::HardwareLost { waited, .. } if waited.is_zero()),
        "{lost}"
    );
}

#[test]
fn a_subscriber_receives_the_decimated_telemetry_as_the_log_encodes_it() {
    let name = session("telemetry");
    let endpoint = free_endpoint();
    let mut link = hardware_link(&name, &endpoint, Some(10), None);
    // An independent watcher: its own session, subscribed to every channel of robot `cart`.
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("listen/endpoints", "[]".into()),
        ("scouting/multicast/enabled", "false".into()),
    ] {
        config.insert_json5(key, &value).expect("config");
    }
    let watcher = zenoh::open(config).wait().expect("watcher session");
    let samples = watcher
        .declare_subscriber("upright/cart/*")
        .with(zenoh::handlers::FifoChannel::new(100_000))
        .wait()
        .expect("subscriber");
    let until = Instant::now() + Duration::from_secs(60);
    while !link.telemetry_watched() {
        assert!(Instant::now() < until, "the watcher never matched");
        std::thread::sleep(Duration::from_millis(5));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let controller = zenoh_controller(&name, &endpoint, 11, Duration::from_secs(30), stop.clone());
    let mut cart = Cart::new(1.0);
    let mut safety = Safety::new(cart_limits()).expect("limits");
    let out = run_hardware_node_on(
        &mut link,
        &mut cart,
        &mut safety,
        &hw_options(300),
        &stop,
        None,
    )
    .expect("hardware node");
    controller.join().expect("join").expect("controller");
    assert_eq!(out.cycles, 300);
    let summary = link.finish_telemetry().expect("telemetry was on");
    assert_eq!(summary.dropped, 0);
    assert_eq!(summary.queued, 30, "cycles 0, 10, ..., 290");
    // 4 channels per published cycle, and /safety once (never tripped).
    assert_eq!(summary.published, 30 * 4 + 1);

    let mut got: Vec<(String, serde_json::Value)> = Vec::new();
    let until = Instant::now() + Duration::from_secs(60);
    while got.len() < 121 {
        let sample = samples
            .recv_deadline(until)
            .expect("receive")
            .unwrap_or_else(|| panic!("only {} telemetry messages arrived", got.len()));
        assert_eq!(sample.encoding().to_string(), "application/json");
        let value = serde_json::from_slice(&sample.payload().to_bytes()).expect("JSON");
        got.push((sample.key_expr().to_string(), value));
    }
    let on = |key: &str| -> Vec<&serde_json::Value> {
        got.iter()
            .filter(|(k, _)| k == key)
            .map(|(_, v)| v)
            .collect()
    };
    let timing = on("upright/cart/timing");
    let cycles: Vec<u64> = timing
        .iter()
        .map(|v| v["cycle"].as_u64().expect("cycle"))
        .collect();
    assert_eq!(cycles, (0..300).step_by(10).collect::<Vec<_>>());
    // The sensor the cart reported at each published cycle: x before that cycle's write.
    let sensors = on("upright/cart/sensors");
    assert_eq!(sensors.len(), 30);
    for (i, v) in sensors.iter().enumerate() {
        let cycle = i * 10;
        let x = if cycle == 0 {
            1.0
        } else {
            cart.trajectory[cycle - 1]
        };
        // serde_json's default parser may round the last digit; the text is ryu's, exact.
        let got = v["x"].as_f64().expect("x");
        assert!(
            (got - x).abs() <= 2.0 * f64::EPSILON * x.abs(),
            "cycle {cycle}: {got} vs {x}"
        );
        assert_eq!(v["x_fresh"], serde_json::Value::Bool(true));
        assert!((v["t"].as_f64().expect("t") - cycle as f64 * 0.01).abs() < 1e-12);
    }
    let command = on("upright/cart/command");
    for (i, v) in command.iter().enumerate() {
        let (got, want) = (
            v["applied_push"].as_f64().expect("applied"),
            cart.writes[i * 10].values[0],
        );
        assert!(
            (got - want).abs() <= 2.0 * f64::EPSILON * want.abs(),
            "{got} vs {want}"
        );
    }
    assert_eq!(on("upright/cart/estimate").len(), 30);
    let safety = on("upright/cart/safety");
    assert_eq!(safety.len(), 1);
    assert_eq!(safety[0]["tripped"], serde_json::Value::Bool(false));
}

// ---- The CLI: two processes over Zenoh on the simulated Bbot ----

/// A fresh folder for one test, removed when the test ends.
fn scratch(name: &str) -> Scratch {
    Scratch::new("zenoh", name)
}

/// Every sensor, estimate and applied-command column of a log.
fn trajectory(log: &LogContents) -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    for topic in ["/sensors", "/estimate", "/command"] {
        for field in &log.channels[topic].fields {
            let column = log.channels[topic].column(field).expect("column");
            out.push((format!("{topic}.{field}"), column));
        }
    }
    out
}

fn bbot_run(transport: &str, dir: &Path) -> (Output, LogContents) {
    let out = upright()
        .args([
            "run",
            "--robot",
            "robots/bbot.toml",
            "--transport",
            transport,
        ])
        .args(["--duration", "10", "--seed", "3", "--log"])
        .arg(dir)
        .output()
        .expect("run upright");
    assert!(
        out.status.success(),
        "{transport} run failed: {}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    let log = read_log(&only_log(dir)).expect("readable log");
    (out, log)
}

/// The run's balance figures: the summary's tilt RMS, tilt peak and peak after the push.
fn pitch_lines(out: &Output) -> Vec<String> {
    text(&out.stdout)
        .lines()
        .filter(|l| l.contains("tilt ") || l.contains("peak after the push"))
        .map(str::to_string)
        .collect()
}

#[test]
fn bbot_balances_10_s_over_zenoh_with_the_same_figures_as_over_shm() {
    let (shm_dir, zenoh_dir) = (scratch("bbot-shm"), scratch("bbot-zenoh"));
    let (shm_out, shm) = bbot_run("shm", &shm_dir);
    let (zenoh_out, zenoh) = bbot_run("zenoh", &zenoh_dir);
    let (a, b) = (trajectory(&shm), trajectory(&zenoh));
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x.len(), 10_000, "{name}: {} samples", x.len());
        assert!(x == y, "{name}: shm and zenoh differ");
    }
    let (p_shm, p_zenoh) = (pitch_lines(&shm_out), pitch_lines(&zenoh_out));
    assert_eq!(
        p_shm.len(),
        3,
        "no balance figures: {}",
        text(&shm_out.stdout)
    );
    assert_eq!(p_shm, p_zenoh);
    let stdout = text(&zenoh_out.stdout);
    assert!(stdout.contains("zenoh transport"), "{stdout}");
    assert!(stdout.contains("watchdog: not tripped"), "{stdout}");
    // Telemetry at the default decimation: 1000 of the 10,000 cycles.
    assert!(
        stdout.contains("telemetry: 1000 records queued, 0 dropped"),
        "{stdout}"
    );
}

#[test]
fn killing_the_controller_over_zenoh_trips_the_watchdog_within_three_cycles() {
    let dir = scratch("kill");
    let killed = kill_the_controller("zenoh", &dir);
    let (report, trip, last) = (killed.report(), killed.trip, killed.last);
    assert_eq!(
        killed.status.code(),
        Some(3),
        "the watchdog's exit status:\n{report}"
    );
    assert!(
        report.contains("hardware node exit: exit status: 3"),
        "{report}"
    );
    assert!(
        report.contains("controller node exit: signal: 9"),
        "{report}"
    );
    assert_eq!(trip - last, 3, "last command {last}, trip {trip}");
}

#[test]
fn killing_the_hardware_node_over_zenoh_ends_the_controller_with_exit_4() {
    let dir = scratch("hwkill");
    let dir_arg = dir.display().to_string();
    let name = session("cli-hwkill");
    let endpoint = free_endpoint();
    let hardware = spawn_piped(&[
        "node",
        "hardware",
        "--robot",
        "robots/bbot.toml",
        "--session",
        &name,
        "--duration",
        "600",
        "--log",
        &dir_arg,
        "--transport",
        "zenoh",
        "--zenoh-listen",
        &endpoint,
    ]);
    let controller = spawn_piped(&[
        "node",
        "controller",
        "--robot",
        "robots/bbot.toml",
        "--session",
        &name,
        "--transport",
        "zenoh",
        "--zenoh-connect",
        &endpoint,
        "--silence-timeout",
        "3600",
    ]);
    wait_for_log_growth(&dir, 64 * 1024);
    signal(hardware.id(), "-KILL");
    let hw = hardware.wait_with_output().expect("wait hardware");
    assert!(!hw.status.success());
    let out = controller.wait_with_output().expect("wait controller");
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{stderr}");
    assert!(stderr.contains("lost the hardware node"), "{stderr}");
    assert!(stderr.contains("hardware node gone"), "{stderr}");
}

#[test]
fn listening_on_the_network_needs_the_explicit_flag() {
    let out = upright()
        .args([
            "node",
            "hardware",
            "--robot",
            "robots/bbot.toml",
            "--session",
            "s",
        ])
        .args(["--transport", "zenoh", "--zenoh-listen", "tcp/0.0.0.0:7447"])
        .output()
        .expect("run upright");
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--zenoh-open-network"), "{stderr}");
}
