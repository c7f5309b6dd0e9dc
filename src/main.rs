//! The `upright` command.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// upright: a control runtime for balancing robots.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// The main job (also what `upright` with no subcommand runs): the simulated Bbot with a
    /// wheel deadband its model does not declare; balance and log, identify the wheel actuator
    /// from the log, trace the residual to the deadband, compensate it, run again, and print
    /// the model error and the closed loop before and after (writes the logs and an HTML
    /// report under runs/).
    ///
    /// Example: upright demo
    Demo,
    /// Design an LQR gain from a TOML file, or check a given gain against it.
    ///
    /// The file holds `A`, `B`, `Q`, `R` as arrays of rows and optionally `rate_hz`
    /// (present: exact ZOH at that rate and the DARE; absent: the continuous CARE).
    ///
    /// Example: upright lqr robots/doggo_report.toml --check-gain robots/doggo_report_gain.toml
    ///
    /// Exit status: 0 designed / gain stabilizes; 1 bad input; 3 the checked gain does not stabilize;
    /// 130 stopped by a signal.
    Lqr {
        /// The problem file.
        file: PathBuf,
        /// Print JSON `{"K", "P", "poles", "stable"}` instead of text.
        #[arg(long)]
        json: bool,
        /// A TOML file with key `K`: evaluate that gain instead of designing one.
        #[arg(long, value_name = "K.toml")]
        check_gain: Option<PathBuf>,
    },
    /// Identify a model from measured data: fit the declared model, trace the residual to the
    /// effects it lacks, add them, and report the error before and after.
    ///
    /// Example: upright sysid ../shared/data/emps/emps_estimation.csv --input qm --output vir
    ///          --model idim:gain=35.15 --validate ../shared/data/emps/emps_validation_pulses.csv
    Sysid(upright::sysid_command::SysidArgs),
    /// Run a robot: the loop in one process, or split over two processes over shared memory.
    ///
    /// Runs any robot file that names its `urdf` (robots/README.md): Bbot, Doggo, the cart-pole,
    /// the reaction wheel or a team's own. The default backend is the simulation of its files;
    /// `--backend dynamixel` runs the file's Dynamixel bus (`--port`, default
    /// `backend.port`), `--backend odrive` its ODrive boards from `--port`, given once per board
    /// in board order (default: the config's `backend.odrive.ports`), its MoCap radio from
    /// `--mocap-port` (default: `backend.odrive.mocap_port`) and the body IMU's Dynamixel bus
    /// of a file that gives `backend.imu_id` from `--imu-port` (default: `backend.port`);
    /// `upright emulate --robot FILE` serves a file's buses on terminals and prints their paths
    /// (the boards', then the MoCap radio's and the IMU bus's, those the file reads). `--transport shm` starts
    /// `upright node hardware` and `upright node controller` as two child processes sharing one
    /// session, waits for both and reports each exit; `--transport zenoh` does the same over
    /// Zenoh on a free loopback port (the hardware node also publishes telemetry under
    /// upright/<robot>/<channel>). SIGINT/SIGTERM stop the loop cleanly and finalize the MCAP
    /// log.
    ///
    /// Example: upright run --robot robots/bbot.toml --transport shm --duration 2 --seed 7 --log runs/
    ///
    /// Example: upright run --robot robots/bbot.toml --transport zenoh --duration 2
    ///
    /// Example: upright run --robot robots/doggo.toml --duration 3
    ///
    /// Example: upright run --robot robots/doggo.toml --backend odrive --port /dev/pts/3
    ///          --port /dev/pts/4 --mocap-port /dev/pts/5 --duration 3
    ///
    /// Example: upright run --robot robots/doggo_imu.toml --backend odrive --port /dev/pts/3
    ///          --port /dev/pts/4 --imu-port /dev/pts/5 --duration 3
    ///
    /// Exit status: 0 done; 1 bad config or setup failure; 3 the hardware node's command watchdog
    /// tripped; 4 the controller node lost the hardware node; 5 a live client set the `stop`
    /// parameter; 130 stopped by a signal.
    Run(upright::app::args::RunArgs),
    /// The bring-up report to read before a robot's first run: the model's unstable modes,
    /// whether each is reachable by the actuators (controllability) and seen by the declared
    /// sensors (observability), the LQR's closed-loop poles and gain check, the cycle time the
    /// declared Dynamixel bus allows against the loop rate (from its baud, latency timer and
    /// Return Delay Time, with what to change), and what the LQR asks of each actuator for the
    /// configured tilt and push against its limit; then a verdict.
    ///
    /// Example: upright check --robot robots/bbot.toml
    ///
    /// Exit status: 0 can run; 2 cannot run as configured (each failure on stderr); 1 bad input.
    Check(upright::app::check_command::CheckArgs),
    /// How much the robot as configured survives: for a starting tilt, a push, the centre of
    /// mass shifted forward (floating-base robot files) and the tilt sensor's latency (robot
    /// files), the largest value it recovers from on every seed, by bisection on whole lockstep
    /// runs of the configured controller in the simulation.
    ///
    /// Example: upright robustness --robot robots/cartpole.toml --seeds 3
    ///
    /// Exit status: 0 done; 1 bad input; 130 stopped by a signal.
    Robustness(upright::app::robustness::RobustnessArgs),
    /// One node of a two-process run (started by `upright run --transport shm|zenoh`, or by
    /// hand; over Zenoh the two may be on two hosts).
    ///
    /// Example: upright node hardware --robot robots/bbot.toml --session s1 &
    ///          upright node controller --robot robots/bbot.toml --session s1
    ///
    /// Example: (robot) upright node hardware --robot robots/bbot.toml --session s1
    ///          --transport zenoh --zenoh-listen tcp/192.168.1.20:7447 --zenoh-open-network
    ///          (laptop) upright node controller --robot robots/bbot.toml --session s1
    ///          --transport zenoh --zenoh-connect tcp/192.168.1.20:7447
    Node {
        #[command(subcommand)]
        role: NodeRole,
    },
    /// Bring up a Dynamixel bus: scan IDs and baud rates, read or write named control-table
    /// items, probe each wheel motor's direction.
    Dynamixel {
        #[command(subcommand)]
        tool: upright::app::dynamixel_tools::DynamixelTool,
    },
    /// Bring up ODrive boards: find them, read or write endpoints by name, decode and clear
    /// axis errors, probe an axis's motor and encoder directions.
    Odrive {
        #[command(subcommand)]
        tool: upright::app::odrive_tools::OdriveTool,
    },
    /// Serve an emulated device on a pseudo-terminal (its path is the first line of stdout)
    /// until SIGINT or SIGTERM.
    ///
    /// Example: upright emulate --robot robots/cartpole.toml
    ///          then: upright run --robot robots/cartpole.toml --backend dynamixel --port PTY
    #[command(args_conflicts_with_subcommands = true)]
    Emulate {
        /// A robot that is files only: every bus its file declares, coupled to its simulation
        /// (one terminal per bus, paths one per line).
        #[arg(long, value_name = "FILE")]
        robot: Option<std::path::PathBuf>,
        /// With --robot: servo ID N is mounted the other way round from what the file says (a
        /// positive goal turns its joint negative; what `upright probe` is for); repeatable.
        #[arg(long = "flip-id", value_name = "N")]
        flip_id: Vec<u8>,
        #[command(subcommand)]
        device: Option<EmulateDevice>,
    },
    /// Move each actuator of a robot a small, limited step on its bus, watch every sensor, and
    /// say whether the file's directions agree with the URDF's joint axes, with the fix.
    ///
    /// Example: upright emulate --robot robots/cartpole.toml --flip-id 2
    ///          then: upright probe --robot robots/cartpole.toml --port PTY
    Probe(upright::app::probe_robot::ProbeArgs),
    /// A terminal view of a running robot (its live view, `upright run --live`): rate, period
    /// error, pitch, commands, safety state and the cycles this view missed, redrawn in place;
    /// `--plain` prints a line a second, `--once` one line (for scripts). Ctrl-C ends it.
    ///
    /// Example: upright monitor --live 127.0.0.1:8765 --robot bbot
    ///
    /// Exit status: 0 the run ended or Ctrl-C; 1 cannot connect, another robot, or (--once) the
    /// run ended too soon; 2 a source this build does not have.
    Monitor(upright::monitor::MonitorArgs),
    /// Inspect or export an upright MCAP log.
    Log {
        #[command(subcommand)]
        action: LogAction,
    },
}

#[derive(Subcommand)]
enum EmulateDevice {
    /// Emulated XM430-W210 servos (and, with --physics bbot, Bbot's IMU) on Protocol 2.0.
    ///
    /// Example: upright emulate dynamixel --physics bbot --robot robots/bbot.toml
    ///          then: upright run --robot robots/bbot.toml --backend dynamixel --port PTY
    Dynamixel(upright::app::emulate::EmulateDynamixelArgs),
    /// Emulated ODrive boards on the native protocol (stream framing); with --physics doggo,
    /// Doggo's two boards and its MoCap radio coupled to the simulated Doggo (the boards'
    /// terminals first, then the MoCap stream's, one per line).
    ///
    /// Example: upright emulate odrive --physics doggo --robot robots/doggo.toml --mocap-loss 0.02
    ///
    /// Example: upright emulate odrive --flip-axis 1
    ///          then: upright odrive probe --port PTY --axis 1
    Odrive(upright::app::emulate::EmulateOdriveArgs),
}

// Parsed once per process: the hardware node's larger arguments cost nothing worth boxing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum NodeRole {
    /// The hardware node: owns the backend, runs the safety layer last, logs every cycle, and
    /// trips to the safe state when the controller's commands stop for 3 cycles.
    ///
    /// Example: upright node hardware --robot robots/bbot.toml --session s1 --duration 2 --log runs/
    ///
    /// Exit status: 0 done; 1 error; 3 the command watchdog tripped; 130 stopped by a signal.
    Hardware(upright::app::args::HardwareNodeArgs),
    /// The controller node: the controller designed from the robot config, answering the
    /// hardware node's states; exits non-zero when the hardware node stops or dies.
    ///
    /// Example: upright node controller --robot robots/bbot.toml --session s1
    ///
    /// Exit status: 0 done; 1 error; 4 the hardware node was lost; 130 stopped by a signal.
    Controller(upright::app::args::ControllerNodeArgs),
}

#[derive(Subcommand)]
enum LogAction {
    /// Print a summary: channels, message counts, time span, drops, overruns, safety trips.
    ///
    /// Example: upright log info runs/bbot-20261212-100000.mcap
    Info {
        /// The log file.
        file: PathBuf,
    },
    /// Write one CSV per channel into a directory.
    ///
    /// Example: upright log export runs/bbot.mcap --csv out/
    Export {
        /// The log file.
        file: PathBuf,
        /// Directory for the CSV files.
        #[arg(long, value_name = "DIR")]
        csv: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // iceoryx2 warns on stderr that it runs on its default config; IOX2_LOG_LEVEL still wins.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    match cli.command {
        None | Some(Command::Demo) => demo(),
        Some(Command::Lqr {
            file,
            json,
            check_gain,
        }) => upright::lqr_report::run(&file, json, check_gain.as_deref(), &*stop_on_signal()),
        Some(Command::Log { action }) => log_command(action),
        Some(Command::Monitor(args)) => upright::monitor::monitor_command(&args, &stop_on_signal()),
        Some(Command::Sysid(args)) => upright::sysid_command::run(&args, &stop_on_signal()),
        Some(Command::Dynamixel { tool }) => {
            upright::app::dynamixel_tools::dynamixel_command(&tool)
        }
        Some(Command::Odrive { tool }) => {
            // Only the probe catches signals (to leave its axis safe); the rest stop at once.
            let stop = if tool.drives_a_motor() {
                stop_on_signal()
            } else {
                std::sync::Arc::default()
            };
            upright::app::odrive_tools::odrive_command(&tool, &stop)
        }
        Some(Command::Emulate {
            device: Some(EmulateDevice::Dynamixel(args)),
            ..
        }) => upright::app::emulate::emulate_dynamixel_command(&args, &stop_on_signal()),
        Some(Command::Emulate {
            device: Some(EmulateDevice::Odrive(args)),
            ..
        }) => upright::app::emulate::emulate_odrive_command(&args, &stop_on_signal()),
        Some(Command::Emulate {
            robot: Some(robot),
            flip_id,
            device: None,
        }) => {
            upright::app::emulate_robot::emulate_robot_command(&robot, &flip_id, &stop_on_signal())
        }
        Some(Command::Probe(args)) => upright::app::probe_robot::probe_command(&args),
        Some(Command::Emulate {
            robot: None,
            device: None,
            ..
        }) => {
            eprintln!("upright emulate: --robot FILE, or a device: dynamixel, odrive");
            ExitCode::from(2)
        }
        Some(Command::Check(args)) => upright::app::check_command::check_command(&args),
        Some(Command::Robustness(args)) => {
            upright::app::robustness::robustness_command(&args, &stop_on_signal())
        }
        Some(Command::Run(args)) => upright::app::commands::run_command(&args, &stop_on_signal()),
        Some(Command::Node {
            role: NodeRole::Hardware(args),
        }) => upright::app::commands::hardware_command(&args, &stop_on_signal()),
        Some(Command::Node {
            role: NodeRole::Controller(args),
        }) => upright::app::commands::controller_command(&args, &stop_on_signal()),
    }
}

fn log_command(action: LogAction) -> ExitCode {
    let (LogAction::Info { file } | LogAction::Export { file, .. }) = &action;
    let contents = match upright::log::read_log(file) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("upright log: {e}");
            return ExitCode::from(1);
        }
    };
    match &action {
        LogAction::Info { file } => print!("{}", upright::log::summary::info(file, &contents)),
        LogAction::Export { csv, .. } => match upright::log::summary::export_csv(&contents, csv) {
            Ok(files) => {
                for f in files {
                    println!("{}", f.display());
                }
            }
            Err(e) => {
                eprintln!("upright log export: {}: {e}", csv.display());
                return ExitCode::from(1);
            }
        },
    }
    ExitCode::SUCCESS
}

/// The main job: the simulated Bbot balancing at 1 kHz with a push, logged, summarized.
fn demo() -> ExitCode {
    let stop = stop_on_signal();
    println!(
        "upright demo: simulated Bbot, 10 s at 1 kHz in lockstep, push at 3 s (robots/bbot.toml),\n\
         three runs: no deadband, a hidden wheel deadband, and that deadband identified and compensated\n"
    );
    match upright::closed_loop_demo::run_closed_loop_demo(
        upright::demo::DEMO_TOML,
        &demo_robot_path(),
        std::path::Path::new("runs"),
        &stop,
    ) {
        Ok(demo) => {
            println!("{demo}");
            println!(
                "\nInspect a log: upright log info {}",
                demo.after.log.path.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("upright demo: {e}");
            ExitCode::from(1)
        }
    }
}

/// Where the demo's robot file stands, for its URDF beside it: robots/ of the working folder,
/// or else of the source tree, so that `cargo run --release` works from any folder of it.
fn demo_robot_path() -> std::path::PathBuf {
    let here = std::path::Path::new("robots/bbot.toml");
    if here.with_file_name("bbot.urdf").is_file() {
        return here.to_path_buf();
    }
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(here)
}

/// A flag raised by SIGINT or SIGTERM, so loops stop cleanly and logs are finalized.
fn stop_on_signal() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    // Building a simulation (before any loop) stops on the same flag.
    upright::robot::stop_setup_on(stop.clone());
    let flag = stop.clone();
    if let Err(e) =
        ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::Relaxed))
    {
        eprintln!("warning: cannot catch SIGINT/SIGTERM ({e}); an interrupted run will not finalize its log");
    }
    stop
}
