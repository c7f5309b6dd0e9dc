//! What a caller changes of a robot file's simulation beyond the file's `[sim]` table, before
//! the first step: each actuator's input effects, each sensor's effects, the physics step, the
//! joints' friction and gravity (a robot lying on a stand). The file describes the robot; these
//! are the experiment run on it (a Python user's `deadband=`, `sensor_noise=`, `friction=`).

use nalgebra::{DMatrix, DVector};
use upright_robot::RobotConfig;

use super::{channel_spec, RobotSim};
use crate::effects::Friction;
use crate::generic::plant::{FilePlant, Role};
use crate::input_chain::{InputChain, InputEffects};
use crate::sensor_channel::{SensorChannel, SensorEffects};
use crate::timing::Timing;
use crate::Result;

/// Gauss-Newton steps of [`RobotSim::holding_commands`] (the accelerations are nearly linear
/// in the efforts: three leave the f32 round-off).
const HOLD_ITERATIONS: usize = 4;
/// Effort step (N·m or N) of its slopes.
const HOLD_STEP: f64 = 1e-3;

impl RobotSim {
    /// Replaces each actuator's input effects (one entry per actuator, in `[[actuators]]`
    /// order; a missing entry keeps the actuator's chain). The chains start at rest.
    pub fn set_input_effects(&mut self, effects: &[InputEffects]) -> Result<()> {
        let dt = self.timing.control_period;
        for (chain, e) in self.inputs.iter_mut().zip(effects) {
            *chain = InputChain::new(e, dt)?;
        }
        Ok(())
    }

    /// Adds `extra[i]` to sensor `i`'s effects as `config` (the file this simulation was built
    /// from) gives them, an effect of `extra` replacing the file's of the same kind; the
    /// channels start again from their seeds and sample the present state. Call before the
    /// first step.
    pub fn add_sensor_effects(
        &mut self,
        config: &RobotConfig,
        extra: &[SensorEffects],
    ) -> Result<()> {
        for (i, (s, e)) in config.sensors.iter().zip(extra).enumerate() {
            let mut spec = channel_spec(config, s, &self.timing);
            let on = &mut spec.effects;
            on.bias = e.bias.or(on.bias);
            on.noise = e.noise.or(on.noise);
            on.spikes = e.spikes.or(on.spikes);
            on.quantization = e.quantization.or(on.quantization);
            on.transport = e.transport.or(on.transport);
            if let Some(channel) = self.channels.get_mut(i) {
                *channel = SensorChannel::new(spec, config.sim.seed, i as u64)?;
            }
        }
        self.sample_sensors();
        Ok(())
    }

    /// Cuts each control period into physics steps no longer than `max_dt` (s) instead of the
    /// default 1 ms. Call before the first step.
    pub fn set_max_physics_dt(&mut self, config: &RobotConfig, max_dt: f64) -> Result<()> {
        self.timing = Timing::new(*config.loop_.rate_hz.get_ref(), max_dt)?;
        let dt = self.timing.physics_dt;
        self.plant.set_physics_dt(dt);
        if let Some(nominal) = &mut self.nominal {
            nominal.set_physics_dt(dt);
        }
        Ok(())
    }

    /// Friction on each actuator's joint (one entry per actuator; `None`: none), in the
    /// simulated robot only: the design model is the robot as its files describe it.
    pub fn set_friction(&mut self, friction: &[Option<Friction>]) {
        self.plant.set_friction(friction);
    }

    /// Turns gravity off (a robot lying on its side on a stand: the motors move the joints
    /// against inertia alone), in the simulated robot and its design model.
    pub fn without_gravity(&mut self) {
        self.plant.without_gravity();
        if let Some(nominal) = &mut self.nominal {
            nominal.without_gravity();
        }
    }

    /// The command (actuator units) each actuator must give, its motor otherwise idle, to hold
    /// the robot at rest in the zero state: the efforts that zero the velocities' accelerations
    /// over a physics step, by least squares (more accelerations than actuators: the residual
    /// is zero only where the posture is an equilibrium at all), through each motor's linear
    /// model. What a file's `hold_current` gives, solved on the physics instead of written.
    /// The plant is left as it was.
    pub fn holding_commands(&mut self) -> Vec<f64> {
        let plant = &mut self.plant;
        let before = plant.state();
        let rest = plant.snapshot();
        let actuators = self.input_map.len();
        let mut effort = vec![0.0; actuators];
        for _ in 0..HOLD_ITERATIONS {
            let base = rest_accelerations(plant, &rest, &effort);
            let slope = DMatrix::from_fn(base.len(), actuators, |i, j| {
                let mut probe = effort.clone();
                probe[j] += HOLD_STEP;
                (rest_accelerations(plant, &rest, &probe)[i] - base[i]) / HOLD_STEP
            });
            let rhs = -DVector::from_vec(base);
            let Some(step) = (slope.transpose() * &slope)
                .try_inverse()
                .map(|inv| inv * slope.transpose() * rhs)
            else {
                break;
            };
            effort
                .iter_mut()
                .zip(step.iter())
                .for_each(|(e, s)| *e += s);
        }
        plant.restore(&rest, &before);
        plant.latch(None);
        plant
            .linear_drives()
            .iter()
            .zip(effort)
            .map(|(d, e)| {
                if d.per_command != 0.0 {
                    e / d.per_command
                } else {
                    0.0
                }
            })
            .collect()
    }
}

/// The velocity entries' accelerations over one physics step from rest in the zero state with
/// `efforts` on the actuators' joints and the motors off.
fn rest_accelerations(
    plant: &mut FilePlant,
    rest: &crate::robot_world::WorldSnapshot,
    efforts: &[f64],
) -> Vec<f64> {
    let roles = plant.roles();
    plant.restore(rest, &vec![0.0; roles.len()]);
    let start = plant.state();
    plant.step_with_efforts(efforts);
    let dt = plant.world().dt();
    let end = plant.state();
    roles
        .iter()
        .enumerate()
        .filter(|(_, r)| **r == Role::Velocity)
        .map(|(i, _)| (end[i] - start[i]) / dt)
        .collect()
}
