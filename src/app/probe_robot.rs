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

use super::args::LOCKSTEP_REPLY_TIMEOUT_MS;
use super::error::AppError;
use super::file_robot_run::{open_file_bus, open_file_odrive};
use super::robot_size::with_robot_size;
use super::settings::{LoadedRobot, PaceKind, RunSettings};
use crate::backend::{FileBus, FileOdriveBus};
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use upright_core::{CommandFrame, Hardware, SensorFrame};

/// Exit status when a direction disagrees.
pub const EXIT_DISAGREES: u8 = 3;

/// `upright probe`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct ProbeArgs {
    /// The robot file (any robot, on its Dynamixel bus or its ODrive boards).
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
    with_robot_size!(&robot, probe_sized(&robot, args))
}

fn probe_sized<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    args: &ProbeArgs,
) -> Result<Vec<SensorVerdict>, AppError> {
    let config = &robot.config;
    let unsupported = |message| AppError::Unsupported {
        path: robot.path.clone(),
        message,
    };
    let model = crate::robot::setup_stop::robot_sim(config)?.linearize();
    let steps = ((args.seconds * robot.rate_hz()).round() as usize).max(1);
    let probe = Probe {
        robot,
        ad: &model.ad,
        bd: &model.bd,
        fraction: args.fraction,
        steps,
    };
    if config.backend.odrive.is_some() {
        let bus = FileOdriveBus::from_robot(config).map_err(unsupported)?;
        let fixes = odrive_encoder_keys(config, &bus);
        let ports: Vec<PathBuf> = match &args.port {
            Some(port) => vec![port.clone()],
            None => bus.ports.iter().map(PathBuf::from).collect(),
        };
        let first = ports.first().cloned().unwrap_or_default();
        let timeout = std::time::Duration::from_millis(LOCKSTEP_REPLY_TIMEOUT_MS);
        let mut hardware = open_file_odrive(robot, &ports, (None, None), bus, timeout)?;
        let verdicts = probe.every_actuator::<_, NY, NU>(&mut hardware, &fixes);
        let shutdown = hardware.shutdown();
        let verdicts = verdicts.map_err(|e| bus_failure("odrive", &first, &e))?;
        shutdown.map_err(|e| bus_failure("odrive", &first, &e))?;
        return Ok(verdicts);
    }
    let bus = FileBus::from_robot(config).map_err(unsupported)?;
    let fixes = dynamixel_encoder_keys(config, &bus);
    let port = args
        .port
        .clone()
        .or_else(|| config.backend.port.as_ref().map(PathBuf::from))
        .ok_or_else(|| AppError::Argument {
            flag: "port",
            message: "the bus's serial port: --port PATH or backend.port".into(),
        })?;
    let mut hardware = open_file_bus(robot, &port, bus, PaceKind::Lockstep)?;
    let verdicts = probe.every_actuator::<_, NY, NU>(&mut hardware, &fixes);
    let shutdown = hardware.shutdown();
    let verdicts = verdicts.map_err(|e| bus_failure("dynamixel", &port, &e))?;
    shutdown.map_err(|e| bus_failure("dynamixel", &port, &e))?;
    Ok(verdicts)
}

/// What a probe compares against: the robot, its sampled model, and the step's size.
struct Probe<'a> {
    robot: &'a LoadedRobot,
    ad: &'a DMatrix<f64>,
    bd: &'a DMatrix<f64>,
    fraction: f64,
    steps: usize,
}

impl Probe<'_> {
    /// Steps every actuator in turn; `encoder_keys[k]` is the direction key of sensor `k`'s
    /// encoder when it is not the stepped actuator's own device.
    fn every_actuator<H, const NY: usize, const NU: usize>(
        &self,
        hardware: &mut H,
        encoder_keys: &[Option<(String, i8)>],
    ) -> Result<Vec<SensorVerdict>, H::Error>
    where
        H: Hardware<NY, NU>,
    {
        let mut verdicts = Vec::new();
        for i in 0..self.robot.config.actuators.len() {
            verdicts.extend(self.step_one::<H, NY, NU>(hardware, i, encoder_keys)?);
        }
        Ok(verdicts)
    }

    /// Steps actuator `i` by `fraction` of its limit for `steps` cycles and judges every sensor.
    fn step_one<H, const NY: usize, const NU: usize>(
        &self,
        hardware: &mut H,
        i: usize,
        encoder_keys: &[Option<(String, i8)>],
    ) -> Result<Vec<SensorVerdict>, H::Error>
    where
        H: Hardware<NY, NU>,
    {
        let (config, ad, bd, steps) = (&self.robot.config, self.ad, self.bd, self.steps);
        let a = &config.actuators[i];
        let mut frame = SensorFrame::<NY>::default();
        Hardware::<NY, NU>::read(hardware, &mut frame)?;
        let start = frame.values;
        let mut command = CommandFrame::<NU>::SAFE;
        command.enable = true;
        command.values[i] = self.fraction * a.limit;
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
                    fix: fix_for(config, encoder_keys.get(k).cloned().flatten(), i),
                })
            })
            .collect();
        Ok(verdicts)
    }
}

/// A bus failure during the probe, with the backend and the port.
fn bus_failure(backend: &'static str, port: &Path, e: &dyn std::fmt::Display) -> AppError {
    AppError::Backend {
        backend,
        port: port.to_path_buf(),
        message: e.to_string(),
    }
}

/// The keys to change when a sensor disagrees with actuator `i`'s step: its encoder's direction
/// first (`encoder`: the key and its value now, when the sensor is not the actuator's own
/// device), else, or also, the actuator's.
fn fix_for(config: &crate::config::RobotConfig, encoder: Option<(String, i8)>, i: usize) -> String {
    let actuator = &config.actuators[i];
    let flipped = -*actuator.direction.get_ref();
    let actuator_fix = format!(
        "actuators.{}.direction = {flipped}, if `{}` moved its joint against the URDF axis",
        actuator.name,
        actuator.joint.as_deref().unwrap_or("?"),
    );
    match encoder {
        Some((key, now)) => format!("{key} = {} or {actuator_fix}", -now),
        None => actuator_fix,
    }
}

/// Per sensor of a Dynamixel robot file: the direction key of its servo when that servo is an
/// encoder (torque off), not an actuator's own.
fn dynamixel_encoder_keys(
    config: &crate::config::RobotConfig,
    bus: &FileBus,
) -> Vec<Option<(String, i8)>> {
    bus.sensors
        .iter()
        .map(|source| {
            let crate::backend::file_bus::Source::Servo { servo, .. } = *source else {
                return None;
            };
            let s = bus.servos.get(servo).filter(|s| s.actuator.is_none())?;
            let e = config
                .backend
                .encoders
                .iter()
                .find(|e| e.dynamixel_id == Some(s.id))?;
            Some((
                format!("backend.encoders.{}.direction", e.name),
                e.direction,
            ))
        })
        .collect()
}

/// Per sensor of an ODrive robot file: the direction key of its axis's encoder when that axis
/// drives nothing.
fn odrive_encoder_keys(
    config: &crate::config::RobotConfig,
    bus: &FileOdriveBus,
) -> Vec<Option<(String, i8)>> {
    bus.sensors
        .iter()
        .map(|source| {
            let crate::backend::file_odrive::OdriveSource::Encoders(axes, _) = source else {
                return None;
            };
            let a = bus
                .axes
                .get(*axes.first()?)
                .filter(|a| a.actuator.is_none())?;
            let e = config
                .backend
                .encoders
                .iter()
                .find(|e| e.board == Some(a.board) && e.axis == Some(a.axis))?;
            Some((
                format!("backend.encoders.{}.direction", e.name),
                e.direction,
            ))
        })
        .collect()
}
