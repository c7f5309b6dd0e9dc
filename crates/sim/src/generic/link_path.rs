//! A link's pitch on a fixed-base planar chain: every joint from the root to the link turns about
//! the y axis, so the link's pitch is the sum of their coordinates (each with its axis's sign)
//! and of the origins' pitch offsets. A robot file may take that pitch as a state (Doggo's body
//! angle φ from motion capture) in place of the one joint on the path that no state names (the
//! passive foot): setting the state then solves for that joint.

use rapier3d::prelude::RigidBodyHandle;
use upright_robot::RobotConfig;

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
    /// The path to the link `config`'s link states name, if any ([`upright_robot::link_chain`],
    /// the chain the file's checker accepted); `joint_index` gives a movable joint's index
    /// among the plant's joints.
    pub fn of(
        config: &RobotConfig,
        world: &RobotWorld,
        joint_index: &dyn Fn(&str) -> Option<usize>,
    ) -> Result<Option<Self>> {
        let Some(link) = config.states.iter().find_map(|s| s.link.clone()) else {
            return Ok(None);
        };
        let fail = |message: String| SimError::RobotFile {
            file: world.description().file.clone(),
            message,
        };
        let chain =
            upright_robot::link_chain(config, &world.description().robot, &link).map_err(&fail)?;
        let index = |name: &str| {
            joint_index(name).ok_or_else(|| fail(format!("`{name}` is not a movable joint")))
        };
        let joints = chain
            .joints
            .iter()
            .map(|j| Ok((index(j.name)?, j.sign)))
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(Self {
            body: world.link(&link)?,
            joints,
            solved: index(chain.solved)?,
            offset: chain.offset,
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
