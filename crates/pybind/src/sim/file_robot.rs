//! `upright.sim.Robot(path)`: any fixed-base robot file (`robots/*.toml` naming a URDF), run on
//! `upright_sim::RobotSim` with its sensor and actuator counts taken from the file.
//!
//! Commands are in model inputs (the columns of `linearize()`'s B, the file's `lqr.r_diag`),
//! mapped to each actuator as the runtime's controller does: `direction × scale × u[model_input]`,
//! clipped to the actuator's `limit` (the drive's own limit on the real robot).

use std::path::Path;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use upright_robot::{ConfigError, RobotConfig, MAX_PUSH_IMPULSE, MAX_TILT_RAD};
use upright_sim::effects::EffectRecord;
use upright_sim::{RobotSim, SimError};

use super::machine::Frame;
use crate::errors::io_error;

/// How one actuator's command comes from the model inputs.
#[derive(Clone, Copy, Debug)]
struct InputMap {
    /// The model input it provides.
    input: usize,
    /// Actuator units per model unit, signed by the motor's direction.
    gain: f64,
    /// Largest |command| (actuator units).
    limit: f64,
}

/// Overrides of the file's `[sim]` scenario (`None`: as the file says).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Scenario {
    /// Seed of every random stream.
    pub(crate) seed: Option<u64>,
    /// Initial tilt (rad) on the tilt channel's state.
    pub(crate) initial_pitch: Option<f64>,
    /// When the scheduled push comes (s).
    pub(crate) push_at_s: Option<f64>,
    /// Its size (N·s; 0: no push).
    pub(crate) push_impulse: Option<f64>,
}

/// A robot file's simulation and the names and maps its TOML gives.
pub(crate) struct FileRobot {
    sim: RobotSim,
    name: String,
    states: Vec<String>,
    sensors: Vec<String>,
    actuators: Vec<String>,
    maps: Vec<InputMap>,
    inputs: usize,
    /// The state the tilt channel measures (where `push` acts).
    tilt: Option<usize>,
    /// The safety layer's tilt limit (rad), `[safety] tilt_limit`.
    tilt_limit: Option<f64>,
    records: Vec<EffectRecord>,
}

impl FileRobot {
    /// Reads `path`, applies `scenario` and builds the simulation. Errors are Python
    /// exceptions with the Rust error's text (file, line, key): `OSError` for a file that cannot
    /// be read, `ValueError` for one that is wrong.
    pub(crate) fn open(path: &Path, scenario: Scenario) -> PyResult<Self> {
        let mut config = RobotConfig::from_path(path).map_err(config_error)?;
        if config.urdf.is_none() {
            // RobotSim would name only the folder; the file is what the user passed.
            return Err(PyValueError::new_err(format!(
                "{}: robot `{}` names no `urdf`: a robot is simulated from its files only \
                 with one (Bbot and Doggo have their own classes, upright.sim.Bbot() and \
                 upright.sim.Doggo())",
                path.display(),
                config.name
            )));
        }
        apply(&mut config, scenario)?;
        let sim = RobotSim::new(&config).map_err(build_error)?;
        Ok(Self::with_sim(&config, sim))
    }

    fn with_sim(config: &RobotConfig, sim: RobotSim) -> Self {
        let states = if config.states.is_empty() {
            (0..config.lqr.q_diag.get_ref().len())
                .map(|i| format!("x{i}"))
                .collect()
        } else {
            config.states.iter().map(|s| s.name.clone()).collect()
        };
        let maps = config
            .actuators
            .iter()
            .map(|a| InputMap {
                input: a.model_input,
                gain: f64::from(*a.direction.get_ref()) * a.scale,
                limit: a.limit,
            })
            .collect();
        Self {
            sim,
            name: config.name.clone(),
            states,
            sensors: config.sensors.iter().map(|s| s.name.clone()).collect(),
            actuators: config.actuators.iter().map(|a| a.name.clone()).collect(),
            maps,
            inputs: config.lqr.r_diag.get_ref().len(),
            tilt: tilt_state(config),
            tilt_limit: config.safety.tilt_limit,
            records: records(config),
        }
    }

    /// The robot's `name`.
    pub(crate) fn name(&self) -> &str {
        &self.name
    }

    /// The simulation.
    pub(crate) fn sim(&self) -> &RobotSim {
        &self.sim
    }

    /// The simulation, mutably.
    pub(crate) fn sim_mut(&mut self) -> &mut RobotSim {
        &mut self.sim
    }

    /// Applies actuator commands for one control period; the sensors at the next instant.
    pub(crate) fn step(&mut self, command: &[f64], enable: bool) -> Result<Frame, SimError> {
        self.sim.advance(command, enable)?;
        self.frame()
    }

    /// What the sensors have delivered at the current instant (clears the fresh flags).
    pub(crate) fn frame(&mut self) -> Result<Frame, SimError> {
        let n = self.sim.sensors();
        let mut frame = Frame {
            values: vec![0.0; n],
            fresh: vec![false; n],
        };
        self.sim.read_into(&mut frame.values, &mut frame.fresh)?;
        Ok(frame)
    }

    /// The actuator commands for model inputs `u`, or `None` for a wrong length.
    pub(crate) fn command(&self, u: &[f64]) -> Option<Vec<f64>> {
        (u.len() == self.inputs).then(|| {
            self.maps
                .iter()
                .map(|m| (m.gain * u[m.input]).clamp(-m.limit, m.limit))
                .collect()
        })
    }

    /// The largest |model input| each actuator's limit lets through (the smallest over the
    /// actuators it drives; infinite for an input no actuator takes).
    pub(crate) fn input_limits(&self) -> Vec<f64> {
        let mut limits = vec![f64::INFINITY; self.inputs];
        for m in &self.maps {
            if m.gain != 0.0 {
                limits[m.input] = limits[m.input].min(m.limit / m.gain.abs());
            }
        }
        limits
    }

    /// Number of model inputs.
    pub(crate) fn inputs(&self) -> usize {
        self.inputs
    }

    /// Names of the state vector's entries (`[[states]]`).
    pub(crate) fn state_names(&self) -> &[String] {
        &self.states
    }

    /// Sensor channel names (`[[sensors]]`).
    pub(crate) fn sensor_names(&self) -> &[String] {
        &self.sensors
    }

    /// Actuator names (`[[actuators]]`).
    pub(crate) fn actuator_names(&self) -> &[String] {
        &self.actuators
    }

    /// The effects that are on (the file's undeclared deadband, if any).
    pub(crate) fn records(&self) -> &[EffectRecord] {
        &self.records
    }

    /// The state a push acts on (the tilt channel's), if the file names one.
    pub(crate) fn tilt(&self) -> Option<usize> {
        self.tilt
    }

    /// The safety layer's tilt limit (rad), if the file gives one.
    pub(crate) fn tilt_limit(&self) -> Option<f64> {
        self.tilt_limit
    }
}

/// The state the file's tilt channel measures.
fn tilt_state(config: &RobotConfig) -> Option<usize> {
    let name = config.safety.tilt_channel.as_ref()?;
    config.sensors.iter().find(|s| &s.name == name)?.state
}

/// The undeclared deadband `[sim]` puts on every actuator, as the other robots report effects.
fn records(config: &RobotConfig) -> Vec<EffectRecord> {
    let Some(width) = config.sim.undeclared_deadband else {
        return Vec::new();
    };
    config
        .actuators
        .iter()
        .map(|a| EffectRecord {
            kind: "deadband",
            target: a.name.clone(),
            parameters: vec![("width", width)],
            declared: false,
        })
        .collect()
}

/// Puts the overrides into `config.sim`, checked against the ranges the file itself must obey.
fn apply(config: &mut RobotConfig, s: Scenario) -> PyResult<()> {
    let bad = |what: &str, v: f64, allowed: &str| {
        PyValueError::new_err(format!("{what} = {v}: expected {allowed}"))
    };
    if let Some(seed) = s.seed {
        config.sim.seed = seed;
    }
    if let Some(p) = s.initial_pitch {
        if !(p.is_finite() && p.abs() <= MAX_TILT_RAD) {
            return Err(bad(
                "initial_pitch",
                p,
                &format!("|·| <= {MAX_TILT_RAD} rad"),
            ));
        }
        config.sim.initial_pitch = p;
    }
    if let Some(at) = s.push_at_s {
        if !(at.is_finite() && at >= 0.0) {
            return Err(bad("push_at_s", at, "a finite time >= 0 s"));
        }
        config.sim.push_at_s = Some(at);
    }
    if let Some(j) = s.push_impulse {
        if !(j.is_finite() && j.abs() <= MAX_PUSH_IMPULSE) {
            return Err(bad(
                "push_impulse",
                j,
                &format!("|·| <= {MAX_PUSH_IMPULSE} N·s"),
            ));
        }
        config.sim.push_impulse = Some(j);
    }
    if config.sim.push_impulse.is_some_and(|j| j != 0.0) && config.sim.push_at_s.is_none() {
        return Err(PyValueError::new_err(
            "push_impulse is set but the push has no time: give push_at_s",
        ));
    }
    Ok(())
}

/// A robot file that cannot be read or is wrong.
fn config_error(e: ConfigError) -> PyErr {
    match e {
        ConfigError::Io { ref source, .. } => io_error(source.kind(), e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A robot file the simulation cannot build (its URDF unreadable or not what the file says).
fn build_error(e: SimError) -> PyErr {
    match e {
        SimError::Io { ref source, .. } => io_error(source.kind(), e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}
