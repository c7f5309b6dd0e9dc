//! A floating base on wheels: the URDF's root link riding on continuous joints whose links roll
//! on the ground (a two-wheeled balancer). Its coordinates are the base's pitch and each
//! wheel's angle relative to the base, the sagittal-plane state such a robot is balanced in.
//!
//! The joints go in as impulse joints (maximal coordinates), so every body's pose can be placed
//! directly and a servo's back-EMF can be rapier's implicit joint motor: a light wheel under
//! a large electrical damping is stiff, and an explicit torque would need a far finer step.

use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::RigidBodyHandle;
use upright_robot::root_link;
use urdf_rs::{Geometry, JointType};

use crate::robot_world::{body_rate, pitch_of, wrap_angle, RobotWorld, RotaryJoint};
use crate::{Result, SimError};

/// Simulated time the base settles onto its wheels when built (s).
const SETTLE_S: f64 = 0.5;
/// Most physics steps settling may take: [`SETTLE_S`] at 5 µs steps. A finer physics step (a
/// control rate above 200 kHz) is refused before any work starts, instead of stepping for hours.
pub const MAX_SETTLE_STEPS: usize = 100_000;

/// The wheels of a floating base, in the plant's joint order.
#[derive(Clone, Debug)]
pub(crate) struct Wheels {
    base: RigidBodyHandle,
    joints: Vec<RotaryJoint>,
    /// Each joint's axis sign along the base's y axis (+1 or −1).
    signs: Vec<f64>,
    /// Each wheel's lateral offset from the base origin (m).
    lateral: Vec<f64>,
    /// The axle's position in the base frame, forward and up (m).
    axle: [f64; 2],
    radius: f64,
    axle_height: f64,
    angle: Vec<f64>,
    last_wrapped: Vec<f64>,
}

impl Wheels {
    /// The wheels called `names` of `world` (each a continuous joint on the root link, turning
    /// about the base's y axis, on one axle, its link a sphere of one radius), settled onto the
    /// ground upright so that states placed later start in contact equilibrium. `stop` is asked
    /// before every physics step of the settling (the one long part of building): once it
    /// answers true the build gives up with [`SimError::Stopped`].
    pub fn new(world: &mut RobotWorld, names: &[String], stop: &dyn Fn() -> bool) -> Result<Self> {
        let description = world.description().clone();
        let root = root_link(&description.robot)
            .ok_or_else(|| file_error(world, "no root"))?
            .to_string();
        let base = world.link(&root)?;
        let (mut joints, mut signs, mut lateral) = (Vec::new(), Vec::new(), Vec::new());
        let (mut axle, mut radius) = (None::<[f64; 2]>, None::<f64>);
        for name in names {
            let j = description.find_joint(name)?;
            let wheel = WheelJoint::of(&description.robot, j, &root).map_err(|m| {
                file_error(world, &format!("joint `{name}` of a floating base: {m}"))
            })?;
            let here = [wheel.origin[0], wheel.origin[2]];
            if axle.is_some_and(|a| (a[0] - here[0]).abs() + (a[1] - here[1]).abs() > 1e-9)
                || radius.is_some_and(|r| (r - wheel.radius).abs() > 1e-9)
            {
                let message = format!(
                    "joint `{name}`: the wheels of a floating base share one axle and radius"
                );
                return Err(file_error(world, &message));
            }
            axle = Some(here);
            radius = Some(wheel.radius);
            joints.push(world.rotary_joint(name)?);
            signs.push(wheel.sign);
            lateral.push(wheel.origin[1]);
        }
        let (Some(axle), Some(radius)) = (axle, radius) else {
            return Err(file_error(world, "a floating base rides on wheel joints"));
        };
        let n = joints.len();
        let mut wheels = Self {
            base,
            joints,
            signs,
            lateral,
            axle,
            radius,
            axle_height: radius,
            angle: vec![0.0; n],
            last_wrapped: vec![0.0; n],
        };
        wheels.settle(world, stop)?;
        Ok(wheels)
    }

    /// Wheel `j`'s joint.
    pub fn joint(&self, j: usize) -> &RotaryJoint {
        &self.joints[j]
    }

    /// The base's body.
    pub fn base(&self) -> RigidBodyHandle {
        self.base
    }

    /// The base's pitch (rad): the tilt of its z axis toward +x.
    pub fn pitch(&self, world: &RobotWorld) -> f64 {
        pitch_of(world.body(self.base).rotation())
    }

    /// The base's pitch rate (rad/s), in its own frame as a gyro reads it.
    pub fn pitch_rate(&self, world: &RobotWorld) -> f64 {
        body_rate(world.body(self.base))[1]
    }

    /// Wheel `j`'s angle relative to the base (rad), unwrapped.
    pub fn position(&self, j: usize) -> f64 {
        self.angle[j]
    }

    /// Wheel `j`'s rate relative to the base (rad/s).
    pub fn velocity(&self, world: &RobotWorld, j: usize) -> f64 {
        world.joint_velocity(&self.joints[j])
    }

    /// Places the base upright-relative at x = 0 on the ground, rolling without slip on the
    /// wheels' mean rate: pitch and pitch rate of the base, each wheel's angle and rate.
    pub fn place(&mut self, world: &mut RobotWorld, pitch: [f64; 2], angle: &[f64], rate: &[f64]) {
        let [pitch, pitch_rate] = pitch;
        let n = self.joints.len() as f64;
        let mean_rate: f64 = (0..self.joints.len())
            .map(|j| self.signs[j] * rate[j])
            .sum::<f64>()
            / n;
        let axle = Vector::new(0.0, 0.0, self.axle_height as Real);
        let body_rot = Rotation::from_axis_angle(Vector::Y, pitch as Real);
        let origin = axle - body_rot * Vector::new(self.axle[0] as Real, 0.0, self.axle[1] as Real);
        let v_axle = Vector::new((self.radius * (pitch_rate + mean_rate)) as Real, 0.0, 0.0);
        let w_body = Vector::new(0.0, pitch_rate as Real, 0.0);
        let body = world.body_mut(self.base);
        body.set_position(Pose::from_parts(origin, body_rot), true);
        let com = body.position() * body.local_center_of_mass();
        body.set_linvel(v_axle + w_body.cross(com - axle), true);
        body.set_angvel(w_body, true);
        for j in 0..self.joints.len() {
            let turn = (pitch + self.signs[j] * angle[j]) as Real;
            let w = Vector::new(0.0, (pitch_rate + self.signs[j] * rate[j]) as Real, 0.0);
            let centre = axle + Vector::new(0.0, self.lateral[j] as Real, 0.0);
            let wheel = world.body_mut(self.joints[j].child);
            wheel.set_position(
                Pose::from_parts(centre, Rotation::from_axis_angle(Vector::Y, turn)),
                true,
            );
            wheel.set_linvel(v_axle, true);
            wheel.set_angvel(w, true);
        }
        for (j, joint) in self.joints.iter().enumerate() {
            self.last_wrapped[j] = world.joint_angle(joint);
            self.angle[j] = angle[j];
        }
    }

    /// Follows each wheel's angle through a physics step (the joint angle wraps at ±π).
    pub fn track(&mut self, world: &RobotWorld) {
        for (j, joint) in self.joints.iter().enumerate() {
            let wrapped = world.joint_angle(joint);
            self.angle[j] += wrap_angle(wrapped - self.last_wrapped[j]);
            self.last_wrapped[j] = wrapped;
        }
    }

    /// Lets the soft wheel contacts take the weight with the base exactly upright, and keeps the
    /// resulting axle height (a state placed at the URDF's radius would start in a small free
    /// fall that corrupts the first steps and the linearization).
    fn settle(&mut self, world: &mut RobotWorld, stop: &dyn Fn() -> bool) -> Result<()> {
        let steps = settle_steps(world.dt())?;
        let zeros = vec![0.0; self.joints.len()];
        self.place(world, [0.0; 2], &zeros, &zeros);
        for _ in 0..steps {
            if stop() {
                return Err(SimError::Stopped {
                    during: "settling a floating base onto its wheels",
                });
            }
            world.step();
        }
        self.axle_height = world.body(self.joints[0].child).translation().z as f64;
        self.place(world, [0.0; 2], &zeros, &zeros);
        Ok(())
    }
}

/// The physics steps settling takes at step `dt`, or why that is too many.
fn settle_steps(dt: f64) -> Result<usize> {
    // The physics holds its step in single precision, which can put a whole count a hair above
    // its integer (5 µs: 100000.0025): that hair is no step of its own.
    let steps = (SETTLE_S / dt * (1.0 - 1e-7)).ceil();
    if steps <= MAX_SETTLE_STEPS as f64 {
        Ok(steps as usize)
    } else {
        Err(SimError::InvalidConfig {
            field: "physics_dt",
            value: dt,
            reason: "must be >= 5e-6 s (control rate <= 200 kHz): settling would take more than 100000 physics steps",
        })
    }
}

/// What a floating base's wheel joint must be.
struct WheelJoint {
    origin: [f64; 3],
    sign: f64,
    radius: f64,
}

impl WheelJoint {
    fn of(
        robot: &urdf_rs::Robot,
        joint: &urdf_rs::Joint,
        root: &str,
    ) -> std::result::Result<Self, String> {
        if joint.joint_type != JointType::Continuous {
            return Err(
                "a wheel is a continuous joint (legs on a floating base are not yet \
                        simulated)"
                    .into(),
            );
        }
        if joint.parent.link != root {
            return Err(format!("a wheel is mounted on the root link `{root}`"));
        }
        let rpy = joint.origin.rpy.0;
        if rpy.iter().any(|a| a.abs() > 1e-9) {
            return Err("a wheel's joint origin is not rotated (rpy = 0 0 0)".into());
        }
        let axis = joint.axis.xyz.0;
        if axis[0].abs() > 1e-9 || axis[2].abs() > 1e-9 || (axis[1].abs() - 1.0).abs() > 1e-9 {
            return Err("a wheel turns about the base's y axis (axis 0 ±1 0)".into());
        }
        let link = robot.links.iter().find(|l| l.name == joint.child.link);
        let shape = link.and_then(|l| l.collision.first()).map(|c| &c.geometry);
        let Some(Geometry::Sphere { radius }) = shape else {
            return Err(format!(
                "its link `{}` has a sphere collision shape (the rolling contact)",
                joint.child.link
            ));
        };
        Ok(Self {
            origin: joint.origin.xyz.0,
            sign: axis[1].signum(),
            radius: *radius,
        })
    }
}

fn file_error(world: &RobotWorld, message: &str) -> SimError {
    SimError::RobotFile {
        file: world.description().file.clone(),
        message: message.to_string(),
    }
}
