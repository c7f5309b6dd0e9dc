//! `upright emulate dynamixel|odrive`: emulated devices on pseudo-terminals, their paths on the
//! first lines of stdout, served until SIGINT/SIGTERM.
//!
//! `upright emulate dynamixel`: an emulated XM430-W210 bus. Plain (`--ids 1,2`: a register file
//! per servo) or coupled to the simulated Bbot (`--physics bbot --robot robots/bbot.toml`: the
//! wheel servos, leg servos and IMU of the config's bus, served as `upright emulate --robot`
//! serves any robot file's bus, each Sync Write of Goal PWM stepping the simulation built from
//! its files by one control period), so that
//! `upright run --robot robots/bbot.toml --backend dynamixel --port PTY` balances it through
//! the protocol.

use crate::config::RobotConfig;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use upright_drivers::dynamixel::device::EmulatedBus;
use upright_drivers::dynamixel::PtyServer;
use upright_drivers::odrive::{serve_device_until_stopped, EmulatorOptions};

/// What the emulated servos are coupled to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Physics {
    /// The simulation of the robot file `--robot` (any robot's bus; spelt `bbot`, the robot
    /// file it was first written for, which scripts and tests name).
    #[value(name = "bbot")]
    RobotFile,
}

/// What the emulated ODrives are coupled to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OdrivePhysics {
    /// The simulation of the robot file `--robot`: its boards, its MoCap radio and body IMU
    /// when a sensor reads them. Spelled `--physics doggo` on the command line, the name tools
    /// and scripts already use.
    #[value(name = "doggo")]
    RobotFile,
}

/// `upright emulate odrive`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct EmulateOdriveArgs {
    /// Firmware family of a plain board (with --physics, the config's `backend.odrive.firmware`).
    #[arg(long, default_value = "0.5", value_name = "0.4|0.5")]
    pub firmware: String,
    /// Axes of a plain board.
    #[arg(long, default_value_t = 2)]
    pub axes: usize,
    /// Couple the boards to a simulated robot.
    #[arg(long, value_enum)]
    pub physics: Option<OdrivePhysics>,
    /// The robot config of --physics.
    #[arg(long, value_name = "FILE", default_value = "robots/doggo.toml")]
    pub robot: PathBuf,
    /// MoCap (with --physics): latency in seconds (Doggo's Wi-Fi: about 0.05).
    #[arg(long, default_value_t = 0.05, value_name = "S")]
    pub mocap_latency: f64,
    /// MoCap (with --physics): fraction of packets lost (Doggo: 0.01-0.02).
    #[arg(long, default_value_t = 0.02, value_name = "FRACTION")]
    pub mocap_loss: f64,
    /// A plain board: a symbolic link to its terminal (with --physics, the printed paths).
    #[arg(long, value_name = "PATH")]
    pub link: Vec<PathBuf>,
    /// A plain board: axis N's encoder is mounted the other way round, so that a positive
    /// command turns it negative (what `upright odrive probe` is for); repeat for more axes.
    /// Each axis of a plain board drives an unloaded motor that turns in closed loop.
    #[arg(long = "flip-axis", value_name = "N")]
    pub flip_axis: Vec<usize>,
}

/// Runs `upright emulate odrive` until `stop` is raised.
pub fn emulate_odrive_command(args: &EmulateOdriveArgs, stop: &AtomicBool) -> ExitCode {
    let result = match args.physics {
        Some(OdrivePhysics::RobotFile) => emulate_robot_file_boards(args, stop),
        None => emulate_plain_odrive(args, stop),
    };
    match result {
        Ok(summary) => {
            eprintln!("upright emulate odrive: {summary}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("upright emulate odrive: {message}");
            ExitCode::from(1)
        }
    }
}

/// `--physics doggo`: the boards (and MoCap radio) of `--robot`, served as `upright emulate
/// --robot FILE` serves any robot file's, the radio's delivery from the command line.
fn emulate_robot_file_boards(
    args: &EmulateOdriveArgs,
    stop: &AtomicBool,
) -> Result<String, String> {
    if let Some(axis) = args.flip_axis.first() {
        return Err(format!(
            "--flip-axis {axis} is for a plain board; with --physics doggo, give the emulator a \
             config whose encoder_direction differs from the one the host runs with"
        ));
    }
    if !args.link.is_empty() {
        return Err(
            "--link is for a plain board; with --physics, use the terminals' printed paths".into(),
        );
    }
    for (name, v) in [
        ("mocap-latency", args.mocap_latency),
        ("mocap-loss", args.mocap_loss),
    ] {
        if !(v.is_finite() && v >= 0.0) || (name == "mocap-loss" && v > 1.0) {
            return Err(format!("--{name}: {v} is out of range"));
        }
    }
    let config = RobotConfig::from_path(&args.robot).map_err(|e| e.to_string())?;
    let delivery = Some((args.mocap_latency, args.mocap_loss));
    super::emulate_robot::emulate_odrive_boards(&config, delivery, stop, &mut std::io::stdout())
        .map_err(|e| format!("{}: {e}", args.robot.display()))
}

fn emulate_plain_odrive(args: &EmulateOdriveArgs, stop: &AtomicBool) -> Result<String, String> {
    let options = EmulatorOptions {
        firmware: args
            .firmware
            .parse()
            .map_err(|e| format!("--firmware: {e}"))?,
        axes: args.axes,
        link: args.link.first().cloned(),
    };
    if !(1..=upright_drivers::odrive::emulate::MAX_AXES).contains(&options.axes) {
        return Err(format!("--axes: {} is not in 1..=16", options.axes));
    }
    if let Some(axis) = args.flip_axis.iter().find(|&&axis| axis >= options.axes) {
        return Err(format!(
            "--flip-axis {axis}: the board has axes 0 to {}",
            options.axes - 1
        ));
    }
    let mut device = options.device().map_err(|e| e.to_string())?;
    for axis in 0..options.axes {
        device
            .attach_free_rotor(axis, args.flip_axis.contains(&axis))
            .map_err(|e| format!("axis {axis}: {e}"))?;
    }
    let link = options.link.as_deref();
    let stats = serve_device_until_stopped(device, link, stop, &mut std::io::stdout())
        .map_err(|e| e.to_string())?;
    Ok(stats.to_string())
}

/// `upright emulate dynamixel`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct EmulateDynamixelArgs {
    /// Servo IDs of a plain bus, comma-separated (ignored with --physics, which takes the bus
    /// from the robot config).
    #[arg(long, value_delimiter = ',', value_name = "ID,ID,..")]
    pub ids: Vec<u8>,
    /// Couple the bus to a simulated robot.
    #[arg(long, value_enum)]
    pub physics: Option<Physics>,
    /// The robot config of --physics.
    #[arg(long, value_name = "FILE", default_value = "robots/bbot.toml")]
    pub robot: PathBuf,
    /// Also make a symbolic link to the terminal at this path (a stable name to point at).
    #[arg(long, value_name = "PATH")]
    pub link: Option<PathBuf>,
}

/// Runs `upright emulate dynamixel` until `stop` is raised.
pub fn emulate_dynamixel_command(args: &EmulateDynamixelArgs, stop: &AtomicBool) -> ExitCode {
    let result = match args.physics {
        Some(Physics::RobotFile) => emulate_physics(args, stop),
        None => emulate_plain(args, stop),
    };
    match result {
        Ok(summary) => {
            eprintln!("upright emulate dynamixel: {summary}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("upright emulate dynamixel: {message}");
            ExitCode::from(1)
        }
    }
}

fn emulate_physics(args: &EmulateDynamixelArgs, stop: &AtomicBool) -> Result<String, String> {
    let config = RobotConfig::from_path(&args.robot).map_err(|e| e.to_string())?;
    super::emulate_robot::serve_dynamixel_bus(&config, &[], args.link.as_deref(), stop)
        .map_err(|e| format!("{}: {e}", args.robot.display()))
}

fn emulate_plain(args: &EmulateDynamixelArgs, stop: &AtomicBool) -> Result<String, String> {
    if args.ids.is_empty() {
        return Err("--ids ID,ID,.. (servo IDs to serve) or --physics bbot is needed".into());
    }
    if let Some(bad) = args.ids.iter().find(|&&id| id > 252) {
        return Err(format!("--ids: {bad} is not a servo ID (0..=252)"));
    }
    let mut server = PtyServer::open(EmulatedBus::with_ids(&args.ids), args.link.as_deref())
        .map_err(|e| e.to_string())?;
    let mut out = std::io::stdout();
    writeln!(out, "{}", server.path().display())
        .and_then(|()| out.flush())
        .map_err(|e| format!("print the terminal's path: {e}"))?;
    let stats = server.serve(stop).map_err(|e| e.to_string())?;
    Ok(stats.to_string())
}
