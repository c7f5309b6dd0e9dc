//! The controller↔hardware round trip over iceoryx2 between two processes, both busy-polling:
//! a state out, the command answering it back, p50/p99/p99.9 in µs; then the lockstep Bbot
//! through iceoryx2 (`upright run --transport shm`) in cycles/s, beside the same run in one
//! process.
//!
//! Run: `cargo bench --bench transport_roundtrip` (from the repository root).

mod support;

use std::process::{Command, ExitCode};
use std::time::{Duration, Instant};
use upright::runner::Percentiles;
use upright::transport::services::Session;
use upright::transport::{CommandMsg, StateMsg};

/// The child process's role is passed in this variable (its value is the session name).
const ECHO_ENV: &str = "UPRIGHT_BENCH_ECHO_SESSION";
const ROUND_TRIPS: u64 = 100_000;
/// Sim seconds of the lockstep Bbot runs (1 kHz).
const BBOT_SECONDS: &str = "10";
/// The target for the lockstep Bbot through iceoryx2.
const TARGET_CYCLES_PER_S: f64 = 10_000.0;

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    if let Ok(session) = std::env::var(ECHO_ENV) {
        return report("echo", echo(&session));
    }
    let rt = round_trip();
    let code = report("round trip", rt);
    if code != ExitCode::SUCCESS {
        return code;
    }
    report("lockstep Bbot", bbot_cycles_per_s())
}

fn report(what: &str, result: Result<(), String>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("transport_roundtrip: {what}: {e}");
            ExitCode::from(1)
        }
    }
}

fn fail(what: &str) -> impl Fn(&dyn std::fmt::Debug) -> String + '_ {
    move |e| format!("{what}: {e:?}")
}

/// The child: answers every state with a command of the same sequence number, busy-polling.
fn echo(session: &str) -> Result<(), String> {
    let s = Session::open(session).map_err(|e| e.to_string())?;
    let state = s
        .state
        .subscriber_builder()
        .create()
        .map_err(|e| fail("state sub")(&e))?;
    let command = s
        .command
        .publisher_builder()
        .create()
        .map_err(|e| fail("cmd pub")(&e))?;
    let mut msg = support::command(0);
    loop {
        let Some(sample) = state.receive().map_err(|e| fail("receive")(&e))? else {
            std::hint::spin_loop();
            continue;
        };
        let (seq, done) = (sample.seq, sample.done);
        drop(sample);
        msg.seq = seq;
        command.send_copy(msg).map_err(|e| fail("send")(&e))?;
        if done != 0 {
            return Ok(());
        }
    }
}

/// The parent: sends states, times each answer.
fn round_trip() -> Result<(), String> {
    let session = format!("bench-{}", std::process::id());
    let s = Session::open(&session).map_err(|e| e.to_string())?;
    let state = s
        .state
        .publisher_builder()
        .create()
        .map_err(|e| fail("state pub")(&e))?;
    let command = s
        .command
        .subscriber_builder()
        .create()
        .map_err(|e| fail("cmd sub")(&e))?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut child = Command::new(exe)
        .env(ECHO_ENV, &session)
        .spawn()
        .map_err(|e| format!("spawn the echo process: {e}"))?;
    let samples = support::time_exchanges(ROUND_TRIPS, |msg| {
        if exchange(&state, &command, msg, msg.seq == 0)? {
            Ok(())
        } else {
            let _ = child.kill();
            Err(format!("no answer to state {}", msg.seq))
        }
    })?;
    let status = child.wait().map_err(|e| e.to_string())?;
    let p = Percentiles::of_ns(&samples);
    println!(
        "round trip state→command over iceoryx2, two processes, busy-polling, {ROUND_TRIPS} samples:\n  {} (echo exit: {status})",
        support::percentiles_line(&p)
    );
    Ok(())
}

/// Publishes `msg` and busy-polls for the answer; the first one waits for the child to connect
/// (resending until it is subscribed).
fn exchange(
    state: &upright::transport::services::Pub<StateMsg>,
    command: &upright::transport::services::Sub<CommandMsg>,
    msg: &StateMsg,
    first: bool,
) -> Result<bool, String> {
    let patience = if first {
        Duration::from_secs(30)
    } else {
        Duration::from_secs(5)
    };
    let until = Instant::now() + patience;
    let mut sent_at = None::<Instant>;
    while Instant::now() < until {
        let resend = first && sent_at.is_none_or(|t| t.elapsed() > Duration::from_millis(50));
        if sent_at.is_none() || resend {
            state.send_copy(*msg).map_err(|e| fail("send")(&e))?;
            sent_at = Some(Instant::now());
        }
        while let Some(sample) = command.receive().map_err(|e| fail("receive")(&e))? {
            if sample.seq == msg.seq {
                return Ok(true);
            }
        }
        std::hint::spin_loop();
    }
    Ok(false)
}

/// `upright run` on the Bbot, lockstep, through iceoryx2 and in one process: cycles per second.
fn bbot_cycles_per_s() -> Result<(), String> {
    let dir = std::env::temp_dir().join(format!("upright-bench-{}", std::process::id()));
    let log = dir.display().to_string();
    let shm = upright_run(&["--transport", "shm", "--log", &log], "hardware node: ")?;
    let inproc = upright_run(&["--transport", "inproc", "--log", &log], "  cycles ")?;
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "lockstep Bbot, {BBOT_SECONDS} s of sim at 1 kHz, logged:\n  through iceoryx2 (two processes) {shm:.0} cycles/s (target ≥ {TARGET_CYCLES_PER_S:.0}: {})\n  in one process                   {inproc:.0} cycles/s",
        if shm >= TARGET_CYCLES_PER_S { "met" } else { "NOT met" }
    );
    Ok(())
}

/// Runs `upright run` with `args` and reads "(N cycles/s" from the line starting with `prefix`.
fn upright_run(args: &[&str], prefix: &str) -> Result<f64, String> {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new(env!("CARGO_BIN_EXE_upright"))
        .current_dir(root)
        .args([
            "run",
            "--robot",
            "robots/bbot.toml",
            "--duration",
            BBOT_SECONDS,
        ])
        .args(args)
        .output()
        .map_err(|e| format!("upright run: {e}"))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(format!(
            "upright run {args:?} failed ({}):\n{stdout}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    stdout
        .lines()
        .find(|l| l.starts_with(prefix))
        .and_then(|l| l.split_once(" cycles/s").map(|(head, _)| head))
        .and_then(|head| head.rsplit('(').next())
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| format!("no cycles/s on a line starting {prefix:?}:\n{stdout}"))
}
