//! Planar kinematics of Doggo's lumped hind leg: foot pin, shank, knee, thigh, hip, body.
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

#[cfg(test)]
mod tests {
    use super::LegChain;

    #[test]
    fn zero_angles_stack_the_links_vertically() {
        let p = LegChain {
            shank: 0.12,
            thigh: 0.12,
            pitch: [0.0; 3],
        }
        .poses([0.0; 3]);
        assert_eq!(p[2].origin, [0.0, 0.24]);
    }

    #[test]
    fn body_angle_is_absolute_and_the_shank_takes_the_rest() {
        let p = LegChain {
            shank: 0.1,
            thigh: 0.1,
            pitch: [0.0; 3],
        }
        .poses([0.2, 0.1, 0.05]);
        assert!((p[2].angle - 0.05).abs() < 1e-15);
        assert!((p[0].angle - (0.05 - 0.3)).abs() < 1e-15);
        assert!((p[1].angle - p[0].angle - 0.2).abs() < 1e-15);
    }

    #[test]
    fn a_bent_posture_at_zero_angles_keeps_the_body_upright_over_the_bend() {
        let chain = LegChain {
            shank: 0.162,
            thigh: 0.09,
            pitch: [0.06, -0.17, 0.11],
        };
        let p = chain.poses([0.0; 3]);
        assert!((p[0].angle - 0.06).abs() < 1e-15 && (p[1].angle + 0.11).abs() < 1e-15);
        assert!(p[2].angle.abs() < 1e-15);
        assert!((p[1].origin[0] - 0.162 * 0.06f64.sin()).abs() < 1e-15);
    }
}
