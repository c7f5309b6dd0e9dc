//! A link's pitch on a fixed-base planar chain: every joint from the root to the link turns about
//! the y axis, so the link's pitch is the sum of their coordinates (each with its axis's sign)
//! and of the origins' pitch offsets. A robot file may take that pitch as a state (Doggo's body
//! angle φ from motion capture) in place of the one joint on the path that no state names (the
//! passive foot): setting the state then solves for that joint.

use rapier3d::prelude::RigidBodyHandle;
use upright_robot::{Quantity, RobotConfig};

use crate::robot_world::RobotWorld;
use crate::{Result, SimError};

/// The chain from the root to a link.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LinkPath {
    /// The link's body (pushed when its state is).
    pub body: RigidBodyHandle,
    /// Each movable joint on the path: its index among the plant's joints and its axis's sign.
    pub joints: Vec<(usize, f64)>,
    /// The joint the pitch determines (index among the plant's joints).
    pub solved: usize,
    /// Sum of the path's origin pitch offsets (rad).
    pub offset: f64,
}

impl LinkPath {
    /// The path to the link `config`'s link states name, if any; `joint_index` gives a movable
    /// joint's index among the plant's joints.
    pub fn of(
        config: &RobotConfig,
        world: &RobotWorld,
        joint_index: &dyn Fn(&str) -> Option<usize>,
    ) -> Result<Option<Self>> {
        let Some(link) = config.states.iter().find_map(|s| s.link.clone()) else {
            return Ok(None);
        };
        let robot = &world.description().robot;
        let fail = |message: String| SimError::RobotFile {
            file: world.description().file.clone(),
            message,
        };
        let (mut joints, mut offset, mut at) = (Vec::new(), 0.0, link.clone());
        while let Some(j) = robot.joints.iter().find(|j| j.child.link == at) {
            let [roll, pitch, yaw] = j.origin.rpy.0;
            let axis = j.axis.xyz.0;
            let planar = roll.abs() < 1e-9 && yaw.abs() < 1e-9;
            if !planar {
                return Err(fail(format!(
                    "link `{link}`: joint `{}` turns its origin out of the x-z plane",
                    j.name
                )));
            }
            offset += pitch;
            if let Some(i) = joint_index(&j.name) {
                if axis[0].abs() > 1e-9 || axis[2].abs() > 1e-9 {
                    return Err(fail(format!(
                        "link `{link}`: joint `{}` does not turn about y",
                        j.name
                    )));
                }
                joints.push((i, axis[1].signum()));
            }
            at = j.parent.link.clone();
        }
        let named = |i: usize| {
            config.states.iter().any(|s| {
                s.quantity == Quantity::Position
                    && s.joint_names().iter().any(|n| joint_index(n) == Some(i))
            })
        };
        let free: Vec<usize> = joints
            .iter()
            .map(|&(i, _)| i)
            .filter(|&i| !named(i))
            .collect();
        let [solved] = free[..] else {
            return Err(fail(format!(
                "link `{link}`: its pitch determines one joint of its chain that no state names; \
                 {} are unnamed",
                free.len()
            )));
        };
        Ok(Some(Self {
            body: world.link(&link)?,
            joints,
            solved,
            offset,
        }))
    }

    /// The pitch (rad) for joint coordinates `q`, or the pitch rate for rates.
    pub fn pitch(&self, q: &dyn Fn(usize) -> f64, with_offset: bool) -> f64 {
        let sum: f64 = self.joints.iter().map(|&(i, s)| s * q(i)).sum();
        sum + if with_offset { self.offset } else { 0.0 }
    }

    /// The solved joint's coordinate that gives the link `pitch` with the others at `q`.
    pub fn solve(&self, q: &[f64], pitch: f64, with_offset: bool) -> f64 {
        let sign = self
            .joints
            .iter()
            .find(|&&(i, _)| i == self.solved)
            .map_or(1.0, |&(_, s)| s);
        let others: f64 = self
            .joints
            .iter()
            .filter(|&&(i, _)| i != self.solved)
            .map(|&(i, s)| s * q[i])
            .sum();
        let offset = if with_offset { self.offset } else { 0.0 };
        (pitch - offset - others) / sign
    }
}
