//! Planar kinematics of Doggo's lumped hind leg in closed form: foot pin, shank, knee, thigh,
//! hip, body. The oracle tests/doggo_kinematics.rs holds the generic simulation's link poses to.
//!
//! Coordinates are (x, z) in the sagittal plane; angles are rotations about +y, which turn +z
//! toward +x. The state (θ1, θ2, φ) is the report's: knee angle, hip angle, body angle from
//! vertical, each joint angle measured from the standing posture (the URDF's joint origins hold
//! the knee's bend), so the foot joint's angle is φ − θ1 − θ2.

/// A point in the sagittal plane (x forward, z up).
pub type P2 = [f64; 2];

/// Rotation about +y by `a`: +z turns toward +x.
pub fn rotate(a: f64, v: P2) -> P2 {
    let (s, c) = a.sin_cos();
    [v[0] * c + v[1] * s, -v[0] * s + v[1] * c]
}

/// Pose of one link frame in the world plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarPose {
    /// Frame origin.
    pub origin: P2,
    /// Rotation about +y.
    pub angle: f64,
}

/// The leg's lengths along each link's z axis (m) and the standing posture's bend, read from
/// the URDF joint origins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegChain {
    /// Foot pin to knee.
    pub shank: f64,
    /// Knee to hip.
    pub thigh: f64,
    /// Pitch of the foot, knee and hip joint origins (rad): the posture at zero joint angles.
    pub pitch: [f64; 3],
}

impl LegChain {
    /// World poses of [shank, thigh, body] for (θ1, θ2, φ), with the foot on the origin.
    pub fn poses(&self, q: [f64; 3]) -> [PlanarPose; 3] {
        let [theta1, theta2, phi] = q;
        let [foot, knee, hip] = self.pitch;
        let shank_angle = foot + phi - theta1 - theta2;
        let thigh_angle = shank_angle + knee + theta1;
        let body_angle = thigh_angle + hip + theta2;
        let knee = rotate(shank_angle, [0.0, self.shank]);
        let t = rotate(thigh_angle, [0.0, self.thigh]);
        let hip = [knee[0] + t[0], knee[1] + t[1]];
        [
            PlanarPose {
                origin: [0.0, 0.0],
                angle: shank_angle,
            },
            PlanarPose {
                origin: knee,
                angle: thigh_angle,
            },
            PlanarPose {
                origin: hip,
                angle: body_angle,
            },
        ]
    }
}
