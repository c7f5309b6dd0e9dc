//! A rapier3d world built from a [`RobotDescription`], with its links and joints found by name.
//!
//! Joints go in either as impulse joints (maximal coordinates: every body's pose can be set
//! directly, and joint motors are available; Bbot) or as a multibody (reduced coordinates: exact
//! for chains of very unequal masses, where impulse joints converge poorly; Doggo's light leg
//! under a heavy body). URDF is z-up, so gravity is along -z.

use std::collections::HashMap;
use std::path::PathBuf;

use rapier3d::math::{Real, Rotation, Vector};
use rapier3d::prelude::{
    ColliderBuilder, ImpulseJointHandle, IntegrationParameters, JointAxesMask, JointAxis,
    MotorModel, MultibodyJointHandle, PhysicsWorld, RigidBody, RigidBodyBuilder, RigidBodyHandle,
};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::error::{Result, SimError};
use crate::urdf_model::{JointLimits, RobotDescription};

/// Standard gravity (m/s²).
pub const GRAVITY: f64 = 9.81;

/// How a description becomes a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldOptions {
    /// Fix the root link to the world (a test stand, or an empty `world` link).
    pub fixed_root: bool,
    /// Add a ground box whose top face is the plane z = 0.
    pub ground: bool,
    /// Friction coefficient of every collider (ground and robot).
    pub friction: f64,
    /// Constraint solver iterations per step. rapier's default of 4 leaves the wheel-ground
    /// friction unconverged (Bbot's wheel response to torque was 7 % low); 8 converges to 0.2 %.
    pub solver_iterations: usize,
    /// Insert the joints as one multibody instead of impulse joints.
    pub multibody: bool,
}

impl Default for WorldOptions {
    fn default() -> Self {
        Self {
            fixed_root: false,
            ground: false,
            friction: 1.0,
            solver_iterations: 8,
            multibody: false,
        }
    }
}

/// Which rapier joint set holds a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointRef {
    /// An impulse joint.
    Impulse(ImpulseJointHandle),
    /// A multibody link's joint.
    Multibody(MultibodyJointHandle),
}

/// A revolute (or continuous) joint of the world, with the limits the URDF declares.
#[derive(Clone, Copy, Debug)]
pub struct RotaryJoint {
    /// The rapier joint.
    pub handle: JointRef,
    /// Rotation of the joint frame in the parent body (its x axis is the joint axis).
    pub frame1: Rotation,
    /// Rotation of the joint frame in the child body.
    pub frame2: Rotation,
    /// Parent link's body.
    pub parent: RigidBodyHandle,
    /// Child link's body.
    pub child: RigidBodyHandle,
    /// Limits from the URDF `<limit>` element.
    pub limits: JointLimits,
}

/// The physics world of one robot.
pub struct RobotWorld {
    /// The rapier world (public so scenarios can add bodies, e.g. a bench fixture).
    pub physics: PhysicsWorld,
    file: PathBuf,
    links: HashMap<String, RigidBodyHandle>,
    joints: HashMap<String, Joined>,
    description: RobotDescription,
}

/// What the loader tells about one joint, kept by name.
#[derive(Clone, Copy, Debug)]
struct Joined {
    handle: Option<JointRef>,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    frame1: Rotation,
    frame2: Rotation,
}

impl RobotWorld {
    /// Builds the world; `dt` is the physics step in seconds.
    pub fn build(description: RobotDescription, options: WorldOptions, dt: f64) -> Result<Self> {
        crate::error::require_positive("physics dt", dt)?;
        let loader = UrdfLoaderOptions {
            make_roots_fixed: options.fixed_root,
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(options.friction as Real),
            ..UrdfLoaderOptions::default()
        };
        let (urdf_robot, robot) = (
            UrdfRobot::from_robot(&description.robot, loader, &description.mesh_dir),
            &description.robot,
        );
        let link_names: Vec<String> = urdf_robot
            .links
            .iter()
            .map(|l| robot.links[l.urdf_link_index].name.clone())
            .collect();
        let joint_names: Vec<String> = urdf_robot
            .joints
            .iter()
            .map(|j| robot.joints[j.urdf_joint_index].name.clone())
            .collect();
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -GRAVITY as Real);
        physics.integration_parameters = IntegrationParameters {
            dt: dt as Real,
            num_solver_iterations: options.solver_iterations.max(1),
            ..IntegrationParameters::default()
        };
        let frames: Vec<(Rotation, Rotation)> = urdf_robot
            .joints
            .iter()
            .map(|j| (j.joint.local_frame1.rotation, j.joint.local_frame2.rotation))
            .collect();
        let (link_handles, joined) = if options.multibody {
            let h = urdf_robot.insert_using_multibody_joints(
                &mut physics.bodies,
                &mut physics.colliders,
                &mut physics.multibody_joints,
                UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
            );
            let joined: Vec<_> = h
                .joints
                .iter()
                .map(|j| (j.joint.map(JointRef::Multibody), j.link1, j.link2))
                .collect();
            // rapier gives every multibody joint a default damping of 0.1 N·m·s/rad "for
            // stability"; on a light leg that is a 6 ms time constant nobody declared. Friction
            // is an effect, off unless turned on.
            for (handle, ..) in &joined {
                if let Some(JointRef::Multibody(mh)) = handle {
                    if let Some((mb, _)) = physics.multibody_joints.get_mut(*mh) {
                        mb.damping_mut().fill(0.0);
                    }
                }
            }
            (h.links.iter().map(|l| l.body).collect::<Vec<_>>(), joined)
        } else {
            let h = urdf_robot.insert_using_impulse_joints(
                &mut physics.bodies,
                &mut physics.colliders,
                &mut physics.impulse_joints,
            );
            let joined: Vec<_> = h
                .joints
                .iter()
                .map(|j| (Some(JointRef::Impulse(j.joint)), j.link1, j.link2))
                .collect();
            (h.links.iter().map(|l| l.body).collect::<Vec<_>>(), joined)
        };
        let links = link_names.into_iter().zip(link_handles).collect();
        let joints = joint_names
            .into_iter()
            .zip(joined.into_iter().zip(frames))
            .map(|(name, ((handle, parent, child), (frame1, frame2)))| {
                let j = Joined {
                    handle,
                    parent,
                    child,
                    frame1,
                    frame2,
                };
                (name, j)
            })
            .collect();
        let mut world = Self {
            physics,
            file: description.file.clone(),
            links,
            joints,
            description,
        };
        world.disable_sleeping();
        world.refresh_mass_properties();
        if options.ground {
            world.add_ground(options.friction);
        }
        Ok(world)
    }

    /// The description the world was built from.
    pub fn description(&self) -> &RobotDescription {
        &self.description
    }

    /// The body of the link called `name`.
    pub fn link(&self, name: &str) -> Result<RigidBodyHandle> {
        self.links
            .get(name)
            .copied()
            .ok_or_else(|| SimError::MissingLink {
                file: self.file.clone(),
                link: name.to_string(),
            })
    }

    /// The revolute or continuous joint called `name`.
    pub fn rotary_joint(&self, name: &str) -> Result<RotaryJoint> {
        self.description.require_rotary(name)?;
        let unknown = || SimError::UnknownJoint {
            file: self.file.clone(),
            joint: name.to_string(),
        };
        let j = self.joints.get(name).ok_or_else(unknown)?;
        Ok(RotaryJoint {
            handle: j.handle.ok_or_else(unknown)?,
            frame1: j.frame1,
            frame2: j.frame2,
            parent: j.parent,
            child: j.child,
            limits: self.description.joint_limits(name)?,
        })
    }

    /// The revolute, continuous or prismatic joint called `name` (for a prismatic joint the
    /// frames' x axis is the direction of travel).
    pub fn movable_joint(&self, name: &str) -> Result<RotaryJoint> {
        self.description.require_one_dof(name)?;
        let unknown = || SimError::UnknownJoint {
            file: self.file.clone(),
            joint: name.to_string(),
        };
        let j = self.joints.get(name).ok_or_else(unknown)?;
        Ok(RotaryJoint {
            handle: j.handle.ok_or_else(unknown)?,
            frame1: j.frame1,
            frame2: j.frame2,
            parent: j.parent,
            child: j.child,
            limits: self.description.joint_limits(name)?,
        })
    }

    /// Removes a joint from the world (e.g. to unpin a foot).
    pub fn remove_joint(&mut self, joint: &RotaryJoint) {
        match joint.handle {
            JointRef::Impulse(h) => {
                self.physics.impulse_joints.remove(h, true);
            }
            JointRef::Multibody(h) => self.physics.multibody_joints.remove(h, true),
        }
    }

    /// Immutable access to a body (every handle this world hands out is valid).
    pub fn body(&self, handle: RigidBodyHandle) -> &RigidBody {
        &self.physics.bodies[handle]
    }

    /// Mutable access to a body.
    pub fn body_mut(&mut self, handle: RigidBodyHandle) -> &mut RigidBody {
        &mut self.physics.bodies[handle]
    }

    /// World-frame rotations of a joint's frames on its parent and child; x is the joint axis.
    fn joint_frames(&self, joint: &RotaryJoint) -> (Rotation, Rotation) {
        let q1 = self.body(joint.parent).rotation() * joint.frame1;
        let q2 = self.body(joint.child).rotation() * joint.frame2;
        (q1, q2)
    }

    /// World-frame unit vector of a joint's axis.
    pub fn joint_axis(&self, joint: &RotaryJoint) -> Vector {
        self.joint_frames(joint).0 * Vector::X
    }

    /// Joint angle in (-π, π]: rotation of the child frame about the axis relative to the parent.
    pub fn joint_angle(&self, joint: &RotaryJoint) -> f64 {
        let (q1, q2) = self.joint_frames(joint);
        let rel = q1.inverse() * q2;
        wrap_angle(2.0 * (rel.x as f64).atan2(rel.w as f64))
    }

    /// Joint rate: child angular velocity relative to the parent, about the axis.
    pub fn joint_velocity(&self, joint: &RotaryJoint) -> f64 {
        let axis = self.joint_axis(joint);
        let rel = self.body(joint.child).angvel() - self.body(joint.parent).angvel();
        rel.dot(axis) as f64
    }

    /// Adds `torque` about the joint axis to the child and its reaction to the parent, clamped
    /// to the URDF effort limit when one is given. Forces are cleared by [`Self::step`].
    pub fn apply_joint_torque(&mut self, joint: &RotaryJoint, torque: f64) {
        let torque = clamp_effort(torque, joint.limits.effort);
        let t = self.joint_axis(joint) * torque as Real;
        self.body_mut(joint.child).add_torque(t, true);
        self.body_mut(joint.parent).add_torque(-t, true);
    }

    /// Adds `force` along a prismatic joint's axis to the child and its reaction to the parent,
    /// clamped to the URDF effort limit when one is given. Forces are cleared by [`Self::step`].
    pub fn apply_joint_force(&mut self, joint: &RotaryJoint, force: f64) {
        let force = clamp_effort(force, joint.limits.effort);
        let f = self.joint_axis(joint) * force as Real;
        self.body_mut(joint.child).add_force(f, true);
        self.body_mut(joint.parent).add_force(-f, true);
    }

    /// Drives a joint with a DC motor: torque = damping·(free_speed − ω), at most `max_torque`.
    ///
    /// This is rapier's force-based joint motor, solved implicitly inside the constraint solver,
    /// so a large back-EMF damping on a light wheel stays stable at any physics step.
    /// Only impulse joints have motors here; on a multibody joint this does nothing.
    pub fn set_dc_motor(
        &mut self,
        joint: &RotaryJoint,
        free_speed: f64,
        damping: f64,
        max_torque: f64,
    ) {
        let JointRef::Impulse(handle) = joint.handle else {
            return;
        };
        if let Some(j) = self.physics.impulse_joints.get_mut(handle, true) {
            j.data
                .set_motor_model(JointAxis::AngX, MotorModel::ForceBased)
                .set_motor(
                    JointAxis::AngX,
                    0.0,
                    free_speed as Real,
                    0.0,
                    damping as Real,
                )
                .set_motor_max_force(JointAxis::AngX, max_torque as Real);
        }
    }

    /// Takes a joint's motor off: the joint turns freely, as a motor whose drive floats does.
    ///
    /// A force-based motor with zero damping is not free: rapier then solves it as a rigid
    /// velocity constraint (a brake up to its force cap), so the motor axis is removed instead.
    /// Only impulse joints have motors here; on a multibody joint this does nothing.
    pub fn release_motor(&mut self, joint: &RotaryJoint) {
        let JointRef::Impulse(handle) = joint.handle else {
            return;
        };
        if let Some(j) = self.physics.impulse_joints.get_mut(handle, true) {
            j.data.motor_axes.remove(JointAxesMask::ANG_X);
            j.data.set_motor_max_force(JointAxis::AngX, 0.0);
        }
    }

    /// Advances the physics by one step of the configured dt, then clears the applied forces.
    pub fn step(&mut self) {
        self.physics.step();
        for (_, body) in self.physics.bodies.iter_mut() {
            body.reset_forces(false);
            body.reset_torques(false);
        }
    }

    /// The physics step, in seconds.
    pub fn dt(&self) -> f64 {
        self.physics.integration_parameters.dt as f64
    }

    /// Whether any body's pose or velocity is non-finite.
    pub fn diverged(&self) -> bool {
        self.physics.bodies.iter().any(|(_, b)| {
            !(b.translation().is_finite() && b.linvel().is_finite() && b.angvel().is_finite())
        })
    }

    /// Total mechanical energy (kinetic + gravitational potential about z = 0), in joules.
    pub fn mechanical_energy(&self) -> f64 {
        self.physics
            .bodies
            .iter()
            .filter(|(_, b)| b.is_dynamic())
            .map(|(_, b)| {
                // From the pose, not `center_of_mass()`, which is only refreshed by a step.
                let com = b.position() * b.local_center_of_mass();
                let potential = b.mass() as f64 * GRAVITY * com.z as f64;
                b.kinetic_energy() as f64 + potential
            })
            .sum()
    }

    /// rapier computes mass properties lazily at the first step; energy, linearization and
    /// initial-state code need them before that.
    pub fn refresh_mass_properties(&mut self) {
        let colliders = &self.physics.colliders;
        for (_, body) in self.physics.bodies.iter_mut() {
            body.recompute_mass_properties_from_colliders(colliders);
        }
    }

    /// A controller at a fixed rate must not see bodies fall asleep between commands.
    fn disable_sleeping(&mut self) {
        for (_, body) in self.physics.bodies.iter_mut() {
            body.activation_mut().normalized_linear_threshold = -1.0;
            body.activation_mut().angular_threshold = -1.0;
        }
    }

    fn add_ground(&mut self, friction: f64) {
        let ground = self
            .physics
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)));
        let collider = ColliderBuilder::cuboid(50.0, 50.0, 0.5).friction(friction as Real);
        self.physics
            .colliders
            .insert_with_parent(collider, ground, &mut self.physics.bodies);
    }
}

/// A copy of a world's bodies, joints and contacts (with the solver's cached impulses), to
/// return to: a sampled linearization starts every evaluation from the same resting contacts
/// instead of from the impulses the previous evaluation left.
#[derive(Clone)]
pub struct WorldSnapshot {
    bodies: rapier3d::prelude::RigidBodySet,
    colliders: rapier3d::prelude::ColliderSet,
    impulse_joints: rapier3d::prelude::ImpulseJointSet,
    multibody_joints: rapier3d::prelude::MultibodyJointSet,
    islands: rapier3d::prelude::IslandManager,
    broad_phase: rapier3d::prelude::BroadPhaseBvh,
    narrow_phase: rapier3d::prelude::NarrowPhase,
}

impl RobotWorld {
    /// The world as it is now.
    pub fn snapshot(&self) -> WorldSnapshot {
        let p = &self.physics;
        WorldSnapshot {
            bodies: p.bodies.clone(),
            colliders: p.colliders.clone(),
            impulse_joints: p.impulse_joints.clone(),
            multibody_joints: p.multibody_joints.clone(),
            islands: p.islands.clone(),
            broad_phase: p.broad_phase.clone(),
            narrow_phase: p.narrow_phase.clone(),
        }
    }

    /// Puts the world back as it was at `snapshot` (taken of this world).
    pub fn restore(&mut self, snapshot: &WorldSnapshot) {
        let p = &mut self.physics;
        p.bodies.clone_from(&snapshot.bodies);
        p.colliders.clone_from(&snapshot.colliders);
        p.impulse_joints.clone_from(&snapshot.impulse_joints);
        p.multibody_joints.clone_from(&snapshot.multibody_joints);
        p.islands.clone_from(&snapshot.islands);
        p.broad_phase.clone_from(&snapshot.broad_phase);
        p.narrow_phase.clone_from(&snapshot.narrow_phase);
        // The pipeline caches solver assemblies by the joint sets' epoch counters, which the
        // copies have wound back: a fresh pipeline rebuilds them from the restored joints (a
        // stale one ignored every motor set after the restore).
        p.physics_pipeline = rapier3d::prelude::PhysicsPipeline::new();
    }
}

/// Pitch of a body about y: the tilt of its z axis toward +x.
pub(crate) fn pitch_of(rotation: &Rotation) -> f64 {
    let z = *rotation * Vector::Z;
    (z.x as f64).atan2(z.z as f64)
}

/// Angular velocity in the body frame (what a gyro fixed to it measures).
pub(crate) fn body_rate(body: &RigidBody) -> [f64; 3] {
    let w = body.rotation().inverse() * body.angvel();
    [w.x as f64, w.y as f64, w.z as f64]
}

/// Wraps an angle into (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = core::f64::consts::TAU;
    let w = a - tau * ((a + core::f64::consts::PI) / tau).floor();
    if w <= -core::f64::consts::PI {
        w + tau
    } else {
        w
    }
}

fn clamp_effort(torque: f64, effort: f64) -> f64 {
    if effort > 0.0 {
        torque.clamp(-effort, effort)
    } else {
        torque
    }
}
