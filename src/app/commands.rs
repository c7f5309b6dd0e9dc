//! `upright run`, `upright node hardware` and `upright node controller`: arguments in, report
//! and exit status out.

use super::args::{node_transport, ControllerNodeArgs, HardwareNodeArgs, RunArgs, TransportKind};
use super::controller::{run_controller, ControllerSettings};
use super::error::AppError;
use super::hardware::{run_hardware, HardwareSettings};
use super::inproc::run_inproc;
use super::settings::{LoadedRobot, RunSettings};
use super::spawn::{run_split, zenoh_node_args};
use super::summary::run_failure;
use crate::transport::zenoh_link::ZenohEndpoints;
use crate::transport::ControllerNodeError;
use std::io::Write as _;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Exit status of a bad config, argument or setup failure.
pub const EXIT_ERROR: u8 = 1;
/// Exit status of a hardware node whose command watchdog tripped (the controller went silent).
pub const EXIT_WATCHDOG: u8 = 3;
/// Exit status of a controller node whose hardware node stopped or died.
pub const EXIT_HARDWARE_LOST: u8 = 4;
/// Exit status of a run stopped by SIGINT or SIGTERM (its log is finalized).
pub const EXIT_STOPPED: u8 = 130;
/// Exit status of a run a live client stopped with the `stop` parameter (its log is finalized).
pub const EXIT_LIVE_STOP: u8 = 5;

/// `upright run`.
pub fn run_command(args: &RunArgs, stop: &AtomicBool) -> ExitCode {
    let loaded = args
        .common
        .settings()
        .and_then(|s| Ok((LoadedRobot::from_path(&args.common.robot, &s)?, s)));
    let (robot, settings) = match loaded {
        Ok(r) => r,
        Err(e) => return fail("upright run", &e),
    };
    println!("{}", banner(&robot, &settings, args.transport));
    match args.transport {
        TransportKind::Inproc => match run_inproc(&robot, &settings, stop) {
            Ok(summary) => {
                println!("{summary}");
                if let Some(why) = summary.failure() {
                    eprintln!("upright run: {why}");
                    return ExitCode::from(EXIT_ERROR);
                }
                if let Some(code) = live_stop_exit(&summary) {
                    return code;
                }
                exit_stopped_or_ok(summary.stopped)
            }
            Err(e) => fail("upright run", &e),
        },
        t if settings.backend != super::settings::Backend::Sim => fail(
            "upright run",
            &AppError::Unsupported {
                path: robot.path.clone(),
                message: format!(
                    "--transport {t} runs the simulated backend only; run a hardware \
                     backend with --transport inproc"
                ),
            },
        ),
        TransportKind::Shm if args.zenoh.any() => fail(
            "upright run",
            &AppError::Argument {
                flag: "transport",
                message: "the --zenoh-* flags need --transport zenoh".into(),
            },
        ),
        TransportKind::Shm => run_split_command(&robot, &settings, (Vec::new(), Vec::new()), stop),
        TransportKind::Zenoh => match zenoh_node_args(&args.zenoh, &args.telemetry) {
            Ok(extra) => run_split_command(&robot, &settings, extra, stop),
            Err(e) => fail("upright run", &e),
        },
    }
}

/// Runs the two nodes as child processes, each with its extra arguments (hardware, controller).
fn run_split_command(
    robot: &LoadedRobot,
    settings: &RunSettings,
    extra: (Vec<String>, Vec<String>),
    stop: &AtomicBool,
) -> ExitCode {
    let exe = match std::env::current_exe() {
        Ok(exe) => exe,
        Err(source) => {
            let what = "finding this executable".to_string();
            return fail("upright run", &AppError::Process { what, source });
        }
    };
    let on_spawn = |role: &str, pid: u32| {
        println!("{role} node pid {pid}");
        let _ = std::io::stdout().flush();
    };
    match run_split(&exe, &robot.path, settings, &extra, stop, on_spawn) {
        Ok(report) => {
            println!("hardware node exit: {}", report.hardware);
            println!("controller node exit: {}", report.controller);
            if report.success() {
                ExitCode::SUCCESS
            } else {
                let code = [report.hardware.code(), report.controller.code()]
                    .into_iter()
                    .flatten()
                    .find(|&c| c != 0)
                    .and_then(|c| u8::try_from(c).ok())
                    .unwrap_or(EXIT_ERROR);
                if code == EXIT_STOPPED {
                    eprintln!("upright run: stopped by signal");
                } else if code == EXIT_LIVE_STOP {
                    eprintln!("upright run: a live client's stop parameter ended the run");
                } else {
                    eprintln!("upright run: a node failed (see above)");
                }
                ExitCode::from(code)
            }
        }
        Err(e) => fail("upright run", &e),
    }
}

/// `upright node hardware`.
pub fn hardware_command(args: &HardwareNodeArgs, stop: &AtomicBool) -> ExitCode {
    let result = (|| {
        let settings = args.common.settings()?;
        let robot = LoadedRobot::from_path(&args.common.robot, &settings)?;
        let hw = HardwareSettings {
            run: settings.clone(),
            session: args.session.clone(),
            connect_timeout: seconds("connect-timeout", args.connect_timeout)?,
            command_timeout: Duration::from_millis(args.command_timeout_ms),
            linger_after_trip: seconds("linger-after-trip", args.linger_after_trip)?,
            zenoh: match node_transport(args.transport, &args.zenoh)? {
                TransportKind::Zenoh => Some(super::zenoh_nodes::ZenohHardwareSettings {
                    endpoints: args.zenoh.endpoints(ZenohEndpoints::hardware_default()),
                    telemetry_every: args.telemetry.every()?,
                    telemetry_wait: args.telemetry.zenoh_telemetry_wait,
                }),
                _ => None,
            },
        };
        run_hardware(&robot, &hw, stop)
    })();
    match result {
        Ok(summary) => {
            println!("{summary}");
            let o = &summary.outcome;
            if o.watchdog_trip_cycle.is_some() {
                eprintln!("upright node hardware: the controller stopped commanding; the safety layer put the robot in its safe state");
                ExitCode::from(EXIT_WATCHDOG)
            } else if let Some(cycle) = summary.live.as_ref().and_then(|l| l.stop_latched) {
                eprintln!("upright node hardware: a live client's stop parameter ended the run at cycle {cycle}");
                ExitCode::from(EXIT_LIVE_STOP)
            } else if let Some(why) = run_failure(o.cycles, o.tripped_cycles, o.stopped) {
                eprintln!("upright node hardware: {why}");
                ExitCode::from(EXIT_ERROR)
            } else {
                exit_stopped_or_ok(o.stopped)
            }
        }
        Err(e) => fail("upright node hardware", &e),
    }
}

/// `upright node controller`.
pub fn controller_command(args: &ControllerNodeArgs, stop: &AtomicBool) -> ExitCode {
    let settings = RunSettings {
        seed: args.seed,
        ..RunSettings::default()
    };
    let result = (|| {
        let robot = LoadedRobot::from_path(&args.robot, &settings)?;
        let ctl = ControllerSettings {
            realtime: args.realtime.options(),
            session: args.session.clone(),
            connect_timeout: seconds("connect-timeout", args.connect_timeout)?,
            silence_timeout: seconds("silence-timeout", args.silence_timeout)?,
            zenoh: match node_transport(args.transport, &args.zenoh)? {
                TransportKind::Zenoh => {
                    Some(args.zenoh.endpoints(ZenohEndpoints::controller_default()))
                }
                _ => None,
            },
        };
        run_controller(&robot, &ctl, stop)
    })();
    match result {
        Ok((outcome, granted)) => {
            println!(
                "controller node: {} cycles answered, {} stale states skipped",
                outcome.cycles, outcome.skipped
            );
            if granted.any() {
                println!("real time: {granted}");
                for warning in &granted.warnings {
                    println!("warning: {warning}");
                }
            }
            exit_stopped_or_ok(outcome.stopped)
        }
        Err(AppError::ControllerNode(e @ ControllerNodeError::HardwareLost { .. })) => {
            eprintln!("upright node controller: lost the hardware node: {e}; exiting");
            ExitCode::from(EXIT_HARDWARE_LOST)
        }
        Err(e) => fail("upright node controller", &e),
    }
}

fn banner(robot: &LoadedRobot, settings: &RunSettings, transport: TransportKind) -> String {
    format!(
        "upright run: {} on {}, {} transport, {} pace, {} s at {} Hz ({} cycles), seed {}, log under {}",
        robot.config.name,
        settings.backend,
        transport,
        settings.pace,
        robot.config.loop_.duration_s,
        robot.rate_hz(),
        robot.cycles(),
        robot.config.sim.seed,
        settings.log_dir.display()
    )
}

fn seconds(flag: &'static str, s: f64) -> Result<Duration, AppError> {
    Duration::try_from_secs_f64(s).map_err(|e| AppError::Argument {
        flag,
        message: format!("{s}: {e}"),
    })
}

/// [`EXIT_LIVE_STOP`] if a live client's `stop` parameter ended the run.
fn live_stop_exit(summary: &super::InprocSummary) -> Option<ExitCode> {
    let cycle = summary.live.as_ref()?.stop_latched?;
    eprintln!("upright run: a live client's stop parameter ended the run at cycle {cycle}");
    Some(ExitCode::from(EXIT_LIVE_STOP))
}

fn exit_stopped_or_ok(stopped: bool) -> ExitCode {
    if stopped {
        ExitCode::from(EXIT_STOPPED)
    } else {
        ExitCode::SUCCESS
    }
}

fn fail(what: &str, e: &AppError) -> ExitCode {
    eprintln!("{what}: {e}");
    if e.stopped_by_signal() {
        ExitCode::from(EXIT_STOPPED)
    } else {
        ExitCode::from(EXIT_ERROR)
    }
}
