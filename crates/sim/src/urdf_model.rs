//! Reading and validating a URDF file before it reaches the physics engine.
//!
//! rapier3d-urdf panics on some malformed inputs (a joint naming a link that does not exist) and
//! silently ignores others (a collision mesh it cannot load, effort and velocity limits), so every
//! file goes through [`RobotDescription::load`] first: it parses with urdf-rs, checks what the
//! loader would trip on, and keeps the limits the loader drops.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use urdf_rs::{Geometry, JointType, Robot};

use crate::error::{Result, SimError};

/// Limits of one joint as written in its `<limit>` element (zero where the file gives none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m); only meaningful for revolute and prismatic joints.
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Maximum effort (N·m or N); 0 means "not given".
    pub effort: f64,
    /// Maximum speed (rad/s or m/s); 0 means "not given".
    pub velocity: f64,
}

/// A parsed, validated URDF file.
#[derive(Clone, Debug)]
pub struct RobotDescription {
    /// Where it was read from (or a label for in-memory text), used in every error message.
    pub file: PathBuf,
    /// The parsed robot.
    pub robot: Robot,
    /// Directory against which relative mesh paths resolve.
    pub mesh_dir: PathBuf,
}

impl RobotDescription {
    /// Reads, parses and validates a URDF file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let file = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&file).map_err(|source| SimError::Io {
            file: file.clone(),
            source,
        })?;
        let mesh_dir = file
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Self::parse(&text, file, mesh_dir)
    }

    /// Parses and validates URDF text; `file` labels errors and `mesh_dir` resolves meshes.
    pub fn parse(text: &str, file: PathBuf, mesh_dir: PathBuf) -> Result<Self> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| SimError::MalformedUrdf {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let description = Self {
            file,
            robot,
            mesh_dir,
        };
        description.validate()?;
        Ok(description)
    }

    /// Limits of the joint called `name`.
    pub fn joint_limits(&self, name: &str) -> Result<JointLimits> {
        let joint = self.find_joint(name)?;
        Ok(JointLimits {
            lower: joint.limit.lower,
            upper: joint.limit.upper,
            effort: joint.limit.effort,
            velocity: joint.limit.velocity,
        })
    }

    /// The URDF joint called `name`, or [`SimError::UnknownJoint`].
    pub fn find_joint(&self, name: &str) -> Result<&urdf_rs::Joint> {
        self.robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(|| SimError::UnknownJoint {
                file: self.file.clone(),
                joint: name.to_string(),
            })
    }

    /// Requires the joint called `name` to be revolute or continuous (a driven or sensed axle).
    pub fn require_rotary(&self, name: &str) -> Result<()> {
        let joint = self.find_joint(name)?;
        match joint.joint_type {
            JointType::Revolute | JointType::Continuous => Ok(()),
            _ => Err(SimError::WrongJointType {
                file: self.file.clone(),
                joint: name.to_string(),
                expected: "revolute or continuous",
            }),
        }
    }

    /// Requires the joint called `name` to have one degree of freedom (revolute, continuous or
    /// prismatic).
    pub fn require_one_dof(&self, name: &str) -> Result<()> {
        let joint = self.find_joint(name)?;
        match joint.joint_type {
            JointType::Revolute | JointType::Continuous | JointType::Prismatic => Ok(()),
            _ => Err(SimError::WrongJointType {
                file: self.file.clone(),
                joint: name.to_string(),
                expected: "revolute, continuous or prismatic",
            }),
        }
    }

    fn validate(&self) -> Result<()> {
        let names: HashMap<&str, ()> = self
            .robot
            .links
            .iter()
            .map(|l| (l.name.as_str(), ()))
            .collect();
        for joint in &self.robot.joints {
            for link in [&joint.parent.link, &joint.child.link] {
                if !names.contains_key(link.as_str()) {
                    return Err(SimError::UnknownLink {
                        file: self.file.clone(),
                        joint: joint.name.clone(),
                        link: link.clone(),
                    });
                }
            }
        }
        for link in &self.robot.links {
            self.validate_inertial(link)?;
            self.validate_meshes(link)?;
        }
        Ok(())
    }

    fn validate_inertial(&self, link: &urdf_rs::Link) -> Result<()> {
        let mass = link.inertial.mass.value;
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(SimError::NegativeMass {
                file: self.file.clone(),
                link: link.name.clone(),
                mass,
            });
        }
        let i = &link.inertial.inertia;
        let all_finite = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]
            .iter()
            .all(|v| v.is_finite());
        if !all_finite || i.ixx < 0.0 || i.iyy < 0.0 || i.izz < 0.0 {
            return Err(SimError::InvalidInertia {
                file: self.file.clone(),
                link: link.name.clone(),
            });
        }
        Ok(())
    }

    fn validate_meshes(&self, link: &urdf_rs::Link) -> Result<()> {
        let visual = link.visual.iter().map(|v| (&v.geometry, false));
        let collision = link.collision.iter().map(|c| (&c.geometry, true));
        for (geometry, is_collision) in visual.chain(collision) {
            let Geometry::Mesh { filename, .. } = geometry else {
                continue;
            };
            let mesh = self.resolve_mesh(filename);
            if !mesh.is_file() {
                return Err(SimError::MissingMesh {
                    file: self.file.clone(),
                    link: link.name.clone(),
                    mesh,
                });
            }
            // Without a mesh-loader feature rapier3d-urdf drops the shape with only a log line;
            // a robot that silently loses its wheels' contact shape is worse than an error.
            if is_collision {
                return Err(SimError::UnsupportedMesh {
                    file: self.file.clone(),
                    link: link.name.clone(),
                    mesh,
                });
            }
        }
        Ok(())
    }

    fn resolve_mesh(&self, filename: &str) -> PathBuf {
        let relative = filename
            .strip_prefix("package://")
            .or_else(|| filename.strip_prefix("file://"))
            .unwrap_or(filename);
        self.mesh_dir.join(relative)
    }
}
