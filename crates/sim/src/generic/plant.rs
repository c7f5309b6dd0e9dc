//! The physics of a robot file: its URDF as a fixed-root multibody, a motor on each actuated
//! joint, and the state vector the file declares by name.

use rapier3d::math::{Real, Vector};
use rapier3d::prelude::RigidBodyHandle;
use upright_robot::{Base, Quantity, RobotConfig};

use super::dof::Dofs;
use super::motor::Motor;
use crate::robot_world::{RobotWorld, WorldOptions};
use crate::urdf_model::RobotDescription;
use crate::{Result, SimError};

/// What one entry of the state vector reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    /// Position of joint `i` of the plant's joints.
    Position(usize),
    /// Rate of joint `i`.
    Velocity(usize),
    /// Voltage of actuator `i`'s motor.
    Voltage(usize),
}

/// A robot built from its files.
pub struct FilePlant {
    world: RobotWorld,
    dofs: Dofs,
    joint_names: Vec<String>,
    slots: Vec<Slot>,
    /// Per actuator: the joint it drives (index into the joints) and its motor.
    motors: Vec<(usize, Motor)>,
    command: Option<Vec<f64>>,
    push: Option<(RigidBodyHandle, f64)>,
}

impl FilePlant {
    /// Builds the robot `config` describes from the URDF it names, at rest in the URDF's zero
    /// configuration; `dt` is the physics step (s).
    pub fn new(config: &RobotConfig, dt: f64) -> Result<Self> {
        let urdf = config.urdf_path().ok_or_else(|| SimError::RobotFile {
            file: config.dir.clone(),
            message: format!("robot `{}` names no `urdf`", config.name),
        })?;
        if config.base == Base::Floating {
            return Err(SimError::RobotFile {
                file: urdf,
                message: "base = \"floating\": robots are simulated from their files with a \
                          fixed base only (a pivot, a rail, a pinned foot); Bbot's wheeled base \
                          has its own plant"
                    .into(),
            });
        }
        let description = RobotDescription::load(&urdf)?;
        let joint_names: Vec<String> = description
            .robot
            .joints
            .iter()
            .filter(|j| description.require_one_dof(&j.name).is_ok())
            .map(|j| j.name.clone())
            .collect();
        let options = WorldOptions {
            fixed_root: true,
            multibody: true,
            ..WorldOptions::default()
        };
        let world = RobotWorld::build(description, options, dt)?;
        let dofs = Dofs::new(&world, &joint_names)?;
        let joint_index = |name: &str| joint_names.iter().position(|n| n == name);
        let slots = slots_of(config, &joint_index, &urdf)?;
        let motors = config
            .actuators
            .iter()
            .map(|a| {
                let name = a.joint.as_deref().unwrap_or_default();
                let i = joint_index(name).ok_or_else(|| SimError::UnknownJoint {
                    file: urdf.clone(),
                    joint: name.to_string(),
                })?;
                let prismatic = dofs.get(name).is_some_and(|d| d.prismatic);
                Ok((i, Motor::new(a, prismatic)?))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            world,
            dofs,
            joint_names,
            slots,
            motors,
            command: None,
            push: None,
        })
    }

    /// The physics world.
    pub fn world(&self) -> &RobotWorld {
        &self.world
    }

    /// The movable joints, in URDF order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The true state, in the order of the file's `[[states]]`.
    pub fn state(&self) -> Vec<f64> {
        self.slots
            .iter()
            .map(|slot| match *slot {
                Slot::Position(j) => self.dofs.position(&self.world, self.dofs.at(j)),
                Slot::Velocity(j) => self.dofs.velocity(&self.world, self.dofs.at(j)),
                Slot::Voltage(a) => self.motors[a].1.voltage(),
            })
            .collect()
    }

    /// Sets the state (in `[[states]]` order); joints the states do not name keep theirs.
    pub fn set_state(&mut self, x: &[f64]) {
        let dofs: Vec<_> = self.dofs.iter().copied().collect();
        let mut q: Vec<f64> = dofs
            .iter()
            .map(|d| self.dofs.position(&self.world, d))
            .collect();
        let mut qd: Vec<f64> = dofs
            .iter()
            .map(|d| self.dofs.velocity(&self.world, d))
            .collect();
        for (slot, &v) in self.slots.iter().zip(x) {
            match *slot {
                Slot::Position(j) => q[j] = v,
                Slot::Velocity(j) => qd[j] = v,
                Slot::Voltage(a) => self.motors[a].1.set_voltage(v),
            }
        }
        self.dofs.set(&mut self.world, &q, &qd);
    }

    /// Latches one command per actuator (actuator units) until the next call; `None` turns
    /// every motor off (the joints turn freely).
    pub fn latch(&mut self, command: Option<&[f64]>) {
        self.command = command.map(<[f64]>::to_vec);
    }

    /// The effort each actuator applied over the last physics step (N·m or N).
    pub fn applied_effort(&self) -> Vec<f64> {
        self.motors.iter().map(|(_, m)| m.last_effort()).collect()
    }

    /// Pushes the link carried by the joint of state `state` horizontally (+x) with `impulse`
    /// N·s, spread over the next physics step.
    pub fn push(&mut self, state: usize, impulse: f64) {
        let joint = match self.slots.get(state) {
            Some(Slot::Position(j) | Slot::Velocity(j)) => *j,
            _ => return,
        };
        if let Some(d) = self.dofs.iter().nth(joint) {
            self.push = Some((d.joint.child, impulse));
        }
    }

    /// Applies every motor's effort (and a pending push) and advances the physics by its step.
    pub fn substep(&mut self) {
        let dt = self.world.dt();
        for (i, (j, motor)) in self.motors.iter_mut().enumerate() {
            let dof = *self.dofs.at(*j);
            let rate = self.dofs.velocity(&self.world, &dof);
            let command = self.command.as_ref().map(|c| c[i]);
            let effort = motor.effort(command, rate, dt);
            if dof.prismatic {
                self.world.apply_joint_force(&dof.joint, effort);
            } else {
                self.world.apply_joint_torque(&dof.joint, effort);
            }
        }
        if let Some((body, impulse)) = self.push.take() {
            let force = Vector::new((impulse / dt) as Real, 0.0, 0.0);
            self.world.body_mut(body).add_force(force, true);
        }
        self.world.step();
    }

    /// Whether the physics produced a non-finite state.
    pub fn diverged(&self) -> bool {
        self.world.diverged()
    }
}

/// The slot of each `[[states]]` entry (upright-robot has checked names and coverage).
fn slots_of(
    config: &RobotConfig,
    joint_index: &dyn Fn(&str) -> Option<usize>,
    urdf: &std::path::Path,
) -> Result<Vec<Slot>> {
    config
        .states
        .iter()
        .map(|s| {
            let unknown = |name: &str| SimError::RobotFile {
                file: urdf.to_path_buf(),
                message: format!("state `{}`: `{name}` is not a movable joint", s.name),
            };
            match s.quantity {
                Quantity::Position | Quantity::Velocity => {
                    let name = s.joint.as_deref().unwrap_or_default();
                    let j = joint_index(name).ok_or_else(|| unknown(name))?;
                    Ok(if s.quantity == Quantity::Position {
                        Slot::Position(j)
                    } else {
                        Slot::Velocity(j)
                    })
                }
                Quantity::Voltage => {
                    let name = s.actuator.as_deref().unwrap_or_default();
                    let a = config.actuators.iter().position(|a| a.name == name);
                    a.map(Slot::Voltage).ok_or_else(|| unknown(name))
                }
            }
        })
        .collect()
}
