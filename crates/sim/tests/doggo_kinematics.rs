//! Doggo's leg in the generic simulation (robots/doggo.toml and doggo.urdf) is where the planar
//! kinematics in closed form put it: for states (θ1, θ2, φ) each link's frame sits at the pose
//! the lumped leg's chain gives from the URDF's lengths and bends, the body's pitch is φ, and the
//! passive foot takes the rest of the tilt (φ − θ1 − θ2).

mod support;

use support::leg_chain::{rotate, LegChain};
use upright_sim::{FilePlant, RobotDescription, Timing};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/doggo.urdf");

/// The chain robots/doggo.urdf describes: the knee and hip joints' heights and the foot, knee and
/// hip origins' pitch.
fn chain() -> LegChain {
    let d = RobotDescription::load(URDF).expect("robots/doggo.urdf is valid");
    let joint = |name: &str| d.find_joint(name).expect("joint").origin.clone();
    LegChain {
        shank: joint("knee").xyz.0[2],
        thigh: joint("hip").xyz.0[2],
        pitch: [
            joint("foot").rpy.0[1],
            joint("knee").rpy.0[1],
            joint("hip").rpy.0[1],
        ],
    }
}

#[test]
fn the_links_sit_where_the_closed_form_chain_puts_them() {
    let config = support::robot("doggo.toml");
    let dt = Timing::new(*config.loop_.rate_hz.get_ref(), 1e-3)
        .expect("timing")
        .physics_dt;
    let mut plant = FilePlant::new(&config, dt).expect("Doggo's files build");
    let chain = chain();
    let mut worst = 0.0_f64;
    for q in [
        [0.0, 0.0, 0.0],
        [0.2, 0.1, 0.05],
        [-0.3, 0.25, -0.1],
        [0.5, -0.4, 0.2],
    ] {
        plant.set_state(&[q[0], q[1], q[2], 0.0, 0.0, 0.0]);
        let poses = chain.poses(q);
        let world = plant.world();
        let origin = |link: &str| {
            let t = world.body(world.link(link).expect("link")).translation();
            [t.x as f64, t.z as f64]
        };
        let foot = origin("shank");
        for (pose, link) in poses.iter().zip(["shank", "thigh", "body"]) {
            let at = origin(link);
            let (x, z) = (at[0] - foot[0], at[1] - foot[1]);
            let (pitch, _) = plant.link_motion(link).expect("link");
            let err = (x - pose.origin[0])
                .abs()
                .max((z - pose.origin[1]).abs())
                .max((pitch - pose.angle).abs());
            println!(
                "q {q:?} {link}: sim ({x:.6}, {z:.6}) m at {pitch:.6} rad, closed form \
                 ({:.6}, {:.6}) at {:.6}",
                pose.origin[0], pose.origin[1], pose.angle
            );
            worst = worst.max(err);
        }
        // The body's own pitch is φ, and the state reads back as set.
        assert!((poses[2].angle - q[2]).abs() < 1e-12);
        let x = plant.state();
        for i in 0..3 {
            assert!((x[i] - q[i]).abs() < 1e-5, "{x:?} against {q:?}");
        }
    }
    assert!(worst < 1e-5, "largest difference {worst:e}");
}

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
    assert!((rotate(0.06, [0.0, 0.162])[0] - p[1].origin[0]).abs() < 1e-15);
}
