//! The simulated robots behind one interface: frames, state vector, linear model, push.
//!
//! Bbot and Doggo are `upright_sim::Lockstep` runs with five sensor channels and two actuators;
//! a robot file ([`FileRobot`]) has the counts its TOML gives. Frames are therefore sized at run
//! time ([`Frame`], commands as slices), from the machine.

use nalgebra::DMatrix;
use upright_core::{CommandFrame, SensorFrame};
use upright_sim::bbot::{BBOT_ACTUATORS, BBOT_SENSORS};
use upright_sim::doggo::{DOGGO_ACTUATORS, DOGGO_SENSORS};
use upright_sim::doggo_model::{doggo_discrete_model, doggo_linearization, per_amp};
use upright_sim::effects::EffectRecord;
use upright_sim::rapier3d::math::{Real, Vector};
use upright_sim::{bbot_linear_model, Bbot, BbotPlanarState, Doggo, DoggoState, SimError};

use super::applied::Applied;
use super::continuous;
use super::file_robot::FileRobot;

/// Sensor channels of the two built-in robots.
const NY: usize = 5;
/// Actuators of the two built-in robots.
const NU: usize = 2;

/// A sensor frame of any robot: one value and one fresh flag per channel.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Frame {
    /// The channels' latest values.
    pub(crate) values: Vec<f64>,
    /// Which of them were delivered since the last read.
    pub(crate) fresh: Vec<bool>,
}

impl From<SensorFrame<NY>> for Frame {
    fn from(f: SensorFrame<NY>) -> Self {
        Self {
            values: f.values.to_vec(),
            fresh: f.fresh.to_vec(),
        }
    }
}

/// Bbot's model state, in [`bbot_linear_model`]'s order.
pub(crate) const BBOT_STATES: [&str; 5] = [
    "wheel_angle",
    "pitch",
    "wheel_rate",
    "pitch_rate",
    "voltage",
];
/// Doggo's model state, in the report's order.
pub(crate) const DOGGO_STATES: [&str; 6] = [
    "theta1",
    "theta2",
    "phi",
    "theta1_rate",
    "theta2_rate",
    "phi_rate",
];

/// A simulated robot run.
pub(crate) enum Machine {
    /// Bbot: model input is the common-mode PWM, applied to both wheels.
    Bbot {
        /// The run.
        sim: Box<Bbot>,
        /// What reached the servos.
        applied: Applied,
    },
    /// Doggo: model inputs are the knee and hip currents (A).
    Doggo {
        /// The run.
        sim: Box<Doggo>,
        /// Current per N·m of the drives, to express torque models in amps.
        amps_per_nm: f64,
        /// What reached the drives.
        applied: Applied,
    },
    /// A robot file: model inputs as its `lqr.r_diag`, actuators as its `[[actuators]]`.
    File(Box<FileRobot>),
}

impl Machine {
    /// Applies actuator commands (one per actuator, as [`Self::command`] makes them) for one
    /// control period; the sensor frame at the next instant.
    pub(crate) fn step(&mut self, command: &[f64], enable: bool) -> Result<Frame, SimError> {
        if let Machine::File(f) = self {
            return f.step(command, enable);
        }
        let values: [f64; NU] = command.try_into().map_err(|_| SimError::FrameSize {
            what: "command",
            expected: NU,
            actual: command.len(),
        })?;
        let frame = CommandFrame { values, enable };
        Ok(match self {
            Machine::Bbot { sim, applied } => {
                applied.apply(&values, enable);
                sim.step(&frame)?.into()
            }
            Machine::Doggo { sim, applied, .. } => {
                applied.apply(&values, enable);
                sim.step(&frame)?.into()
            }
            Machine::File(_) => unreachable!("handled above"),
        })
    }

    /// The actuator commands of the last period as the motors received them (after the input
    /// effects and the drives' limits).
    pub(crate) fn applied(&self) -> &[f64] {
        match self {
            Machine::Bbot { applied, .. } | Machine::Doggo { applied, .. } => applied.last(),
            Machine::File(f) => f.sim().applied(),
        }
    }

    /// The state index the safety layer watches for a fall and its tilt limit (rad): Bbot's
    /// pitch at 0.6 and Doggo's phi at 0.4 (`robots/bbot.toml`, `robots/doggo.toml`); a robot
    /// file's `[safety]` tilt channel and limit, if it names both.
    pub(crate) fn tilt_limit(&self) -> Option<(usize, f64)> {
        match self {
            Machine::Bbot { .. } => Some((1, BBOT_TILT_LIMIT)),
            Machine::Doggo { .. } => Some((2, DOGGO_TILT_LIMIT)),
            Machine::File(f) => Some((f.tilt()?, f.tilt_limit()?)),
        }
    }

    /// Sets the true state (`state_names` order) in place; the effects, sensor streams and
    /// time are kept. Returns the names and values of the entries the physics did not take
    /// (read back further away than the physics' single precision explains), if any.
    pub(crate) fn set_state(&mut self, x: &[f64]) -> Vec<(String, f64, f64)> {
        match self {
            Machine::Bbot { sim, .. } => {
                sim.plant_mut().set_planar_state(&BbotPlanarState {
                    wheel_angle: x[0],
                    pitch: x[1],
                    wheel_rate: x[2],
                    pitch_rate: x[3],
                });
                for m in sim.plant_mut().motors_mut() {
                    m.set_voltage(x[4]);
                }
            }
            Machine::Doggo { sim, .. } => sim.plant_mut().set_state(&doggo_state(x)),
            Machine::File(f) => f.sim_mut().plant_mut().set_state(x),
        }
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
        Ok(match self {
            Machine::Bbot { sim, .. } => sim.frame().into(),
            Machine::Doggo { sim, .. } => sim.frame().into(),
            Machine::File(f) => f.frame()?,
        })
    }

    /// Sim time of the current control instant (s).
    pub(crate) fn time(&self) -> f64 {
        match self {
            Machine::Bbot { sim, .. } => sim.time(),
            Machine::Doggo { sim, .. } => sim.time(),
            Machine::File(f) => f.sim().time(),
        }
    }

    /// The control period (s).
    pub(crate) fn control_period(&self) -> f64 {
        match self {
            Machine::Bbot { sim, .. } => sim.timing().control_period,
            Machine::Doggo { sim, .. } => sim.timing().control_period,
            Machine::File(f) => f.sim().timing().control_period,
        }
    }

    /// Every effect that is on in this run.
    pub(crate) fn records(&self) -> &[EffectRecord] {
        match self {
            Machine::Bbot { sim, .. } => sim.records(),
            Machine::Doggo { sim, .. } => sim.records(),
            Machine::File(f) => f.records(),
        }
    }

    /// Names of the state vector's entries.
    pub(crate) fn state_names(&self) -> Vec<String> {
        match self {
            Machine::Bbot { .. } => owned(&BBOT_STATES),
            Machine::Doggo { .. } => owned(&DOGGO_STATES),
            Machine::File(f) => f.state_names().to_vec(),
        }
    }

    /// Sensor channel names, in frame order.
    pub(crate) fn sensor_names(&self) -> Vec<String> {
        match self {
            Machine::Bbot { .. } => owned(&BBOT_SENSORS),
            Machine::Doggo { .. } => owned(&DOGGO_SENSORS),
            Machine::File(f) => f.sensor_names().to_vec(),
        }
    }

    /// Actuator names, in command order.
    pub(crate) fn actuator_names(&self) -> Vec<String> {
        match self {
            Machine::Bbot { .. } => owned(&BBOT_ACTUATORS),
            Machine::Doggo { .. } => owned(&DOGGO_ACTUATORS),
            Machine::File(f) => f.actuator_names().to_vec(),
        }
    }

    /// Sensor channels per frame.
    pub(crate) fn sensor_count(&self) -> usize {
        match self {
            Machine::File(f) => f.sensor_names().len(),
            _ => NY,
        }
    }

    /// Actuators per command.
    pub(crate) fn actuator_count(&self) -> usize {
        match self {
            Machine::File(f) => f.actuator_names().len(),
            _ => NU,
        }
    }

    /// Inputs of the linear model (columns of B).
    pub(crate) fn model_inputs(&self) -> usize {
        match self {
            Machine::Bbot { .. } => 1,
            Machine::Doggo { .. } => 2,
            Machine::File(f) => f.inputs(),
        }
    }

    /// The largest |command| per entry of a `step` command that reaches the motors unclipped:
    /// Bbot's 100 % PWM per wheel, Doggo's ODrive current limit, a robot file's actuator limits
    /// in model-input units.
    pub(crate) fn command_limits(&self) -> Vec<f64> {
        match self {
            Machine::Bbot { applied, .. } | Machine::Doggo { applied, .. } => {
                vec![applied.limit(); NU]
            }
            Machine::File(f) => f.input_limits(),
        }
    }

    /// How many entries a command may have, for error messages.
    pub(crate) fn command_lengths(&self) -> String {
        match self {
            Machine::Bbot { .. } => "1 (both wheels) or 2 (left, right) entries".into(),
            Machine::Doggo { .. } => "2 entries".into(),
            Machine::File(f) => format!("{} entries, one per model input", f.inputs()),
        }
    }

    /// The rows a gain `K` must have: `rows` if they are accepted (Bbot: the common-mode PWM
    /// or one row per wheel; the others: one row per model input), else the count to ask for.
    pub(crate) fn gain_rows(&self, rows: usize) -> usize {
        match self {
            Machine::Bbot { .. } if rows == 1 || rows == 2 => rows,
            Machine::Bbot { .. } => NU,
            _ => self.model_inputs(),
        }
    }

    /// The true state, in the linear model's coordinates.
    pub(crate) fn state(&self) -> Vec<f64> {
        match self {
            Machine::Bbot { sim, .. } => {
                let s = sim.plant().planar_state();
                let m = sim.plant().motors();
                let voltage = 0.5 * (m[0].voltage() + m[1].voltage());
                vec![s.wheel_angle, s.pitch, s.wheel_rate, s.pitch_rate, voltage]
            }
            Machine::Doggo { sim, .. } => {
                let s = sim.plant().state();
                vec![
                    s.theta[0],
                    s.theta[1],
                    s.phi,
                    s.theta_rate[0],
                    s.theta_rate[1],
                    s.phi_rate,
                ]
            }
            Machine::File(f) => f.sim().plant().state(),
        }
    }

    /// The actuator commands for `u` (Bbot: one PWM for both wheels, or one each; Doggo: the
    /// two currents; a robot file: its model inputs, mapped and clipped as its TOML says).
    pub(crate) fn command(&self, u: &[f64]) -> Option<Vec<f64>> {
        match (self, u) {
            (Machine::File(f), _) => f.command(u),
            (Machine::Bbot { .. }, [pwm]) => Some(vec![*pwm, *pwm]),
            (_, [a, b]) => Some(vec![*a, *b]),
            _ => None,
        }
    }

    /// `(A, B)` about upright at rest: continuous-time, or sampled over one control period
    /// (`discrete`). The run's state is put back afterwards.
    pub(crate) fn model(&mut self, discrete: bool) -> Result<continuous::Pair, String> {
        let dt = self.control_period();
        if let Machine::File(f) = self {
            // The file's model is the sampled one (what its controller designs on); the
            // continuous one is its exact counterpart under the zero-order hold.
            let sampled = f.sim_mut().linearize();
            if discrete {
                return Ok((sampled.ad, sampled.bd));
            }
            return continuous::from_sampled(&sampled.ad, &sampled.bd, sampled.dt);
        }
        if discrete {
            if let Some(sampled) = self.sampled_model() {
                return Ok(sampled);
            }
            let (a, b) = self.continuous_model();
            return upright_core::zoh(&a, &b, dt).map_err(|e| e.to_string());
        }
        Ok(self.continuous_model())
    }

    /// Continuous-time `(A, B)` of Bbot or Doggo about upright at rest, by finite differences on
    /// the physics; the run's state is put back afterwards.
    fn continuous_model(&mut self) -> (DMatrix<f64>, DMatrix<f64>) {
        match self {
            Machine::Bbot { sim, .. } => {
                let saved = sim.plant().planar_state();
                let volts = sim.plant().motors().map(|m| m.voltage());
                let model = bbot_linear_model(sim.plant_mut());
                restore_bbot(sim, &saved, volts);
                (model.a, model.b)
            }
            Machine::Doggo {
                sim, amps_per_nm, ..
            } => {
                let saved = sim.plant().state();
                let model = per_amp(&doggo_linearization(sim.plant_mut()), *amps_per_nm);
                sim.plant_mut().set_state(&saved);
                (model.a, model.b)
            }
            Machine::File(_) => unreachable!("robot files are linearized by Machine::model"),
        }
    }

    /// The sampled model over one control period measured on the physics itself, where the
    /// robot has one (Doggo); `None` means "discretize the continuous model" (Bbot).
    fn sampled_model(&mut self) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
        match self {
            Machine::Bbot { .. } | Machine::File(_) => None,
            Machine::Doggo {
                sim, amps_per_nm, ..
            } => {
                let saved = sim.plant().state();
                let dt = sim.timing().control_period;
                let model = doggo_discrete_model(sim.plant_mut(), dt, *amps_per_nm);
                sim.plant_mut().set_state(&saved);
                Some((model.ad, model.bd))
            }
        }
    }

    /// Why `push` cannot act on this robot, if it cannot.
    pub(crate) fn cannot_push(&self) -> Option<&'static str> {
        match self {
            Machine::File(f) if f.tilt().is_none() => Some(
                "push acts on the link of the tilt channel's state, and the robot file names                  no [safety] tilt_channel measuring a joint",
            ),
            _ => None,
        }
    }

    /// A horizontal impulse (N·s) along +x at the body's centre of mass (a robot file: at the
    /// link its tilt channel's joint carries), felt over the next physics step.
    pub(crate) fn push(&mut self, impulse: f64) -> Result<(), SimError> {
        match self {
            Machine::Bbot { sim, .. } => {
                sim.plant_mut().push(impulse);
                Ok(())
            }
            Machine::Doggo { sim, .. } => {
                let world = sim.plant_mut().world_mut();
                let body = world.link("body")?;
                // A force over exactly one physics step: the world clears forces after a step.
                let force = impulse / world.dt();
                world
                    .body_mut(body)
                    .add_force(Vector::new(force as Real, 0.0, 0.0), true);
                Ok(())
            }
            Machine::File(f) => {
                if let Some(state) = f.tilt() {
                    f.sim_mut().plant_mut().push(state, impulse);
                }
                Ok(())
            }
        }
    }
}

/// How far (relative, at least absolute) a state read back may be from the one set: rapier3d
/// computes in single precision (ε ≈ 1.2e-7), and a state goes through a few operations.
pub(crate) const STATE_TOLERANCE: f64 = 1e-6;

/// Bbot's tilt limit (rad): beyond it the robot cannot recover (`robots/bbot.toml`).
pub(crate) const BBOT_TILT_LIMIT: f64 = 0.6;
/// Doggo's tilt limit (rad, `robots/doggo.toml`).
pub(crate) const DOGGO_TILT_LIMIT: f64 = 0.4;

/// Doggo's state from a vector in [`DOGGO_STATES`] order.
pub(crate) fn doggo_state(x: &[f64]) -> DoggoState {
    DoggoState {
        theta: [x[0], x[1]],
        phi: x[2],
        theta_rate: [x[3], x[4]],
        phi_rate: x[5],
    }
}

fn owned(names: &[&str]) -> Vec<String> {
    names.iter().map(|n| (*n).to_string()).collect()
}

fn restore_bbot(b: &mut Bbot, saved: &BbotPlanarState, volts: [f64; 2]) {
    b.plant_mut().set_planar_state(saved);
    for (m, v) in b.plant_mut().motors_mut().iter_mut().zip(volts) {
        m.set_voltage(v);
    }
}
