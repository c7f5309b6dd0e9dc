//! `upright emulate --robot FILE`: every bus a robot file declares, emulated on its own
//! pseudo-terminal and coupled to the robot's simulation, the paths on stdout one per line,
//! served until SIGINT/SIGTERM. Then `upright run --robot FILE --backend dynamixel --port PTY`
//! balances the simulated robot through the protocol.

use super::settings::{LoadedRobot, RunSettings};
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
    if robot.config.backend.odrive.is_some() {
        if !flip.is_empty() {
            return Err("--flip-id: the file's bus is ODrive boards, not Dynamixel servos".into());
        }
        return emulate_odrive_boards(&robot.config, None, stop, &mut std::io::stdout());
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

/// The MoCap radio's delivery as `upright emulate odrive --physics` sets it: latency (s) and
/// fraction of packets lost, in place of the MoCap sensor's `latency_s` and `loss`.
pub type MocapDelivery = (f64, f64);

/// The file's ODrive boards, one terminal each, until `stop` is raised: their paths are the
/// first lines of `out` (one per line, in board order, then the MoCap radio's when a sensor
/// reads it, then the body IMU's bus when one does). `mocap`: the radio's latency and loss
/// instead of the file's. Returns the summary line (control periods simulated, the radio's
/// counters, why the simulation stopped if it did).
#[cfg(unix)]
pub fn emulate_odrive_boards(
    config: &RobotConfig,
    mocap: Option<MocapDelivery>,
    stop: &AtomicBool,
    out: &mut dyn std::io::Write,
) -> Result<String, String> {
    use crate::backend::{FileOdriveBus, FileOdriveEmulator, OdriveSource};
    use std::sync::atomic::Ordering;
    let bus = FileOdriveBus::from_robot(config)?;
    let sim = upright_sim::RobotSim::new(config).map_err(|e| e.to_string())?;
    // Only the radio's emission takes the command line's delivery: the simulation samples the
    // state as the file says, and the radio delays and drops what it sends.
    let mut emulated = config.clone();
    if let Some((latency, loss)) = mocap {
        for (sensor, source) in emulated.sensors.iter_mut().zip(&bus.sensors) {
            if *source == OdriveSource::Mocap {
                sensor.latency_s = Some(latency);
                sensor.loss = Some(loss);
            }
        }
    }
    let emulator = FileOdriveEmulator::start(sim, &bus, &emulated)?;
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
    out.write_all(lines.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| format!("print the terminals' paths: {e}"))?;
    while !stop.load(Ordering::Relaxed) && emulator.is_running() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let radio = emulator.mocap_stats().map_or(String::new(), |m| {
        format!(
            "; MoCap: {} samples taken, {} lost on purpose, {} packets sent",
            m.sampled, m.lost, m.delivered
        )
    });
    let (steps, failure) = emulator.stop()?;
    let failure = failure.map_or(String::new(), |f| format!("; the simulation stopped: {f}"));
    Ok(format!("{steps} control periods simulated{radio}{failure}"))
}

/// Emulated ODrive boards need pseudo-terminals: an error off Unix.
#[cfg(not(unix))]
pub fn emulate_odrive_boards(
    _: &RobotConfig,
    _: Option<MocapDelivery>,
    _: &AtomicBool,
    _: &mut dyn std::io::Write,
) -> Result<String, String> {
    Err("emulated ODrive boards need pseudo-terminals (Unix)".into())
}
