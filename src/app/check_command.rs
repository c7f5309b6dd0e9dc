//! `upright check --robot FILE`: gathers what [`crate::check`] needs from a robot config (the
//! model from the robot's simulation, the sensors, actuators and buses from the TOML), prints
//! the report and exits non-zero when the robot cannot run as configured.

use super::args::BackendKind;
use super::error::AppError;
use super::settings::{LoadedRobot, RunSettings};
use crate::check::{check, ActuatorLimit, CheckInput, CheckReport, Disturbance, DynamixelBus};
use crate::config::{ActuatorKind, RobotConfig};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;
use upright_drivers::dynamixel::wire_time::LinkTiming;

/// Exit status of a robot that cannot run as configured.
pub const EXIT_CANNOT_RUN: u8 = 2;

/// The tilt the actuators are sized for when the config starts upright.
const DEFAULT_TILT_RAD: f64 = 0.05;

/// `upright check`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct CheckArgs {
    /// The robot config (e.g. robots/bbot.toml).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// The backend the run will use: on `sim` a bus too slow for the loop is a warning, on a
    /// hardware backend it fails the check.
    #[arg(long, value_enum, default_value_t = BackendKind::Sim)]
    pub backend: BackendKind,
}

/// Runs `upright check` and returns its exit status: 0 can run, 2 cannot, 1 bad input.
pub fn check_command(args: &CheckArgs) -> ExitCode {
    match check_robot(&args.robot, args.backend) {
        Ok(report) => {
            println!("{report}");
            if report.can_run() {
                ExitCode::SUCCESS
            } else {
                for f in report.failures() {
                    eprintln!(
                        "upright check: {}: {}: {}",
                        args.robot.display(),
                        f.topic,
                        f.text
                    );
                }
                ExitCode::from(EXIT_CANNOT_RUN)
            }
        }
        Err(e) => {
            eprintln!("upright check: {e}");
            ExitCode::from(1)
        }
    }
}

/// Loads `path` and checks it for a run on `backend`.
pub fn check_robot(path: &Path, backend: BackendKind) -> Result<CheckReport, AppError> {
    let robot = LoadedRobot::from_path(path, &RunSettings::default())?;
    let mut input = check_input(&robot)?;
    input.on_hardware = backend != BackendKind::Sim;
    Ok(check(&input))
}

/// What the check needs, from the config and the robot's simulation (for a run on the
/// simulation: set `on_hardware` for a hardware backend).
pub fn check_input(robot: &LoadedRobot) -> Result<CheckInput, AppError> {
    let config = &robot.config;
    let (ad, bd, states, push) = model(robot)?;
    let pitch = tilt_state(config);
    let mut disturbances = Vec::new();
    if let Some(p) = pitch {
        let tilt = match config.sim.initial_pitch {
            t if t != 0.0 => t.abs(),
            _ => DEFAULT_TILT_RAD,
        };
        let mut x0 = vec![0.0; ad.nrows()];
        x0[p] = tilt;
        disturbances.push(Disturbance {
            label: format!("a tilt of {tilt} rad"),
            x0,
        });
    }
    disturbances.extend(push);
    Ok(CheckInput {
        name: config.name.clone(),
        rate_hz: robot.rate_hz(),
        states,
        inputs: (0..bd.ncols()).map(|i| format!("input {i}")).collect(),
        q_diag: config.lqr.q_diag.get_ref().clone(),
        r_diag: config.lqr.r_diag.get_ref().clone(),
        sensors: config
            .sensors
            .iter()
            .map(|s| (s.name.clone(), s.state))
            .collect(),
        actuators: config.actuators.iter().map(actuator).collect(),
        disturbances,
        dynamixel: dynamixel_bus(config),
        untimed_buses: untimed_buses(config),
        on_hardware: false,
        ad,
        bd,
    })
}

type Model = (DMatrix<f64>, DMatrix<f64>, Vec<String>, Option<Disturbance>);

/// The sampled model at the loop rate (the file's simulation linearized, as every run designs
/// on), the state names, and the state just after the configured push.
fn model(robot: &LoadedRobot) -> Result<Model, AppError> {
    // The model does not depend on the sensors; one that gives the simulation nothing to read
    // (mapped to no state, no gyro) is judged by the observability check, not refused here.
    let mut modelled = robot.config.clone();
    modelled
        .sensors
        .retain(|s| s.state.is_some() || s.link.is_some());
    let mut sim = crate::robot::setup_stop::robot_sim(&modelled)?;
    let model = sim.linearize();
    let states = robot.config.states.iter().map(|s| s.name.clone()).collect();
    let push = robot.config.sim.push_impulse.and_then(|impulse| {
        let x0 = sim.state_after_push(tilt_state(&robot.config)?, impulse);
        Some(Disturbance {
            label: format!("a push of {impulse} N·s"),
            x0,
        })
    });
    Ok((model.ad, model.bd, states, push))
}

/// The state the safety layer's tilt channel measures.
fn tilt_state(config: &RobotConfig) -> Option<usize> {
    let channel = config.safety.tilt_channel.as_ref()?;
    config
        .sensors
        .iter()
        .find(|s| &s.name == channel)
        .and_then(|s| s.state)
}

fn actuator(a: &crate::config::ActuatorConfig) -> ActuatorLimit {
    let unit = match a.kind {
        ActuatorKind::Pwm => "PWM",
        ActuatorKind::Current => "A",
        ActuatorKind::Torque => "N·m",
    };
    ActuatorLimit {
        name: a.name.clone(),
        model_input: a.model_input,
        scale: a.scale,
        limit: a.limit,
        unit: unit.into(),
    }
}

/// The Dynamixel bus the config declares (`backend.ids`), timed with its link settings.
fn dynamixel_bus(config: &RobotConfig) -> Option<DynamixelBus> {
    let b = &config.backend;
    if b.odrive.is_some() {
        return None;
    }
    // A robot file binds its servos per actuator and encoder; Bbot's lists them in `ids`.
    let bound: Vec<u8> = config
        .actuators
        .iter()
        .filter_map(|a| a.dynamixel_id)
        .collect();
    let driven = if bound.is_empty() {
        b.ids.clone()?
    } else {
        bound
    };
    let encoders = b.encoders.iter().filter_map(|e| e.dynamixel_id).collect();
    Some(DynamixelBus {
        link: LinkTiming {
            baud: b.baud.unwrap_or(1_000_000),
            latency_timer: Duration::from_millis(u64::from(b.latency_timer_ms.unwrap_or(16))),
            return_delay: Duration::from_micros(u64::from(b.return_delay_us.unwrap_or(500))),
        },
        driven,
        read_only: b.leg_ids.clone(),
        encoders,
        imu: b.imu_id,
    })
}

fn untimed_buses(config: &RobotConfig) -> Vec<String> {
    config
        .backend
        .odrive
        .iter()
        .map(|o| {
            format!(
                "{} ODrive board(s) over USB and {}: their round trip is not modelled here (measured figures are in BENCHMARKS.md)",
                o.ports.len(),
                if o.mocap_port.is_some() { "a MoCap radio" } else { "no MoCap radio" }
            )
        })
        .collect()
}
