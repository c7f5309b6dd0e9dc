//! The state→command round trip through the nodes' own links, over iceoryx2 shared memory and
//! over Zenoh (TCP on 127.0.0.1), in one run so the figures compare: the hardware end
//! (`ShmHardware`, `ZenohHardware`) in this process sends a state and waits for the command
//! answering it from a controller end (`ShmController`, `ZenohController`) in a child process.
//! Each link waits as the nodes do: iceoryx2 busy-polls, Zenoh blocks on its queue and is woken
//! by its I/O thread. Wire encoding, QoS and queues are the nodes' (real-time settings: a state
//! that finds the link congested is dropped, never waited for).
//!
//! The transports alternate, `UPRIGHT_BENCH_ROUNDS` rounds (default 5) of
//! `UPRIGHT_BENCH_SAMPLES` timed round trips each (default 20,000, after 2,000 untimed), so a
//! change of the machine's load falls on both. Printed: each round's p50 / p99 / p99.9, the
//! median over rounds, the pooled percentiles, and Zenoh's medians over iceoryx2's.
//!
//! Run: `cargo bench --bench link_roundtrip` (from the repository root).

mod support;

use std::process::{Command, ExitCode};
use std::time::{Duration, Instant};
use upright::log::LogLayout;
use upright::runner::Percentiles;
use upright::transport::messages::HELLO;
use upright::transport::shm_link::{ShmController, ShmHardware};
use upright::transport::zenoh_link::{
    ZenohController, ZenohEndpoints, ZenohHardware, ZenohHardwareOptions,
};
use upright::transport::{ControllerLink, HardwareLink};

/// The child's role: `shm SESSION` or `zenoh SESSION ENDPOINT`, space-separated.
const ECHO_ENV: &str = "UPRIGHT_BENCH_LINK_ECHO";
/// How long one answer may take before the run is called hung (not a measurement).
const PATIENCE: Duration = Duration::from_secs(30);

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let result = match std::env::var(ECHO_ENV) {
        Ok(role) => echo(&role),
        Err(_) => bench(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("link_roundtrip: {e}");
            ExitCode::from(1)
        }
    }
}

fn setting(name: &str, default: u64) -> Result<u64, String> {
    match std::env::var(name) {
        Ok(v) => v
            .parse()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("{name}={v}: expected a positive whole number")),
        Err(_) => Ok(default),
    }
}

/// One transport's rounds.
#[derive(Default)]
struct Results {
    rounds: Vec<Percentiles>,
    pooled: Vec<u64>,
}

fn bench() -> Result<(), String> {
    let rounds = setting("UPRIGHT_BENCH_ROUNDS", 5)?;
    let samples = setting("UPRIGHT_BENCH_SAMPLES", 20_000)?;
    println!(
        "load average at the start: {}",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    let (mut shm, mut zenoh) = (Results::default(), Results::default());
    for round in 0..rounds {
        for (name, results) in [("iceoryx2", &mut shm), ("zenoh", &mut zenoh)] {
            let ns = one_round(name, round, samples)?;
            let p = Percentiles::of_ns(&ns);
            println!("round {round} {name:8}: {}", support::percentiles_line(&p));
            results.rounds.push(p);
            results.pooled.extend(ns);
        }
    }
    println!(
        "load average at the end: {}",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    println!(
        "\n| state→command round trip, {rounds} rounds × {samples} | p50 | p99 | p99.9 | max (pooled) |"
    );
    println!("|---|---:|---:|---:|---:|");
    for (name, r) in [
        ("iceoryx2 shared memory (busy-polling)", &shm),
        ("Zenoh, TCP on 127.0.0.1 (blocking)", &zenoh),
    ] {
        let max = Percentiles::of_ns(&r.pooled).max;
        println!(
            "| {name} | {} | {} | {} | {max:.0} µs |",
            spread(&r.rounds, |p| p.p50),
            spread(&r.rounds, |p| p.p99),
            spread(&r.rounds, |p| p.p999),
        );
    }
    let ratio = |f: fn(&Percentiles) -> f64| median(&zenoh.rounds, f) / median(&shm.rounds, f);
    println!(
        "Zenoh / iceoryx2, medians over rounds: p50 {:.1}×, p99 {:.1}×, p99.9 {:.1}×",
        ratio(|p| p.p50),
        ratio(|p| p.p99),
        ratio(|p| p.p999)
    );
    for (name, r) in [("iceoryx2", &shm), ("zenoh", &zenoh)] {
        let p = Percentiles::of_ns(&r.pooled);
        println!(
            "{name} pooled ({} samples): {}",
            r.pooled.len(),
            support::percentiles_line(&p)
        );
    }
    Ok(())
}

fn median(rounds: &[Percentiles], f: fn(&Percentiles) -> f64) -> f64 {
    let mut v: Vec<f64> = rounds.iter().map(f).collect();
    v.sort_by(f64::total_cmp);
    v[(v.len() - 1) / 2]
}

/// "median µs (min–max)" over the rounds.
fn spread(rounds: &[Percentiles], f: fn(&Percentiles) -> f64) -> String {
    let v: Vec<f64> = rounds.iter().map(f).collect();
    let (lo, hi) = v.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    format!("{:.2} µs ({lo:.2}–{hi:.2})", median(rounds, f))
}

/// A loopback endpoint on a port that was free a moment ago.
fn free_endpoint() -> Result<String, String> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
    let port = l.local_addr().map_err(|e| e.to_string())?.port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

/// One round over `transport`: the hardware end here, the echoing controller end in a child.
fn one_round(transport: &str, round: u64, samples: u64) -> Result<Vec<u64>, String> {
    let session = format!("linkbench-{}-{round}", std::process::id());
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let (role, mut link): (String, Box<dyn HardwareLink>) = match transport {
        "iceoryx2" => (
            format!("shm {session}"),
            Box::new(ShmHardware::open(&session).map_err(|e| e.to_string())?),
        ),
        _ => {
            let endpoint = free_endpoint()?;
            let options = ZenohHardwareOptions {
                endpoints: ZenohEndpoints {
                    listen: vec![endpoint.clone()],
                    ..ZenohEndpoints::default()
                },
                connect_timeout: PATIENCE,
                lockstep: false,
                telemetry: None,
                command_loss: None,
            };
            let layout = LogLayout {
                robot: "bench".into(),
                sensors: vec![],
                states: vec![],
                actuators: vec![],
            };
            let link =
                ZenohHardware::open(&session, &options, &layout).map_err(|e| e.to_string())?;
            (format!("zenoh {session} {endpoint}"), Box::new(link))
        }
    };
    let mut child = Command::new(exe)
        .env(ECHO_ENV, role)
        .spawn()
        .map_err(|e| format!("spawn the echo process: {e}"))?;
    let timed = time_round_trips(link.as_mut(), samples);
    let status = child.wait().map_err(|e| e.to_string())?;
    drop(link);
    let timed = timed?;
    if !status.success() {
        return Err(format!("{transport} echo process: {status}"));
    }
    Ok(timed)
}

/// Waits for the controller's hello, then times `WARMUP + samples` state→command exchanges.
fn time_round_trips(link: &mut dyn HardwareLink, samples: u64) -> Result<Vec<u64>, String> {
    match link.next_command(Instant::now() + PATIENCE) {
        Ok(Some(c)) if c.seq == HELLO => {}
        other => return Err(format!("expected the echo's hello, got {other:?}")),
    }
    support::time_exchanges(samples, |msg| {
        link.send_state(msg).map_err(|e| e.to_string())?;
        loop {
            match link.next_command(Instant::now() + PATIENCE) {
                Ok(Some(c)) if c.seq == msg.seq => return Ok(()),
                Ok(Some(_)) => continue,
                Ok(None) => return Err(format!("no answer to state {}", msg.seq)),
                Err(e) => return Err(e.to_string()),
            }
        }
    })
}

/// The child: a controller end that says hello, then answers every state with a command of
/// the same sequence number until the last state.
fn echo(role: &str) -> Result<(), String> {
    let parts: Vec<&str> = role.split(' ').collect();
    let mut link: Box<dyn ControllerLink> = match parts.as_slice() {
        ["shm", session] => Box::new(ShmController::open(session).map_err(|e| e.to_string())?),
        ["zenoh", session, endpoint] => {
            let endpoints = ZenohEndpoints {
                connect: vec![endpoint.to_string()],
                ..ZenohEndpoints::default()
            };
            Box::new(ZenohController::open(session, 1, &endpoints).map_err(|e| e.to_string())?)
        }
        _ => return Err(format!("{ECHO_ENV}={role}: not a role")),
    };
    let mut command = support::command(HELLO);
    // The hello goes until the first state arrives: over iceoryx2 a sample sent before the
    // hardware end's subscriber is connected is not delivered.
    let first = loop {
        link.send_command(&command).map_err(|e| e.to_string())?;
        if let Some(s) = link
            .next_state(Instant::now() + Duration::from_millis(50))
            .map_err(|e| e.to_string())?
        {
            break s;
        }
    };
    let mut state = first;
    loop {
        command.seq = state.seq;
        link.send_command(&command).map_err(|e| e.to_string())?;
        if state.done != 0 {
            return Ok(());
        }
        state = link
            .next_state(Instant::now() + PATIENCE)
            .map_err(|e| e.to_string())?
            .ok_or("no state within the patience")?;
    }
}
