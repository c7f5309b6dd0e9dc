//! `upright probe --robot FILE --port PTY`: bring-up of any robot file's directions. Each
//! actuator in turn gets a small step (a fraction of its limit, for a fraction of a second) on
//! its bus, every sensor is watched, and each sensor's move is compared with what the file's
//! own model predicts for that step (its sampled linearization, with the file's directions):
//! the same sign means the file's direction and the URDF's joint axis agree for that path.
//!
//! A servo's reading of its own joint always agrees, whatever its mounting: the file's
//! direction flips both the command and the reading. A disagreement shows on the other
//! sensors (an encoder on another joint, an IMU): either that sensor's direction or the
//! actuator's is wrong, and only a look at the robot tells which (did the joint move the
//! URDF axis's positive way?), so both fixes are given, the sensor's first.

use super::error::AppError;
use super::file_robot_run::open_file_bus;
use super::robot_size::with_robot_size;
use super::settings::{LoadedRobot, PaceKind, RobotKind, RunSettings};
use crate::backend::{FileBus, FileDynamixel};
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::dynamixel::SerialTransport;

/// Exit status when a direction disagrees.
pub const EXIT_DISAGREES: u8 = 3;

/// `upright probe`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct ProbeArgs {
    /// The robot file (a robot that is files only, on a Dynamixel bus).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// The bus's serial port; absent: the file's `backend.port`.
    #[arg(long, value_name = "PATH")]
    pub port: Option<PathBuf>,
    /// Each step, as a fraction of the actuator's limit (0, 0.2].
    #[arg(long, default_value_t = 0.02)]
    pub fraction: f64,
    /// How long each step lasts (s), (0, 1].
    #[arg(long, default_value_t = 0.1)]
    pub seconds: f64,
}

/// What one sensor did during one actuator's step.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorVerdict {
    /// The actuator stepped.
    pub actuator: String,
    /// The sensor watched.
    pub sensor: String,
    /// Its move beyond the model's free response (sensor units).
    pub measured: f64,
    /// The move the model predicts for the step.
    pub predicted: f64,
    /// `Some(true)`: same sign; `Some(false)`: opposite; `None`: too small to tell.
    pub agrees: Option<bool>,
    /// What to change when it disagrees.
    pub fix: String,
}

/// Runs `upright probe`: 0 every direction agrees, 3 one disagrees, 1 bad input.
pub fn probe_command(args: &ProbeArgs) -> ExitCode {
    match probe(args) {
        Ok(verdicts) => {
            for v in &verdicts {
                println!("{}", line(v));
            }
            if verdicts.iter().any(|v| v.agrees == Some(false)) {
                let mut fixes: Vec<&str> = Vec::new();
                for v in verdicts.iter().filter(|v| v.agrees == Some(false)) {
                    if !fixes.contains(&v.fix.as_str()) {
                        fixes.push(&v.fix);
                    }
                }
                println!("verdict: directions DISAGREE; fix: {}", fixes.join("; "));
                ExitCode::from(EXIT_DISAGREES)
            } else {
                println!("verdict: every direction agrees with the model");
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("upright probe: {e}");
            ExitCode::from(1)
        }
    }
}

fn line(v: &SensorVerdict) -> String {
    let verdict = match v.agrees {
        Some(true) => "agrees".to_string(),
        Some(false) => format!("DISAGREES: {}", v.fix),
        None => "moved too little to tell".to_string(),
    };
    format!(
        "{} step: {} moved {:+.5}, the model says {:+.5}: {verdict}",
        v.actuator, v.sensor, v.measured, v.predicted
    )
}

fn probe(args: &ProbeArgs) -> Result<Vec<SensorVerdict>, AppError> {
    let bad = |flag, message: String| AppError::Argument { flag, message };
    if !(args.fraction > 0.0 && args.fraction <= 0.2) {
        return Err(bad(
            "fraction",
            format!("{}: expected a number in (0, 0.2]", args.fraction),
        ));
    }
    if !(args.seconds > 0.0 && args.seconds <= 1.0) {
        return Err(bad(
            "seconds",
            format!("{}: expected seconds in (0, 1]", args.seconds),
        ));
    }
    let robot = LoadedRobot::from_path(&args.robot, &RunSettings::default())?;
    if robot.kind != RobotKind::FromFiles {
        return Err(AppError::Unsupported {
            path: robot.path.clone(),
            message: "upright probe takes a robot that is files only; Bbot's servos have \
                      `upright dynamixel probe`, Doggo's axes `upright odrive probe`"
                .into(),
        });
    }
    with_robot_size!(&robot, probe_sized(&robot, args))
}

fn probe_sized<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    args: &ProbeArgs,
) -> Result<Vec<SensorVerdict>, AppError> {
    let config = &robot.config;
    let bus = FileBus::from_robot(config).map_err(|message| AppError::Unsupported {
        path: robot.path.clone(),
        message,
    })?;
    let port = args
        .port
        .clone()
        .or_else(|| config.backend.port.as_ref().map(PathBuf::from))
        .ok_or_else(|| AppError::Argument {
            flag: "port",
            message: "the bus's serial port: --port PATH or backend.port".into(),
        })?;
    let model = upright_sim::RobotSim::new(config)?.linearize();
    let mut hardware = open_file_bus(robot, &port, bus.clone(), PaceKind::Lockstep)?;
    let steps = ((args.seconds * robot.rate_hz()).round() as usize).max(1);
    let mut verdicts = Vec::new();
    for i in 0..config.actuators.len() {
        let result = step_one::<NY, NU>(
            robot,
            &bus,
            &model.ad,
            &model.bd,
            &mut hardware,
            i,
            args.fraction,
            steps,
        );
        verdicts.extend(result.map_err(|e| bus_failure(&port, &e))?);
    }
    hardware.shutdown().map_err(|e| bus_failure(&port, &e))?;
    Ok(verdicts)
}

fn bus_failure(port: &Path, e: &dyn std::fmt::Display) -> AppError {
    AppError::Backend {
        backend: "dynamixel",
        port: port.to_path_buf(),
        message: e.to_string(),
    }
}

/// Steps actuator `i` by `fraction` of its limit for `steps` cycles and judges every sensor.
#[allow(clippy::too_many_arguments)]
fn step_one<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    bus: &FileBus,
    ad: &DMatrix<f64>,
    bd: &DMatrix<f64>,
    hardware: &mut FileDynamixel<SerialTransport>,
    i: usize,
    fraction: f64,
    steps: usize,
) -> Result<Vec<SensorVerdict>, crate::backend::FileBusError> {
    let config = &robot.config;
    let a = &config.actuators[i];
    let mut frame = SensorFrame::<NY>::default();
    Hardware::<NY, NU>::read(hardware, &mut frame)?;
    let start = frame.values;
    let mut command = CommandFrame::<NU>::SAFE;
    command.enable = true;
    command.values[i] = fraction * a.limit;
    for _ in 0..steps {
        Hardware::<NY, NU>::write(hardware, &command)?;
        Hardware::<NY, NU>::read(hardware, &mut frame)?;
    }
    Hardware::<NY, NU>::write(hardware, &CommandFrame::<NU>::SAFE)?;
    // The model's view: the state from the sensors, the step in model units as the controller
    // would have asked for it (c = direction · scale · u).
    let n = ad.nrows();
    let mut x0 = DVector::zeros(n);
    for (s, v) in config.sensors.iter().zip(start) {
        if let Some(j) = s.state {
            x0[j] = v;
        }
    }
    let mut u = DVector::zeros(bd.ncols());
    u[a.model_input] = command.values[i] * f64::from(*a.direction.get_ref()) / a.scale;
    let (mut free, mut forced) = (x0.clone(), DVector::zeros(n));
    for _ in 0..steps {
        free = ad * free;
        forced = ad * forced + bd * &u;
    }
    let verdicts = config
        .sensors
        .iter()
        .enumerate()
        .filter_map(|(k, s)| {
            let j = s.state?;
            let measured = frame.values[k] - start[k] - (free[j] - x0[j]);
            let predicted = forced[j];
            let tell = 10.0 * s.noise_variance.sqrt();
            // Ten noise deviations on both sides, or the sign means nothing.
            let agrees = (predicted.abs() > tell && measured.abs() > tell)
                .then(|| measured.signum() == predicted.signum());
            Some(SensorVerdict {
                actuator: a.name.clone(),
                sensor: s.name.clone(),
                measured,
                predicted,
                agrees,
                fix: fix_for(config, bus, k, i),
            })
        })
        .collect();
    Ok(verdicts)
}

/// The keys to change when sensor `k` disagrees with actuator `i`'s step.
fn fix_for(config: &crate::config::RobotConfig, bus: &FileBus, k: usize, i: usize) -> String {
    let actuator = &config.actuators[i];
    let flipped = -*actuator.direction.get_ref();
    let actuator_fix = format!(
        "or, if `{}` moved its joint against the URDF axis, actuators.{}.direction = {flipped}",
        actuator.joint.as_deref().unwrap_or("?"),
        actuator.name
    );
    let servo = bus.sensors.get(k).and_then(|&(s, _)| bus.servos.get(s));
    match servo {
        Some(s) if s.actuator.is_none() => {
            let encoder = config
                .backend
                .encoders
                .iter()
                .find(|e| e.dynamixel_id == Some(s.id));
            match encoder {
                Some(e) => format!(
                    "backend.encoders.{}.direction = {} {actuator_fix}",
                    e.name, -e.direction
                ),
                None => actuator_fix,
            }
        }
        _ => actuator_fix,
    }
}
