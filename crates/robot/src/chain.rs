//! The URDF's kinematic tree as robot files use it: its root link, and the planar chain from the
//! root to a link whose pitch a `[[states]]` entry takes on a fixed base. The file's checker and
//! the simulation read both from here, so they agree on what a link state stands for.

use super::{Quantity, RobotConfig};

/// The link no joint has as its child.
pub fn root_link(robot: &urdf_rs::Robot) -> Option<&str> {
    robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .find(|l| !robot.joints.iter().any(|j| j.child.link == *l))
}

/// A movable joint on the chain to a link, turning about the y axis.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint<'r> {
    /// Its URDF name.
    pub name: &'r str,
    /// Its axis's sign along y (+1 or −1).
    pub sign: f64,
}

/// The planar chain from the root to a link: the link's pitch is its movable joints' signed sum
/// plus `offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkChain<'r> {
    /// The movable joints, from the link toward the root.
    pub joints: Vec<ChainJoint<'r>>,
    /// The one movable joint no position state of the file names: the link's pitch stands for it.
    pub solved: &'r str,
    /// Sum of every joint origin's pitch on the chain (rad).
    pub offset: f64,
}

/// The chain from `robot`'s root to `link`, or why `config` cannot take its pitch as a state:
/// a joint origin tilted out of the x-z plane, a joint not turning about y, or other than one
/// movable joint no position state names.
pub fn link_chain<'r>(
    config: &RobotConfig,
    robot: &'r urdf_rs::Robot,
    link: &str,
) -> Result<LinkChain<'r>, String> {
    let (mut joints, mut free, mut offset) = (Vec::new(), Vec::new(), 0.0);
    let mut at = link;
    while let Some(j) = robot.joints.iter().find(|j| j.child.link == at) {
        let [roll, pitch, yaw] = j.origin.rpy.0;
        if roll.abs() > 1e-9 || yaw.abs() > 1e-9 {
            return Err(format!(
                "`{link}`: joint `{}` turns its origin out of the x-z plane: a link's pitch is a \
                 state of a planar chain",
                j.name
            ));
        }
        offset += pitch;
        if super::urdf_check::one_dof(&j.joint_type) {
            let axis = j.axis.xyz.0;
            if axis[0].abs() > 1e-9 || axis[2].abs() > 1e-9 {
                return Err(format!(
                    "`{link}`: joint `{}` does not turn about y",
                    j.name
                ));
            }
            joints.push(ChainJoint {
                name: &j.name,
                sign: axis[1].signum(),
            });
            let named = config.states.iter().any(|s| {
                s.quantity == Quantity::Position && s.joint_names().contains(&j.name.as_str())
            });
            if !named {
                free.push(j.name.as_str());
            }
        }
        at = &j.parent.link;
    }
    match free[..] {
        [solved] => Ok(LinkChain {
            joints,
            solved,
            offset,
        }),
        _ => Err(format!(
            "`{link}`: its pitch stands for the one joint between the root and it that no state \
             names; {} are unnamed ({})",
            free.len(),
            free.join(", ")
        )),
    }
}
