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

/// What a robot's `step` commands are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Units {
    /// Model inputs (the columns of the model's B), mapped to each actuator and clipped to its
    /// `limit` as the runtime's controller does (`Robot(path)`).
    ModelInputs,
    /// The actuators' own commands (PWM, A...), one per actuator, or one per model input given
    /// to each actuator of that input; each drive clips its own at its `limit`. The model's B is
    /// per unit of actuator command (the built-in robots, `Bbot()` and `Doggo()`).
    Actuators,
}

/// A robot file's simulation and the names and maps its TOML gives.
pub(crate) struct FileRobot {
    sim: RobotSim,
    name: String,
    units: Units,
    states: Vec<String>,
    sensors: Vec<String>,
    actuators: Vec<String>,
    maps: Vec<InputMap>,
    inputs: usize,
    /// Whether the last period's command was enabled.
    enabled: bool,
    /// What reached the motors in the last period (after the input effects and the drives'
    /// limits; zero while disabled).
    applied: Vec<f64>,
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
        let mut config = read(path)?;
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
        let records = records(&config);
        Ok(Self::with_sim(&config, sim, Units::ModelInputs, records))
    }

    /// The simulation of `config` with `setup` applied to it before the first step, commanded
    /// in actuator units, its effects `records` (a built-in robot, [`super::config`]).
    pub(crate) fn built(
        config: &RobotConfig,
        setup: impl FnOnce(&mut RobotSim) -> Result<(), SimError>,
        records: Vec<EffectRecord>,
    ) -> PyResult<Self> {
        let mut sim = RobotSim::new(config).map_err(build_error)?;
        setup(&mut sim).map_err(build_error)?;
        Ok(Self::with_sim(config, sim, Units::Actuators, records))
    }

    fn with_sim(
        config: &RobotConfig,
        sim: RobotSim,
        units: Units,
        records: Vec<EffectRecord>,
    ) -> Self {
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
            units,
            enabled: true,
            applied: vec![0.0; config.actuators.len()],
            states,
            sensors: config.sensors.iter().map(|s| s.name.clone()).collect(),
            actuators: config.actuators.iter().map(|a| a.name.clone()).collect(),
            maps,
            inputs: config.lqr.r_diag.get_ref().len(),
            tilt: tilt_state(config),
            tilt_limit: config.safety.tilt_limit,
            records,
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

    /// How `step` is commanded.
    pub(crate) fn units(&self) -> Units {
        self.units
    }

    /// Applies actuator commands for one control period; the sensors at the next instant.
    pub(crate) fn step(&mut self, command: &[f64], enable: bool) -> Result<Frame, SimError> {
        self.sim.advance(command, enable)?;
        self.enabled = enable;
        let reached = self.sim.applied();
        for ((out, m), &u) in self.applied.iter_mut().zip(&self.maps).zip(reached) {
            *out = if enable {
                u.clamp(-m.limit, m.limit)
            } else {
                0.0
            };
        }
        self.frame()
    }

    /// The actuator commands of the last period as the motors received them.
    pub(crate) fn applied(&self) -> &[f64] {
        &self.applied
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

    /// The actuator commands for `u` (see [`Units`]), or `None` for a wrong length.
    pub(crate) fn command(&self, u: &[f64]) -> Option<Vec<f64>> {
        match self.units {
            Units::ModelInputs => (u.len() == self.inputs).then(|| {
                self.maps
                    .iter()
                    .map(|m| (m.gain * u[m.input]).clamp(-m.limit, m.limit))
                    .collect()
            }),
            Units::Actuators if u.len() == self.maps.len() => Some(u.to_vec()),
            Units::Actuators if u.len() == self.inputs => {
                let reference = self.reference_gains();
                Some(
                    self.maps
                        .iter()
                        .map(|m| u[m.input] * m.gain / reference[m.input])
                        .collect(),
                )
            }
            Units::Actuators => None,
        }
    }

    /// Each model input's actuator units per model unit: the gain of the first actuator that
    /// takes it (1 for an input none takes). An input's actuators in actuator units are its
    /// value times their gain over this one.
    pub(crate) fn reference_gains(&self) -> Vec<f64> {
        let mut gains = vec![None; self.inputs];
        for m in &self.maps {
            if m.gain != 0.0 {
                gains[m.input].get_or_insert(m.gain);
            }
        }
        gains.into_iter().map(|g| g.unwrap_or(1.0)).collect()
    }

    /// How many entries a command may have, for error messages.
    pub(crate) fn command_lengths(&self) -> String {
        let (inputs, actuators) = (self.inputs, self.maps.len());
        match self.units {
            Units::ModelInputs => format!("{inputs} entries, one per model input"),
            Units::Actuators if inputs < actuators => format!(
                "{inputs} (one per model input, to each of its actuators) or {actuators} entries"
            ),
            Units::Actuators => format!("{actuators} entries"),
        }
    }

    /// The rows a gain `K` may have: `rows` if they are accepted (one per model input, or in
    /// actuator units one per actuator too), else the count to ask for.
    pub(crate) fn gain_rows(&self, rows: usize) -> usize {
        match self.units {
            Units::Actuators if rows == self.maps.len() => rows,
            _ => self.inputs,
        }
    }

    /// The largest |command| per entry of a `step` command that reaches the motors unclipped:
    /// each actuator's limit (actuator units), or each model input's (model units).
    pub(crate) fn command_limits(&self) -> Vec<f64> {
        match self.units {
            Units::ModelInputs => self.input_limits(),
            Units::Actuators => self.maps.iter().map(|m| m.limit).collect(),
        }
    }

    /// The largest |model input| each actuator's limit lets through (the smallest over the
    /// actuators it drives; infinite for an input no actuator takes).
    fn input_limits(&self) -> Vec<f64> {
        let mut limits = vec![f64::INFINITY; self.inputs];
        for m in &self.maps {
            if m.gain != 0.0 {
                limits[m.input] = limits[m.input].min(m.limit / m.gain.abs());
            }
        }
        limits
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

/// Reads the robot file `path`: `OSError` for a file that cannot be read, `ValueError` (file,
/// line, key) for one that is wrong.
pub(crate) fn read(path: &Path) -> PyResult<RobotConfig> {
    RobotConfig::from_path(path).map_err(config_error)
}

/// The state the file's tilt channel measures.
pub(crate) fn tilt_state(config: &RobotConfig) -> Option<usize> {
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
pub(crate) fn build_error(e: SimError) -> PyErr {
    match e {
        SimError::Io { ref source, .. } => io_error(source.kind(), e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}
