//! `upright emulate --robot FILE`: every bus a robot file declares, emulated on its own
//! pseudo-terminal and coupled to the robot's simulation, the paths on stdout one per line,
//! served until SIGINT/SIGTERM. Then `upright run --robot FILE --backend dynamixel --port PTY`
//! balances the simulated robot through the protocol.

use super::settings::{LoadedRobot, RobotKind, RunSettings};
use crate::backend::{file_bus_devices, FileBus, FileBusPhysics};
use crate::config::RobotConfig;
use std::io::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use upright_drivers::dynamixel::PtyServer;

/// Runs `upright emulate --robot FILE` until `stop` is raised.
/// `flip`: servo IDs mounted the other way round from what the file says.
pub fn emulate_robot_command(path: &Path, flip: &[u8], stop: &AtomicBool) -> ExitCode {
    match emulate_robot(path, flip, stop) {
        Ok(summary) => {
            eprintln!("upright emulate: {summary}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("upright emulate: {}: {message}", path.display());
            ExitCode::from(1)
        }
    }
}

fn emulate_robot(path: &Path, flip: &[u8], stop: &AtomicBool) -> Result<String, String> {
    let robot = LoadedRobot::from_path(path, &RunSettings::default()).map_err(|e| e.to_string())?;
    if robot.kind == RobotKind::Doggo {
        return Err(
            "this robot's buses are emulated by `upright emulate odrive --physics doggo`".into(),
        );
    }
    if robot.config.backend.odrive.is_some() {
        if !flip.is_empty() {
            return Err("--flip-id: the file's bus is ODrive boards, not Dynamixel servos".into());
        }
        return emulate_odrive_boards(&robot, stop);
    }
    serve_dynamixel_bus(&robot.config, flip, None, stop)
}

/// Serves the Dynamixel bus `config` declares on a pseudo-terminal (also linked at `link`),
/// coupled to its simulation, until `stop` is raised; its path is the first line of stdout.
/// `flip`: servo IDs mounted the other way round from what the file says. Returns the summary
/// line.
pub(crate) fn serve_dynamixel_bus(
    config: &RobotConfig,
    flip: &[u8],
    link: Option<&Path>,
    stop: &AtomicBool,
) -> Result<String, String> {
    let bus = FileBus::from_robot(config)?;
    let sim = upright_sim::RobotSim::new(config).map_err(|e| e.to_string())?;
    let mut physics = FileBusPhysics::new(sim, &bus, config)?;
    if let Some(id) = physics.flip(flip).first() {
        return Err(format!(
            "--flip-id {id}: no servo with that ID on the file's bus"
        ));
    }
    let mut server = PtyServer::open(file_bus_devices(&bus), link).map_err(|e| e.to_string())?;
    physics.publish(server.bus_mut());
    let mut out = std::io::stdout();
    writeln!(out, "{}", server.path().display())
        .and_then(|()| out.flush())
        .map_err(|e| format!("print the terminal's path: {e}"))?;
    let stats = server
        .serve_with(stop, &mut physics)
        .map_err(|e| e.to_string())?;
    let failure = physics
        .failure()
        .map_or(String::new(), |f| format!("; the simulation stopped: {f}"));
    Ok(format!(
        "{} control periods simulated; {stats}{failure}",
        physics.steps()
    ))
}

/// The file's ODrive boards, one terminal each (paths one per line, in board order, then the
/// MoCap radio's when a sensor reads it, then the body IMU's bus when one does), until `stop`
/// is raised.
#[cfg(unix)]
fn emulate_odrive_boards(robot: &LoadedRobot, stop: &AtomicBool) -> Result<String, String> {
    use crate::backend::{FileOdriveBus, FileOdriveEmulator};
    use std::sync::atomic::Ordering;
    let bus = FileOdriveBus::from_robot(&robot.config)?;
    let sim = upright_sim::RobotSim::new(&robot.config).map_err(|e| e.to_string())?;
    let emulator = FileOdriveEmulator::start(sim, &bus, &robot.config)?;
    let mut lines = String::new();
    for board in 0..bus.ports.len() {
        let path = emulator
            .board_path(board)
            .ok_or("a board has no terminal")?;
        lines.push_str(&format!("{}\n", path.display()));
    }
    if let Some(path) = emulator.mocap_path() {
        lines.push_str(&format!("{}\n", path.display()));
    }
    if let Some(path) = emulator.imu_path() {
        lines.push_str(&format!("{}\n", path.display()));
    }
    let mut out = std::io::stdout();
    out.write_all(lines.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| format!("print the terminals' paths: {e}"))?;
    while !stop.load(Ordering::Relaxed) && emulator.is_running() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let (steps, failure) = emulator.stop()?;
    let failure = failure.map_or(String::new(), |f| format!("; the simulation stopped: {f}"));
    Ok(format!("{steps} control periods simulated{failure}"))
}

#[cfg(not(unix))]
fn emulate_odrive_boards(_: &LoadedRobot, _: &AtomicBool) -> Result<String, String> {
    Err("emulated ODrive boards need pseudo-terminals (Unix)".into())
}
