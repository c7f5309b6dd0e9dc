//! The movable joints of a fixed-root multibody as generalized coordinates: each joint's
//! position and rate read from, and written to, the multibody itself.
//!
//! Reading the generalized coordinates (not the links' poses) matters: rapier writes the links'
//! velocities back from the generalized velocities before each solver substep but not after the
//! last, so body rates lag one substep (read through them, one physics step of Doggo's leg showed
//! a growth rate 6.6 % low: 65.5 against the free triple pendulum's 70.05 1/s). A continuous
//! joint's coordinate is not wrapped, so a wheel's angle accumulates.

use rapier3d::math::Real;
use rapier3d::prelude::{JointAxesMask, Multibody, MultibodyJointHandle};

use crate::robot_world::{JointRef, RobotWorld, RotaryJoint};
use crate::{Result, SimError};

/// One movable joint of the multibody.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Dof {
    /// The joint in the world (frames, bodies, URDF limits).
    pub joint: RotaryJoint,
    /// Whether the joint slides (m) rather than turns (rad).
    pub prismatic: bool,
    /// The joint's own handle: its link and its offset in the generalized vectors are looked up
    /// through it on every access, because rapier renumbers them when the fixed root's free
    /// joint is dropped (6 degrees of freedom at insertion, none after the first update).
    handle: MultibodyJointHandle,
    axis: usize,
}

/// Every movable joint of one multibody, by URDF name.
#[derive(Clone, Debug)]
pub(crate) struct Dofs {
    handle: MultibodyJointHandle,
    list: Vec<(String, Dof)>,
}

impl Dofs {
    /// The joints called `names` (each revolute, continuous or prismatic) of `world`'s multibody.
    pub fn new(world: &RobotWorld, names: &[String]) -> Result<Self> {
        let mut list = Vec::with_capacity(names.len());
        let mut root = None;
        for name in names {
            let joint = world.movable_joint(name)?;
            let JointRef::Multibody(handle) = joint.handle else {
                return Err(not_multibody(world, name));
            };
            let (multibody, link) = world
                .physics
                .multibody_joints
                .get(handle)
                .ok_or_else(|| not_multibody(world, name))?;
            let l = multibody
                .link(link)
                .ok_or_else(|| not_multibody(world, name))?;
            let free = !l.joint.data.locked_axes.bits() & JointAxesMask::all().bits();
            let prismatic =
                world.description().find_joint(name)?.joint_type == urdf_rs::JointType::Prismatic;
            let dof = Dof {
                joint,
                prismatic,
                handle,
                axis: free.trailing_zeros() as usize,
            };
            root.get_or_insert(handle);
            list.push((name.clone(), dof));
        }
        let handle = root.ok_or_else(|| SimError::RobotFile {
            file: world.description().file.clone(),
            message: "the robot has no movable joint".into(),
        })?;
        Ok(Self { handle, list })
    }

    /// Joint `i`, in the order given to [`Self::new`].
    pub fn at(&self, i: usize) -> &Dof {
        &self.list[i].1
    }

    /// Every joint, in the order given to [`Self::new`].
    pub fn iter(&self) -> impl Iterator<Item = &Dof> {
        self.list.iter().map(|(_, d)| d)
    }

    /// The multibody link of `dof`.
    fn link<'w>(world: &'w RobotWorld, dof: &Dof) -> Option<(&'w Multibody, usize)> {
        let (multibody, id) = world.physics.multibody_joints.get(dof.handle)?;
        Some((multibody, multibody.link(id)?.assembly_id()))
    }

    /// Position of `dof` (rad or m).
    pub fn position(&self, world: &RobotWorld, dof: &Dof) -> f64 {
        world
            .physics
            .multibody_joints
            .get(dof.handle)
            .and_then(|(m, id)| m.link(id))
            .map_or(0.0, |l| l.joint.coords()[dof.axis] as f64)
    }

    /// Rate of `dof` (rad/s or m/s).
    pub fn velocity(&self, world: &RobotWorld, dof: &Dof) -> f64 {
        Self::link(world, dof)
            .and_then(|(m, i)| m.generalized_velocity().get(i).copied())
            .map_or(0.0, |v| v as f64)
    }

    /// Sets every joint's position and rate (in [`Self::iter`] order) and places the links.
    pub fn set(&self, world: &mut RobotWorld, q: &[f64], qd: &[f64]) {
        let now: Vec<f64> = self.iter().map(|d| self.position(world, d)).collect();
        let physics = &mut world.physics;
        for (i, (_, dof)) in self.list.iter().enumerate() {
            let Some((multibody, id)) = physics.multibody_joints.get_mut(dof.handle) else {
                continue;
            };
            let Some(link) = multibody.link_mut(id) else {
                continue;
            };
            link.joint.apply_displacement(&[(q[i] - now[i]) as Real]);
            let index = link.assembly_id();
            if let Some(v) = multibody.generalized_velocity_mut().get_mut(index) {
                *v = qd[i] as Real;
            }
        }
        let Some((multibody, _)) = physics.multibody_joints.get_mut(self.handle) else {
            return;
        };
        multibody.forward_kinematics(&physics.bodies, false);
        multibody.update_rigid_bodies(&mut physics.bodies, false);
    }
}

fn not_multibody(world: &RobotWorld, joint: &str) -> SimError {
    SimError::RobotFile {
        file: world.description().file.clone(),
        message: format!("joint `{joint}` is not part of the robot's articulated chain"),
    }
}
