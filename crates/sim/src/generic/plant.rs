//! The physics of a robot file: its URDF as a fixed-root multibody or a floating base on wheels,
//! a motor on each actuated joint, and the state vector the file declares by name.

use rapier3d::math::{Real, Vector};
use rapier3d::prelude::RigidBodyHandle;
use upright_robot::{Base, Quantity, RobotConfig};

use super::dof::Dofs;
use super::link_path::LinkPath;
use super::motor::{LinearDrive, Motor};
use super::wheels::Wheels;
use crate::effects::{ComOffset, Friction};
use crate::robot_world::{
    body_rate, pitch_of, RobotWorld, RotaryJoint, WorldOptions, WorldSnapshot,
};
use crate::urdf_model::RobotDescription;
use crate::{Result, SimError};

/// What one entry of the state vector reads.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Slot {
    /// Mean position of the plant's joints `i…` (one joint, or wheels driven together).
    Position(Vec<usize>),
    /// Mean rate of the joints.
    Velocity(Vec<usize>),
    /// Pitch of the floating base (rad).
    Pitch,
    /// Pitch rate of the floating base (rad/s).
    PitchRate,
    /// Mean voltage of the actuators' motors.
    Voltage(Vec<usize>),
}

/// What one entry of the state vector is to a continuous model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    /// A position (a joint's, or the base's pitch): its rate is a function of the velocities.
    Position,
    /// A velocity: its rate is the mechanics' acceleration.
    Velocity,
    /// The internal state of the actuators listed (their motors' voltage).
    Internal(Vec<usize>),
}

/// How the plant's joints are generalized coordinates.
enum Frame {
    /// A fixed-root multibody: each joint's coordinate read from the multibody.
    Chain(Dofs),
    /// A floating base on wheels: its pitch, and each wheel's angle relative to it.
    Wheeled(Wheels),
}

/// A robot built from its files.
pub struct FilePlant {
    world: RobotWorld,
    /// The URDF's root link (the floating base's body).
    root: String,
    frame: Frame,
    joint_names: Vec<String>,
    slots: Vec<Slot>,
    /// Per actuator: the joint it drives (index into the joints) and its motor.
    motors: Vec<(usize, Motor)>,
    command: Option<Vec<f64>>,
    push: Option<(RigidBodyHandle, f64)>,
    /// Per gyro sensor (by sensor index): the link's body and the axis it reads.
    gyros: Vec<Option<(RigidBodyHandle, usize)>>,
    /// On a fixed base, the chain to the link whose pitch is a state.
    link_path: Option<LinkPath>,
    /// Per actuator: friction on its joint (empty: none), [`Self::set_friction`].
    friction: Vec<Option<Friction>>,
}

impl FilePlant {
    /// Builds the robot `config` describes from the URDF it names, at rest in the URDF's zero
    /// configuration (a floating base settled upright onto its wheels); `dt` is the physics
    /// step (s).
    pub fn new(config: &RobotConfig, dt: f64) -> Result<Self> {
        Self::new_until(config, dt, &|| false)
    }

    /// [`Self::new`], giving up with [`SimError::Stopped`] once `stop` answers true: it is asked
    /// before every physics step of a floating base's settling, the one long part of building.
    pub fn new_until(config: &RobotConfig, dt: f64, stop: &dyn Fn() -> bool) -> Result<Self> {
        let urdf = config.urdf_path().ok_or_else(|| SimError::RobotFile {
            file: config.dir.clone(),
            message: format!("robot `{}` names no `urdf`", config.name),
        })?;
        let mut description = RobotDescription::load(&urdf)?;
        let floating = config.base == Base::Floating;
        if let Some([x, y, z]) = config.sim.com_offset {
            // The body whose tilt is watched (on a fixed base the root is the world, massless),
            // else the root link.
            let tilted = super::sim::tilt_state(config)
                .and_then(|t| config.states.get(t))
                .and_then(|s| s.link.clone());
            let root = upright_robot::root_link(&description.robot)
                .unwrap_or_default()
                .to_string();
            ComOffset { x, y, z }.apply(&mut description, &tilted.unwrap_or(root))?;
        }
        let joint_names: Vec<String> = description
            .robot
            .joints
            .iter()
            .filter(|j| description.require_one_dof(&j.name).is_ok())
            .map(|j| j.name.clone())
            .collect();
        let options = WorldOptions {
            fixed_root: !floating,
            multibody: !floating,
            ground: floating,
            ..WorldOptions::default()
        };
        let mut world = RobotWorld::build(description, options, dt)?;
        let frame = if floating {
            Frame::Wheeled(Wheels::new(&mut world, &joint_names, stop)?)
        } else {
            Frame::Chain(Dofs::new(&world, &joint_names)?)
        };
        let joint_index = |name: &str| joint_names.iter().position(|n| n == name);
        let slots = slots_of(config, &joint_index)?;
        let link_path = match frame {
            Frame::Chain(_) => LinkPath::of(config, &world, &joint_index)?,
            Frame::Wheeled(_) => None,
        };
        let motors = config
            .actuators
            .iter()
            .map(|a| {
                let name = a.joint.as_deref().unwrap_or_default();
                let i = joint_index(name).ok_or_else(|| SimError::UnknownJoint {
                    file: urdf.clone(),
                    joint: name.to_string(),
                })?;
                let prismatic = matches!(&frame, Frame::Chain(d) if d.at(i).prismatic);
                Ok((i, Motor::new(a, prismatic)?))
            })
            .collect::<Result<Vec<_>>>()?;
        let gyros = config
            .sensors
            .iter()
            .map(|s| match (&s.link, s.gyro_axis) {
                (Some(link), Some(axis)) => Ok(Some((world.link(link)?, axis.index()))),
                _ => Ok(None),
            })
            .collect::<Result<Vec<_>>>()?;
        let root = upright_robot::root_link(&world.description().robot)
            .unwrap_or_default()
            .to_string();
        Ok(Self {
            world,
            root,
            frame,
            joint_names,
            slots,
            motors,
            command: None,
            push: None,
            gyros,
            link_path,
            friction: Vec::new(),
        })
    }

    /// The URDF's root link.
    pub fn root_link(&self) -> &str {
        &self.root
    }

    /// The physics world.
    pub fn world(&self) -> &RobotWorld {
        &self.world
    }

    /// The physics world, mutably (gravity, solver settings).
    pub(crate) fn world_mut(&mut self) -> &mut RobotWorld {
        &mut self.world
    }

    /// The movable joints, in URDF order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The true state, in the order of the file's `[[states]]`.
    pub fn state(&self) -> Vec<f64> {
        self.slots.iter().map(|slot| self.read(slot)).collect()
    }

    /// What gyro sensor `sensor` reads (rad/s), `None` for a sensor that measures a state.
    pub fn gyro(&self, sensor: usize) -> Option<f64> {
        let (body, axis) = (*self.gyros.get(sensor)?)?;
        Some(body_rate(self.world.body(body))[axis])
    }

    /// Joint `name`'s position (rad, or m) and rate, as its own encoder reads them (a wheel's
    /// relative to the base); `None` for a joint the plant does not move.
    pub fn joint_motion(&self, name: &str) -> Option<(f64, f64)> {
        let j = self.joint_names.iter().position(|n| n == name)?;
        Some((self.position(j), self.velocity(j)))
    }

    /// Link `name`'s pitch (rad) and angular rate about its own x, y and z axes (rad/s): what
    /// an IMU fixed to it reads. `None`: no such link.
    pub fn link_motion(&self, name: &str) -> Option<(f64, [f64; 3])> {
        let body = self.world.body(self.world.link(name).ok()?);
        Some((pitch_of(body.rotation()), body_rate(body)))
    }

    fn read(&self, slot: &Slot) -> f64 {
        let mean = |list: &[usize], f: &dyn Fn(usize) -> f64| {
            list.iter().map(|&i| f(i)).sum::<f64>() / list.len().max(1) as f64
        };
        match slot {
            Slot::Position(js) => mean(js, &|j| self.position(j)),
            Slot::Velocity(js) => mean(js, &|j| self.velocity(j)),
            Slot::Voltage(a) => mean(a, &|i| self.motors[i].1.voltage()),
            Slot::Pitch => match (&self.frame, &self.link_path) {
                (Frame::Wheeled(w), _) => w.pitch(&self.world),
                (Frame::Chain(_), Some(path)) => path.pitch(&|j| self.position(j), true),
                (Frame::Chain(_), None) => 0.0,
            },
            Slot::PitchRate => match (&self.frame, &self.link_path) {
                (Frame::Wheeled(w), _) => w.pitch_rate(&self.world),
                (Frame::Chain(_), Some(path)) => path.pitch(&|j| self.velocity(j), false),
                (Frame::Chain(_), None) => 0.0,
            },
        }
    }

    fn position(&self, j: usize) -> f64 {
        match &self.frame {
            Frame::Chain(d) => d.position(&self.world, d.at(j)),
            Frame::Wheeled(w) => w.position(j),
        }
    }

    fn velocity(&self, j: usize) -> f64 {
        match &self.frame {
            Frame::Chain(d) => d.velocity(&self.world, d.at(j)),
            Frame::Wheeled(w) => w.velocity(&self.world, j),
        }
    }

    fn joint(&self, j: usize) -> RotaryJoint {
        match &self.frame {
            Frame::Chain(d) => d.at(j).joint,
            Frame::Wheeled(w) => *w.joint(j),
        }
    }

    /// Sets the state (in `[[states]]` order); joints the states do not name keep theirs.
    pub fn set_state(&mut self, x: &[f64]) {
        let n = self.joint_names.len();
        let mut q: Vec<f64> = (0..n).map(|j| self.position(j)).collect();
        let mut qd: Vec<f64> = (0..n).map(|j| self.velocity(j)).collect();
        let mut pitch = [self.read(&Slot::Pitch), self.read(&Slot::PitchRate)];
        for (slot, &v) in self.slots.iter().zip(x) {
            match slot {
                Slot::Position(js) => js.iter().for_each(|&j| q[j] = v),
                Slot::Velocity(js) => js.iter().for_each(|&j| qd[j] = v),
                Slot::Pitch => pitch[0] = v,
                Slot::PitchRate => pitch[1] = v,
                Slot::Voltage(a) => a.iter().for_each(|&i| self.motors[i].1.set_voltage(v)),
            }
        }
        if let Some(path) = &self.link_path {
            q[path.solved] = path.solve(&q, pitch[0], true);
            qd[path.solved] = path.solve(&qd, pitch[1], false);
        }
        match &mut self.frame {
            Frame::Chain(d) => d.set(&mut self.world, &q, &qd),
            Frame::Wheeled(w) => w.place(&mut self.world, pitch, &q, &qd),
        }
    }

    /// Latches one command per actuator (actuator units) until the next call; `None` turns
    /// every motor off (the joints turn freely).
    pub fn latch(&mut self, command: Option<&[f64]>) {
        self.command = command.map(<[f64]>::to_vec);
    }

    /// Makes every motor take its command as the drive's whole current, without the file's
    /// `hold_current` (an emulated drive, whose backend has added it already).
    pub fn clear_hold_currents(&mut self) {
        self.motors.iter_mut().for_each(|(_, m)| m.clear_hold());
    }

    /// The effort each actuator applied over the last physics step (N·m or N).
    pub fn applied_effort(&self) -> Vec<f64> {
        self.motors.iter().map(|(_, m)| m.last_effort()).collect()
    }

    /// Pushes horizontally (+x) with `impulse` N·s, spread over the next physics step, the link
    /// state `state` belongs to: the child of its joint, or the floating base.
    pub fn push(&mut self, state: usize, impulse: f64) {
        let body = match (self.slots.get(state), &self.frame) {
            (Some(Slot::Position(js) | Slot::Velocity(js)), _) if !js.is_empty() => {
                Some(self.joint(js[0]).child)
            }
            (Some(Slot::Pitch | Slot::PitchRate), Frame::Wheeled(w)) => Some(w.base()),
            (Some(Slot::Pitch | Slot::PitchRate), Frame::Chain(_)) => {
                self.link_path.as_ref().map(|p| p.body)
            }
            _ => None,
        };
        if let Some(body) = body {
            self.push = Some((body, impulse));
        }
    }

    /// Applies every motor's effort (and a pending push) and advances the physics by its step.
    pub fn substep(&mut self) {
        let dt = self.world.dt();
        let implicit = matches!(self.frame, Frame::Wheeled(_));
        for i in 0..self.motors.len() {
            let j = self.motors[i].0;
            let joint = self.joint(j);
            let rate = self.velocity(j);
            let command = self.command.as_ref().map(|c| c[i]);
            let prismatic = matches!(&self.frame, Frame::Chain(d) if d.at(j).prismatic);
            let f = self.friction.get(i).copied().flatten();
            let friction = |rate: f64| f.map_or(0.0, |f| f.torque(rate));
            let motor = &mut self.motors[i].1;
            match implicit
                .then(|| motor.implicit(command, rate, dt))
                .flatten()
            {
                Some(Some(drive)) => {
                    let cap = joint.limits.effort;
                    self.world
                        .set_dc_motor(&joint, drive.free_speed, drive.damping, cap);
                    self.apply_friction(&joint, friction(rate));
                }
                Some(None) => {
                    self.world.release_motor(&joint);
                    self.apply_friction(&joint, friction(rate));
                }
                None if prismatic => {
                    let effort = motor.effort(command, rate, dt) + friction(rate);
                    self.world.apply_joint_force(&joint, effort);
                }
                None => {
                    let effort = motor.effort(command, rate, dt) + friction(rate);
                    self.world.apply_joint_torque(&joint, effort);
                }
            }
        }
        if let Some((body, impulse)) = self.push.take() {
            let force = Vector::new((impulse / dt) as Real, 0.0, 0.0);
            self.world.body_mut(body).add_force(force, true);
        }
        self.world.step();
        if let Frame::Wheeled(w) = &mut self.frame {
            w.track(&self.world);
        }
    }

    /// Friction on each actuator's joint (one entry per actuator; `None`: none): a torque (or
    /// force) against the joint's rate on top of the motor's, every physics step.
    pub fn set_friction(&mut self, friction: &[Option<Friction>]) {
        self.friction = friction.to_vec();
    }

    /// Friction beside rapier's implicit motor, as an explicit torque (none: nothing applied,
    /// so a run without friction is the same bit for bit).
    fn apply_friction(&mut self, joint: &RotaryJoint, torque: f64) {
        if torque != 0.0 {
            self.world.apply_joint_torque(joint, torque);
        }
    }

    /// Sets the physics step (s).
    pub fn set_physics_dt(&mut self, dt: f64) {
        self.world.physics.integration_parameters.dt = dt as Real;
    }

    /// Turns gravity off.
    pub fn without_gravity(&mut self) {
        self.world.physics.gravity = Vector::ZERO;
    }

    /// What each entry of the state vector is, in `[[states]]` order.
    pub(crate) fn roles(&self) -> Vec<Role> {
        let role = |slot: &Slot| match slot {
            Slot::Position(_) | Slot::Pitch => Role::Position,
            Slot::Velocity(_) | Slot::PitchRate => Role::Velocity,
            Slot::Voltage(a) => Role::Internal(a.clone()),
        };
        self.slots.iter().map(role).collect()
    }

    /// The rate of each position entry of the state vector as the velocities now give it (0 for
    /// the other entries): each joint position's mean joint rate, the pitch's pitch rate.
    pub(crate) fn position_rates(&self) -> Vec<f64> {
        let rate = |slot: &Slot| match slot {
            Slot::Position(js) => self.read(&Slot::Velocity(js.clone())),
            Slot::Pitch => self.read(&Slot::PitchRate),
            _ => 0.0,
        };
        self.slots.iter().map(rate).collect()
    }

    /// For each entry of the state vector, the entry that is its rate, if there is one: a
    /// joint position's velocity of the same joints, the pitch's pitch rate.
    pub(crate) fn rate_entries(&self) -> Vec<Option<usize>> {
        let rate = |slot: &Slot| match slot {
            Slot::Position(js) => Some(Slot::Velocity(js.clone())),
            Slot::Pitch => Some(Slot::PitchRate),
            _ => None,
        };
        self.slots
            .iter()
            .map(|s| rate(s).and_then(|r| self.slots.iter().position(|t| *t == r)))
            .collect()
    }

    /// The rate of each actuator's joint now (rad/s or m/s).
    pub(crate) fn actuator_rates(&self) -> Vec<f64> {
        self.motors.iter().map(|&(j, _)| self.velocity(j)).collect()
    }

    /// The effort each actuator's motor holds its joint with under a zero command (N·m or N):
    /// the file's `hold_current` through its drive.
    pub(crate) fn hold_efforts(&self) -> Vec<f64> {
        self.motors.iter().map(|(_, m)| m.hold_effort()).collect()
    }

    /// Each actuator's motor about rest, linearized.
    pub(crate) fn linear_drives(&self) -> Vec<LinearDrive> {
        self.motors.iter().map(|(_, m)| m.linear()).collect()
    }

    /// Whether a motor runs as rapier's implicit joint motor, solved inside the physics step:
    /// then a sampled period holds the solver's discretization of the motor's damping rather
    /// than the motor's own (see [`super::design_model`]).
    pub(crate) fn runs_motors_implicitly(&self) -> bool {
        matches!(self.frame, Frame::Wheeled(_))
            && self.motors.iter().any(|(_, m)| m.has_implicit_form())
    }

    /// One physics step with `efforts` (one per actuator, N·m or N) applied on the actuators'
    /// joints as explicit efforts and every motor off: the mechanics alone.
    pub(crate) fn step_with_efforts(&mut self, efforts: &[f64]) {
        for (i, &effort) in efforts.iter().enumerate() {
            let j = self.motors[i].0;
            let joint = self.joint(j);
            self.world.release_motor(&joint);
            match &self.frame {
                Frame::Chain(d) if d.at(j).prismatic => {
                    self.world.apply_joint_force(&joint, effort);
                }
                _ => self.world.apply_joint_torque(&joint, effort),
            }
        }
        self.world.step();
        if let Frame::Wheeled(w) = &mut self.frame {
            w.track(&self.world);
        }
    }

    /// Whether the physics produced a non-finite state.
    pub fn diverged(&self) -> bool {
        self.world.diverged()
    }

    /// The physics as it is now (bodies, joints, contacts), to [`Self::restore`].
    pub(crate) fn snapshot(&self) -> WorldSnapshot {
        self.world.snapshot()
    }

    /// Returns the physics to `snapshot`, and the state vector with it.
    pub(crate) fn restore(&mut self, snapshot: &WorldSnapshot, state: &[f64]) {
        self.world.restore(snapshot);
        self.set_state(state);
    }
}

/// The slot of each `[[states]]` entry (upright-robot has checked names and coverage).
fn slots_of(
    config: &RobotConfig,
    joint_index: &dyn Fn(&str) -> Option<usize>,
) -> Result<Vec<Slot>> {
    let urdf = config.urdf_path().unwrap_or_default();
    config
        .states
        .iter()
        .map(|s| {
            let unknown = |name: &str| SimError::RobotFile {
                file: urdf.to_path_buf(),
                message: format!("state `{}`: `{name}` is not a movable joint", s.name),
            };
            match s.quantity {
                Quantity::Position | Quantity::Velocity if s.link.is_some() => {
                    Ok(if s.quantity == Quantity::Position {
                        Slot::Pitch
                    } else {
                        Slot::PitchRate
                    })
                }
                Quantity::Position | Quantity::Velocity => {
                    let joints = s
                        .joint_names()
                        .into_iter()
                        .map(|name| joint_index(name).ok_or_else(|| unknown(name)))
                        .collect::<Result<Vec<_>>>()?;
                    Ok(if s.quantity == Quantity::Position {
                        Slot::Position(joints)
                    } else {
                        Slot::Velocity(joints)
                    })
                }
                Quantity::Voltage => {
                    let actuators = s
                        .actuator_names()
                        .into_iter()
                        .map(|name| {
                            let a = config.actuators.iter().position(|a| a.name == name);
                            a.ok_or_else(|| unknown(name))
                        })
                        .collect::<Result<Vec<_>>>()?;
                    Ok(Slot::Voltage(actuators))
                }
            }
        })
        .collect()
}
