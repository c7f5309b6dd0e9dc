//! `upright emulate --robot FILE`: every bus a robot file declares, emulated on its own
//! pseudo-terminal and coupled to the robot's simulation, the paths on stdout one per line,
//! served until SIGINT/SIGTERM. Then `upright run --robot FILE --backend dynamixel --port PTY`
//! balances the simulated robot through the protocol.

use super::settings::{LoadedRobot, RobotKind, RunSettings};
use crate::backend::{file_bus_devices, FileBus, FileBusPhysics};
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
    if robot.kind != RobotKind::FromFiles {
        return Err(
            "this robot's buses are emulated by `upright emulate dynamixel --physics bbot` or \
             `upright emulate odrive --physics doggo`"
                .into(),
        );
    }
    if robot.config.backend.odrive.is_some() {
        return Err(
            "ODrive boards of a robot file are not emulated yet: only its Dynamixel bus".into(),
        );
    }
    let bus = FileBus::from_robot(&robot.config)?;
    let sim = upright_sim::RobotSim::new(&robot.config).map_err(|e| e.to_string())?;
    let mut physics = FileBusPhysics::new(sim, &bus, &robot.config)?;
    if let Some(id) = physics.flip(flip).first() {
        return Err(format!(
            "--flip-id {id}: no servo with that ID on the file's bus"
        ));
    }
    let mut server = PtyServer::open(file_bus_devices(&bus), None).map_err(|e| e.to_string())?;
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
