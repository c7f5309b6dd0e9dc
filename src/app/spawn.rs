//! `upright run --transport shm|zenoh`: the hardware node and the controller node as two child
//! processes of this executable, sharing one session; waits for both and reports each exit.
//! A stop request (SIGINT/SIGTERM to this process) is passed on to both children as SIGTERM.

use super::error::AppError;
use super::settings::{PaceKind, RunSettings};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long the other node may outlive a failed one before it is stopped.
pub const GRACE: Duration = Duration::from_secs(10);
/// How often the children are polled.
const POLL: Duration = Duration::from_millis(10);

/// How the two nodes exited.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShmReport {
    /// The hardware node's exit.
    pub hardware: ExitStatus,
    /// The controller node's exit.
    pub controller: ExitStatus,
}

impl ShmReport {
    /// Both nodes exited with status 0.
    pub fn success(&self) -> bool {
        self.hardware.success() && self.controller.success()
    }
}

/// A session name no other run uses: `run-<pid>-<unix ms>`.
pub fn new_session_name() -> String {
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis());
    format!("run-{}-{stamp}", std::process::id())
}

/// The arguments of `upright node hardware` for this run.
pub fn hardware_args(robot: &Path, session: &str, settings: &RunSettings) -> Vec<String> {
    let mut args = node_args("hardware", robot, session, settings);
    let pace = match settings.pace {
        PaceKind::Lockstep => "lockstep",
        PaceKind::Realtime => "realtime",
    };
    args.extend(["--pace".into(), pace.into()]);
    if let Some(d) = settings.duration_s {
        args.extend(["--duration".into(), d.to_string()]);
    }
    args.extend(["--log".into(), settings.log_dir.display().to_string()]);
    push_realtime(&mut args, settings, true);
    // The hardware node logs every cycle, so it is the one that serves them live.
    if let Some(live) = &settings.live {
        args.extend([
            "--live".into(),
            live.addr.to_string(),
            "--live-wait".into(),
            live.wait_clients.to_string(),
            "--live-backlog".into(),
            live.backlog.to_string(),
        ]);
        if live.read_only {
            args.push("--live-read-only".into());
        }
    }
    args
}

/// The arguments of `upright node controller` for this run.
pub fn controller_args(robot: &Path, session: &str, settings: &RunSettings) -> Vec<String> {
    let mut args = node_args("controller", robot, session, settings);
    push_realtime(&mut args, settings, false);
    args
}

/// Real time is asked for both nodes: a hardware node at SCHED_FIFO next to a controller at
/// normal priority starves the controller on a loaded machine, and the watchdog trips. `--cpu`
/// pins the hardware node (it owns the paced loop); the controller is left to the scheduler,
/// which gives it another core when there is one.
fn push_realtime(args: &mut Vec<String>, settings: &RunSettings, pin: bool) {
    let rt = settings.realtime;
    if rt.priority {
        args.push("--rt".into()); // implies --cpus-awake
    } else if rt.cpus_awake {
        args.push("--cpus-awake".into());
    }
    if let (true, Some(cpu)) = (pin, rt.cpu) {
        args.extend(["--cpu".into(), cpu.to_string()]);
    }
}

fn node_args(role: &str, robot: &Path, session: &str, settings: &RunSettings) -> Vec<String> {
    let mut args = vec![
        "node".into(),
        role.into(),
        "--robot".into(),
        robot.display().to_string(),
        "--session".into(),
        session.into(),
    ];
    if let Some(seed) = settings.seed {
        args.extend(["--seed".into(), seed.to_string()]);
    }
    args
}

/// Starts both nodes with `exe` over shared memory, tells `on_spawn` each role and process id,
/// and waits for both.
pub fn run_shm(
    exe: &Path,
    robot: &Path,
    settings: &RunSettings,
    stop: &AtomicBool,
    on_spawn: impl FnMut(&str, u32),
) -> Result<ShmReport, AppError> {
    run_split(
        exe,
        robot,
        settings,
        &(Vec::new(), Vec::new()),
        stop,
        on_spawn,
    )
}

/// The transport arguments of `upright run --transport zenoh`'s two nodes (hardware,
/// controller): they meet on a free port of the loopback interface; the hardware node also
/// listens where `--zenoh-listen` says, for watchers.
pub fn zenoh_node_args(
    zenoh: &super::args::ZenohArgs,
    telemetry: &super::args::TelemetryArgs,
) -> Result<(Vec<String>, Vec<String>), AppError> {
    if !zenoh.zenoh_connect.is_empty() {
        return Err(AppError::Argument {
            flag: "zenoh-connect",
            message: "upright run connects its two nodes itself; run `upright node controller \
                      --transport zenoh --zenoh-connect ...` to reach a hardware node elsewhere"
                .into(),
        });
    }
    let every = telemetry.every()?;
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map_err(|source| AppError::Process {
            what: "finding a free loopback port for the nodes".into(),
            source,
        })?
        .port();
    let meet = format!("tcp/127.0.0.1:{port}");
    let mut listen = vec![meet.clone()];
    listen.extend(zenoh.zenoh_listen.iter().cloned());
    crate::transport::zenoh_link::ZenohEndpoints {
        listen: listen.clone(),
        connect: Vec::new(),
        open_network: zenoh.zenoh_open_network,
        config_file: None,
    }
    .check()?;
    let mut hw: Vec<String> = vec!["--transport".into(), "zenoh".into()];
    for e in listen {
        hw.extend(["--zenoh-listen".into(), e]);
    }
    if zenoh.zenoh_open_network {
        hw.push("--zenoh-open-network".into());
    }
    hw.extend([
        "--zenoh-telemetry-every".into(),
        every.unwrap_or(0).to_string(),
    ]);
    if telemetry.zenoh_telemetry_wait {
        hw.push("--zenoh-telemetry-wait".into());
    }
    let mut ctl: Vec<String> = vec!["--transport".into(), "zenoh".into()];
    ctl.extend(["--zenoh-connect".into(), meet]);
    if let Some(file) = &zenoh.zenoh_config {
        for args in [&mut hw, &mut ctl] {
            args.extend(["--zenoh-config".into(), file.display().to_string()]);
        }
    }
    Ok((hw, ctl))
}

/// Starts both nodes with `exe`, each with its `extra` arguments (hardware, controller), tells
/// `on_spawn` each role and process id, and waits for both.
pub fn run_split(
    exe: &Path,
    robot: &Path,
    settings: &RunSettings,
    extra: &(Vec<String>, Vec<String>),
    stop: &AtomicBool,
    mut on_spawn: impl FnMut(&str, u32),
) -> Result<ShmReport, AppError> {
    let session = new_session_name();
    let mut hw_args = hardware_args(robot, &session, settings);
    hw_args.extend(extra.0.iter().cloned());
    let mut hardware = spawn(exe, &hw_args, "hardware node")?;
    on_spawn("hardware", hardware.id());
    let mut ctl_args = controller_args(robot, &session, settings);
    ctl_args.extend(extra.1.iter().cloned());
    let mut controller = match spawn(exe, &ctl_args, "controller node") {
        Ok(c) => c,
        Err(e) => {
            terminate(&hardware);
            let _ = hardware.wait();
            return Err(e);
        }
    };
    on_spawn("controller", controller.id());
    wait_both(&mut hardware, &mut controller, stop)
}

fn spawn(exe: &Path, args: &[String], what: &str) -> Result<Child, AppError> {
    Command::new(exe)
        .args(args)
        .spawn()
        .map_err(|source| AppError::Process {
            what: format!("starting the {what} ({})", PathBuf::from(exe).display()),
            source,
        })
}

/// Polls both children; forwards a stop; stops the survivor [`GRACE`] after the other failed.
fn wait_both(
    hardware: &mut Child,
    controller: &mut Child,
    stop: &AtomicBool,
) -> Result<ShmReport, AppError> {
    let (mut hw, mut ctl) = (None::<ExitStatus>, None::<ExitStatus>);
    let mut forwarded = false;
    let mut failed_at = None::<Instant>;
    loop {
        hw = hw.or(poll(hardware, "hardware node")?);
        ctl = ctl.or(poll(controller, "controller node")?);
        if let (Some(hardware), Some(controller)) = (hw, ctl) {
            return Ok(ShmReport {
                hardware,
                controller,
            });
        }
        if failed_at.is_none() && [hw, ctl].iter().flatten().any(|s| !s.success()) {
            failed_at = Some(Instant::now());
        }
        let overdue = failed_at.is_some_and(|t| t.elapsed() > GRACE);
        if (stop.load(Ordering::Relaxed) || overdue) && !forwarded {
            forwarded = true;
            for (child, status) in [(&*hardware, hw), (&*controller, ctl)] {
                if status.is_none() {
                    terminate(child);
                }
            }
        }
        std::thread::sleep(POLL);
    }
}

fn poll(child: &mut Child, what: &str) -> Result<Option<ExitStatus>, AppError> {
    child.try_wait().map_err(|source| AppError::Process {
        what: format!("waiting for the {what}"),
        source,
    })
}

/// Asks a child to stop cleanly (SIGTERM: it finalizes its log) with the system's `kill`.
fn terminate(child: &Child) {
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::args::HardwareNodeArgs;
    use crate::runner::RealtimeOptions;
    use clap::Parser;

    #[derive(Parser)]
    struct Node {
        #[command(flatten)]
        args: HardwareNodeArgs,
    }

    /// What the hardware node makes of the arguments it is spawned with.
    fn node_realtime(realtime: RealtimeOptions) -> RealtimeOptions {
        let settings = RunSettings {
            realtime,
            ..RunSettings::default()
        };
        let args = hardware_args(Path::new("robots/bbot.toml"), "s", &settings);
        assert_eq!(args[..2], ["node", "hardware"]);
        let node = Node::try_parse_from(
            std::iter::once("upright").chain(args[2..].iter().map(String::as_str)),
        )
        .unwrap_or_else(|e| panic!("{args:?}: {e}"));
        node.args
            .common
            .settings()
            .map(|s| s.realtime)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    #[derive(Parser)]
    struct Controller {
        #[command(flatten)]
        args: crate::app::args::ControllerNodeArgs,
    }

    #[test]
    fn the_controller_node_gets_real_time_too_but_no_pinning() {
        let settings = RunSettings {
            realtime: RealtimeOptions {
                priority: true,
                cpu: Some(1),
                cpus_awake: true,
            },
            ..RunSettings::default()
        };
        let args = controller_args(Path::new("robots/bbot.toml"), "s", &settings);
        assert_eq!(args[..2], ["node", "controller"]);
        let node = Controller::try_parse_from(
            std::iter::once("upright").chain(args[2..].iter().map(String::as_str)),
        )
        .unwrap_or_else(|e| panic!("{args:?}: {e}"));
        let got = node.args.realtime.options();
        assert!(got.priority && got.cpus_awake, "{got:?}");
        assert_eq!(got.cpu, None);
    }

    #[test]
    fn the_hardware_node_serves_the_runs_live_view() {
        for live in [
            None,
            Some(crate::live::LiveOptions {
                addr: "0.0.0.0:9000".parse().expect("addr"),
                wait_clients: 2,
                backlog: 64,
                read_only: true,
                solver: false,
            }),
        ] {
            let settings = RunSettings {
                live,
                ..RunSettings::default()
            };
            let args = hardware_args(Path::new("robots/bbot.toml"), "s", &settings);
            let node = Node::try_parse_from(
                std::iter::once("upright").chain(args[2..].iter().map(String::as_str)),
            )
            .unwrap_or_else(|e| panic!("{args:?}: {e}"));
            let got = node.args.common.settings().map(|s| s.live);
            assert_eq!(got.ok(), Some(live));
        }
    }

    #[test]
    fn the_hardware_node_gets_the_runs_real_time_options() {
        for realtime in [
            RealtimeOptions::default(),
            RealtimeOptions {
                priority: true,
                cpu: Some(1),
                cpus_awake: true,
            },
            RealtimeOptions {
                priority: false,
                cpu: None,
                cpus_awake: true,
            },
            RealtimeOptions {
                priority: false,
                cpu: Some(0),
                cpus_awake: false,
            },
        ] {
            assert_eq!(node_realtime(realtime), realtime);
        }
    }
}
