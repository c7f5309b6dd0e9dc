//! The simulated robots behind one interface: frames, state vector, linear model, push.
//!
//! Every robot is a robot file run on `upright_sim::RobotSim` ([`FileRobot`]): `Robot(path)`
//! commanded in model inputs, the built-in robots in actuator units ([`Units`]). Frames are
//! sized at run time ([`Frame`], commands as slices), from the file.

use upright_sim::effects::EffectRecord;
use upright_sim::SimError;

use super::continuous;
use super::file_robot::{FileRobot, Units};

/// A sensor frame of any robot: one value and one fresh flag per channel.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Frame {
    /// The channels' latest values.
    pub(crate) values: Vec<f64>,
    /// Which of them were delivered since the last read.
    pub(crate) fresh: Vec<bool>,
}

/// A simulated robot run.
pub(crate) struct Machine(Box<FileRobot>);

impl Machine {
    /// The run of `robot`.
    pub(crate) fn new(robot: FileRobot) -> Self {
        Self(Box::new(robot))
    }

    /// The robot file's `name`.
    pub(crate) fn name(&self) -> &str {
        self.0.name()
    }

    /// Applies actuator commands (one per actuator, as [`Self::command`] makes them) for one
    /// control period; the sensor frame at the next instant.
    pub(crate) fn step(&mut self, command: &[f64], enable: bool) -> Result<Frame, SimError> {
        self.0.step(command, enable)
    }

    /// The actuator commands of the last period as the motors received them (after the input
    /// effects and the drives' limits).
    pub(crate) fn applied(&self) -> &[f64] {
        self.0.applied()
    }

    /// The state index the safety layer watches for a fall and its tilt limit (rad): the file's
    /// `[safety]` tilt channel and limit, if it names both.
    pub(crate) fn tilt_limit(&self) -> Option<(usize, f64)> {
        Some((self.0.tilt()?, self.0.tilt_limit()?))
    }

    /// Sets the true state (`state_names` order) in place; the effects, sensor streams and
    /// time are kept. Returns the names and values of the entries the physics did not take
    /// (read back further away than the physics' single precision explains), if any.
    pub(crate) fn set_state(&mut self, x: &[f64]) -> Vec<(String, f64, f64)> {
        self.0.sim_mut().plant_mut().set_state(x);
        let names = self.state_names();
        let now = self.state();
        names
            .into_iter()
            .zip(x.iter().zip(now))
            .filter(|(_, (want, got))| (*want - got).abs() > STATE_TOLERANCE * want.abs().max(1.0))
            .map(|(name, (want, got))| (name, *want, got))
            .collect()
    }

    /// What the sensors have delivered at the current instant (clears the fresh flags).
    pub(crate) fn frame(&mut self) -> Result<Frame, SimError> {
        self.0.frame()
    }

    /// Sim time of the current control instant (s).
    pub(crate) fn time(&self) -> f64 {
        self.0.sim().time()
    }

    /// The control period (s).
    pub(crate) fn control_period(&self) -> f64 {
        self.0.sim().timing().control_period
    }

    /// Every effect that is on in this run.
    pub(crate) fn records(&self) -> &[EffectRecord] {
        self.0.records()
    }

    /// Names of the state vector's entries.
    pub(crate) fn state_names(&self) -> Vec<String> {
        self.0.state_names().to_vec()
    }

    /// Sensor channel names, in frame order.
    pub(crate) fn sensor_names(&self) -> Vec<String> {
        self.0.sensor_names().to_vec()
    }

    /// Actuator names, in command order.
    pub(crate) fn actuator_names(&self) -> Vec<String> {
        self.0.actuator_names().to_vec()
    }

    /// Sensor channels per frame.
    pub(crate) fn sensor_count(&self) -> usize {
        self.0.sensor_names().len()
    }

    /// Actuators per command.
    pub(crate) fn actuator_count(&self) -> usize {
        self.0.actuator_names().len()
    }

    /// The largest |command| per entry of a `step` command that reaches the motors unclipped.
    pub(crate) fn command_limits(&self) -> Vec<f64> {
        self.0.command_limits()
    }

    /// How many entries a command may have, for error messages.
    pub(crate) fn command_lengths(&self) -> String {
        self.0.command_lengths()
    }

    /// The rows a gain `K` must have: `rows` if they are accepted, else the count to ask for.
    pub(crate) fn gain_rows(&self, rows: usize) -> usize {
        self.0.gain_rows(rows)
    }

    /// The true state, in the linear model's coordinates.
    pub(crate) fn state(&self) -> Vec<f64> {
        self.0.sim().plant().state()
    }

    /// The actuator commands for `u` (model inputs, or actuator commands: see [`Units`]).
    pub(crate) fn command(&self, u: &[f64]) -> Option<Vec<f64>> {
        self.0.command(u)
    }

    /// `(A, B)` about upright at rest: continuous-time, or sampled over one control period
    /// (`discrete`). The run's state is put back afterwards.
    ///
    /// The sampled model is the simulation's own (measured on the physics over one period,
    /// solver substeps included, or the zero-order hold of the continuous mechanics where
    /// rapier runs a motor implicitly). The continuous one is, in model inputs, its exact
    /// counterpart under the hold (the matrix logarithm); in actuator units, the mechanics
    /// probed on the physics with each motor's linear model (so its kinematic rows are exact).
    pub(crate) fn model(&mut self, discrete: bool) -> Result<continuous::Pair, String> {
        let units = self.0.units();
        let reference = self.0.reference_gains();
        let sim = self.0.sim_mut();
        let (a, mut b) = match (units, discrete) {
            (_, true) => {
                let sampled = sim.linearize();
                (sampled.ad, sampled.bd)
            }
            (Units::ModelInputs, false) => {
                let sampled = sim.linearize();
                return continuous::from_sampled(&sampled.ad, &sampled.bd, sampled.dt);
            }
            (Units::Actuators, false) => {
                let model = sim.continuous_model();
                (model.a, model.b)
            }
        };
        if units == Units::Actuators {
            // Per unit of actuator command: a model input's column over its actuators' gain.
            for (j, g) in reference.iter().enumerate() {
                b.column_mut(j).unscale_mut(*g);
            }
        }
        Ok((a, b))
    }

    /// Why `push` cannot act on this robot, if it cannot.
    pub(crate) fn cannot_push(&self) -> Option<&'static str> {
        self.0.tilt().is_none().then_some(
            "push acts on the link of the tilt channel's state, and the robot file names \
             no [safety] tilt_channel measuring a joint",
        )
    }

    /// A horizontal impulse (N·s) along +x at the link its tilt channel's state belongs to,
    /// felt over the next physics step.
    pub(crate) fn push(&mut self, impulse: f64) -> Result<(), SimError> {
        if let Some(state) = self.0.tilt() {
            self.0.sim_mut().plant_mut().push(state, impulse);
        }
        Ok(())
    }
}

/// How far (relative, at least absolute) a state read back may be from the one set: rapier3d
/// computes in single precision (ε ≈ 1.2e-7), and a state goes through a few operations.
pub(crate) const STATE_TOLERANCE: f64 = 1e-6;
