//! `upright run --robot robots/x.toml` for a robot described by its files alone (a `urdf` and
//! its `[[states]]`, robots/README.md): the simulation built from the URDF, the LQR and the
//! Kalman filter designed on its sampled linearization at the loop rate, then the same loop, log
//! and summary as every other run, for the sensor and actuator counts the file declares.

use super::balance_run::run_balancing_tuned;
use super::check_command::check_input;
use super::dynamixel_run::{DEFAULT_BAUD, LOCKSTEP_REPLY_MARGIN, REPLY_MARGIN};
use super::error::AppError;
use super::file_controller::{file_controller, FileController};
use super::robot_size::with_robot_size;
use super::run_log::start_run_log;
use super::settings::PaceKind;
use super::settings::{Backend, LoadedRobot, RunSettings};
use super::summary::InprocSummary;
use crate::backend::{FileBus, FileDynamixel};
use crate::check::check;
use crate::robot::effects_log::records_json;
use crate::robot::setup_stop::robot_sim;
use crate::robot::Design;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use upright_core::Hardware;
use upright_drivers::dynamixel::{Master, SerialTransport};

/// Runs the robot of a robot file in one process with `settings` until done or `stop` is raised.
pub fn run_inproc_file_robot(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    refuse_what_check_fails(robot)?;
    match &settings.backend {
        Backend::Sim => run_simulated_unchecked(robot, settings, stop),
        Backend::Dynamixel { port } => {
            let port = port.clone();
            with_robot_size!(
                robot,
                run_on_dynamixel(robot, settings, port.as_deref(), stop)
            )
        }
        Backend::Odrive {
            ports,
            mocap_port,
            imu_port,
            reply_timeout,
        } => {
            let (ports, timeout) = (ports.clone(), *reply_timeout);
            let sensors = (mocap_port.as_deref(), imu_port.as_deref());
            with_robot_size!(
                robot,
                run_on_odrive(robot, settings, &ports, sensors, timeout, stop)
            )
        }
    }
}

/// A simulated run of the robot without the bring-up check's refusal, for a tool that measures
/// how far the robot recovers (`upright robustness`): there a disturbance its linear design
/// asks too much for is what is being measured, and the simulation says whether it recovers.
pub(crate) fn run_simulated_unchecked(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    with_robot_size!(robot, run_sized(robot, settings, stop))
}

/// A robot file whose bring-up check fails (an unstabilizable or unobservable model, an
/// actuator far too weak for the file's own tilt or push) is refused before it runs, with the
/// check's reasons: such a file describes a robot that cannot balance.
pub(crate) fn refuse_what_check_fails(robot: &LoadedRobot) -> Result<(), AppError> {
    let report = check(&check_input(robot)?);
    if report.can_run() {
        return Ok(());
    }
    let reasons: Vec<String> = report
        .failures()
        .map(|f| format!("{}: {}", f.topic, f.text))
        .collect();
    Err(AppError::Unsupported {
        path: robot.path.clone(),
        message: format!(
            "`upright check` says this robot cannot run as configured: {}",
            reasons.join("; ")
        ),
    })
}

/// The run for a robot of `NY` sensors and `NU` actuators, on its simulation.
fn run_sized<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let mut sim = robot_sim(&robot.config)?;
    let design = file_controller::<NY, NU>(robot, &mut sim)?;
    let effects = records_json(sim.records());
    let backend = "simulated".to_string();
    run_on(robot, settings, &mut sim, design, (backend, &effects), stop)
}

/// The loop over `hardware` with `controller`, its log named after the file's states and
/// recording `effects` (JSON; `[]` on hardware: nothing was injected), and the summary
/// (`backend` says where it ran).
fn run_on<H, const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &RunSettings,
    hardware: &mut H,
    (mut controller, design): (FileController<NY, NU>, Design),
    (backend, effects): (String, &str),
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError>
where
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
{
    let states: Vec<&str> = robot
        .config
        .states
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    let (log, _) = start_run_log(robot, &states, effects, &settings.log_dir)?;
    // The plain LQR (on time or delayed) takes a re-designed gain; the MPC does not.
    let lqr = matches!(
        controller,
        FileController::OnTime(_) | FileController::Delayed(_)
    );
    let designer =
        lqr.then(|| crate::live::lqr_designer(&robot.config, design.ad.clone(), design.bd.clone()));
    let run = run_balancing_tuned(
        robot,
        settings,
        hardware,
        &mut controller,
        log,
        stop,
        designer,
    )?;
    Ok(InprocSummary::new(
        robot,
        settings,
        run,
        design.lqr.stability,
        backend,
    ))
}

/// The run of a robot file on its Dynamixel bus at `port` (`None`: the file's `backend.port`),
/// the controller designed on its simulation's sampled model as on the simulation.
fn run_on_dynamixel<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &RunSettings,
    port: Option<&Path>,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let port = port
        .map(Path::to_path_buf)
        .or_else(|| robot.config.backend.port.as_ref().map(PathBuf::from))
        .ok_or_else(|| AppError::Unsupported {
            path: robot.path.clone(),
            message: "the dynamixel backend needs a serial port: --port PATH or backend.port"
                .into(),
        })?;
    let error = |e: &dyn std::fmt::Display| bus_error(&port, e);
    let bus = FileBus::from_robot(&robot.config).map_err(|m| AppError::Unsupported {
        path: robot.path.clone(),
        message: m,
    })?;
    let design = file_controller::<NY, NU>(robot, &mut robot_sim(&robot.config)?)?;
    let mut hardware = open_file_bus(robot, &port, bus, settings.pace)?;
    let backend = (format!("on the Dynamixel bus at {}", port.display()), "[]");
    let run = run_on(robot, settings, &mut hardware, design, backend, stop);
    // Torque off whatever happened; the run's own error comes first.
    let shutdown = hardware.shutdown();
    let summary = run?;
    shutdown.map_err(|e| error(&e))?;
    Ok(summary)
}

/// Opens `port` at the file's baud (warning about a slow USB latency timer) and sets up `bus`
/// on it, with the reply margin `pace` needs.
pub(crate) fn open_file_bus(
    robot: &LoadedRobot,
    port: &Path,
    bus: FileBus,
    pace: PaceKind,
) -> Result<FileDynamixel<SerialTransport>, AppError> {
    let baud = robot.config.backend.baud.unwrap_or(DEFAULT_BAUD);
    let transport =
        SerialTransport::open(&port.to_string_lossy(), baud).map_err(|e| bus_error(port, &e))?;
    if let Some(warning) = transport.latency_timer().warning() {
        eprintln!("warning: {warning}");
    }
    let link = transport.link(Duration::ZERO);
    let margin = match pace {
        PaceKind::Lockstep => LOCKSTEP_REPLY_MARGIN,
        PaceKind::Realtime => REPLY_MARGIN,
    };
    let master = Master::new(transport, link).with_margin(margin);
    FileDynamixel::connect(master, bus).map_err(|e| bus_error(port, &e))
}

fn bus_error(port: &Path, e: &dyn std::fmt::Display) -> AppError {
    AppError::Backend {
        backend: "dynamixel",
        port: port.to_path_buf(),
        message: e.to_string(),
    }
}

/// The run of a robot file on its ODrive boards at `ports` (empty: the file's
/// `backend.odrive.ports`), its MoCap radio and body IMU at `sensors` (each `None`: the file's
/// port), each reply awaited `timeout`.
fn run_on_odrive<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &RunSettings,
    ports: &[PathBuf],
    sensors: (Option<&Path>, Option<&Path>),
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let unsupported = |message| AppError::Unsupported {
        path: robot.path.clone(),
        message,
    };
    let bus = crate::backend::FileOdriveBus::from_robot(&robot.config).map_err(unsupported)?;
    let ports: Vec<PathBuf> = if ports.is_empty() {
        bus.ports.iter().map(PathBuf::from).collect()
    } else {
        ports.to_vec()
    };
    let first = ports.first().cloned().unwrap_or_default();
    let design = file_controller::<NY, NU>(robot, &mut robot_sim(&robot.config)?)?;
    let mut hardware = open_file_odrive(robot, &ports, sensors, bus, timeout)?;
    let list: Vec<String> = ports.iter().map(|p| p.display().to_string()).collect();
    let backend = (format!("on the ODrive boards at {}", list.join(", ")), "[]");
    let run = run_on(robot, settings, &mut hardware, design, backend, stop);
    // Zero current and idle whatever happened; the run's own error comes first.
    let shutdown = hardware.shutdown();
    let summary = run?;
    shutdown.map_err(|e| odrive_error(&first, &e))?;
    Ok(summary)
}

/// Opens every board's port of `bus` (`ports`, in board order), the MoCap radio's (`mocap`,
/// else `backend.odrive.mocap_port`) and the body IMU's bus (`imu`, else `backend.port`) when a
/// sensor reads them, and sets the boards up, each reply awaited `timeout`.
pub(crate) fn open_file_odrive(
    robot: &LoadedRobot,
    ports: &[PathBuf],
    (mocap, imu): (Option<&Path>, Option<&Path>),
    bus: crate::backend::FileOdriveBus,
    timeout: Duration,
) -> Result<crate::backend::FileOdrive<upright_drivers::odrive::SerialTransport>, AppError> {
    use upright_drivers::odrive::serial_transport::DEFAULT_BAUD_RATE;
    use upright_drivers::odrive::{ClientConfig, Framing, SerialTransport};
    if ports.len() != bus.ports.len() {
        return Err(AppError::Argument {
            flag: "port",
            message: format!(
                "{} given, {} has {} ODrive board{} (backend.odrive.ports): one --port per board, in board order",
                ports.len(),
                robot.path.display(),
                bus.ports.len(),
                if bus.ports.len() == 1 { "" } else { "s" }
            ),
        });
    }
    let transports = ports
        .iter()
        .map(|p| {
            SerialTransport::open(&p.to_string_lossy(), DEFAULT_BAUD_RATE)
                .map_err(|e| odrive_error(p, &e))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let client = ClientConfig {
        response_timeout: timeout,
        ..ClientConfig::new(Framing::Stream)
    };
    let radio = match (bus.reads_mocap(), mocap, &bus.mocap_port) {
        (false, ..) => None,
        (true, Some(path), _) => Some(path.to_path_buf()),
        (true, None, Some(port)) => Some(PathBuf::from(port)),
        (true, None, None) => {
            return Err(AppError::Argument {
                flag: "mocap-port",
                message: format!(
                    "a sensor of {} reads a link's pitch from the MoCap radio: give --mocap-port PATH or backend.odrive.mocap_port",
                    robot.path.display()
                ),
            })
        }
    };
    let radio = radio
        .map(|p| {
            SerialTransport::open(&p.to_string_lossy(), DEFAULT_BAUD_RATE)
                .map_err(|e| odrive_error(&p, &e))
        })
        .transpose()?;
    let imu = bus
        .reads_imu()
        .then(|| open_body_imu(robot, imu, timeout))
        .transpose()?;
    let first = ports.first().cloned().unwrap_or_default();
    crate::backend::FileOdrive::connect_with_sensors(transports, radio, imu, bus, &client)
        .map_err(|e| odrive_error(&first, &e))
}

/// The body IMU of an ODrive robot (`backend.imu_id`) on the Dynamixel bus at `port` (`None`:
/// `backend.port`) at `backend.baud`, each reply awaited `timeout` beyond its wire time.
fn open_body_imu(
    robot: &LoadedRobot,
    port: Option<&Path>,
    timeout: Duration,
) -> Result<Box<dyn crate::backend::odrive_body_imu::BodyImu>, AppError> {
    let b = &robot.config.backend;
    let port = port.or(b.port.as_deref().map(Path::new));
    let (Some(id), Some(path)) = (b.imu_id, port) else {
        return Err(AppError::Argument {
            flag: "imu-port",
            message: format!(
                "a sensor of {} reads the body IMU (backend.imu_id): give its bus's port as --imu-port PATH or backend.port",
                robot.path.display()
            ),
        });
    };
    let transport = SerialTransport::open(&path.to_string_lossy(), b.baud.unwrap_or(DEFAULT_BAUD))
        .map_err(|e| bus_error(path, &e))?;
    let link = transport.link(Duration::ZERO);
    let master = Master::new(transport, link).with_margin(timeout);
    let imu = crate::backend::odrive_body_imu::DynamixelBodyImu::connect(master, id)
        .map_err(|e| bus_error(path, &e))?;
    Ok(Box::new(imu))
}

fn odrive_error(port: &Path, e: &dyn std::fmt::Display) -> AppError {
    AppError::Backend {
        backend: "odrive",
        port: port.to_path_buf(),
        message: e.to_string(),
    }
}
