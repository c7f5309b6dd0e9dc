//! With torque off Bbot falls as a real robot whose safety layer cut the motors: a disabled
//! XM430's H-bridge floats, so the wheels turn freely (no drive, no back-EMF braking) and the
//! robot is an inverted pendulum on free rolling wheels.
//!
//! The reference fall time comes from that pendulum's equations of motion, written here from the
//! URDF's masses, inertias and wheel radius and integrated with RK4: nothing of the simulation
//! but the file it reads.

use upright_sim::RobotDescription;
use urdf_rs::Geometry;

mod falls;
use falls::{bbot_fall_time, END, START};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/bbot.urdf");
const G: f64 = 9.81;

/// The sagittal constants of the wheel-free pendulum, from the URDF.
struct Pendulum {
    /// Body mass (kg).
    body_mass: f64,
    /// Height of the body's centre of mass above the axle (m).
    com_height: f64,
    /// Body pitch inertia about its centre of mass (kg·m²).
    body_inertia: f64,
    /// Mass that translates with the axle, wheel spin inertia included (kg): M + 2m + 2I/r².
    rolling_mass: f64,
}

impl Pendulum {
    fn from_urdf(path: &str) -> Self {
        let d = RobotDescription::load(path).expect("robots/bbot.urdf is valid");
        let link = |name: &str| {
            d.robot
                .links
                .iter()
                .find(|l| l.name == name)
                .unwrap_or_else(|| panic!("link {name} in bbot.urdf"))
        };
        let body = link("body");
        let wheels = [link("wheel_left"), link("wheel_right")];
        let mut rolling_mass = body.inertial.mass.value;
        for wheel in wheels {
            let Some(Geometry::Sphere { radius }) = wheel.collision.first().map(|c| &c.geometry)
            else {
                panic!("wheel {} has a sphere collision", wheel.name);
            };
            let spin = wheel.inertial.inertia.iyy;
            rolling_mass += wheel.inertial.mass.value + spin / (radius * radius);
        }
        Self {
            body_mass: body.inertial.mass.value,
            com_height: body.inertial.origin.xyz.0[2],
            body_inertia: body.inertial.inertia.iyy,
            rolling_mass,
        }
    }

    /// Pitch acceleration at pitch `psi` and rate `rate`, eliminating the axle's acceleration.
    ///
    /// With x the axle position, free wheels leave no torque between wheel and body:
    ///   M_r ẍ + m l cos ψ ψ̈ − m l sin ψ ψ̇² = 0
    ///   m l cos ψ ẍ + (I + m l²) ψ̈ − m g l sin ψ = 0
    fn pitch_acceleration(&self, psi: f64, rate: f64) -> f64 {
        let (m, l) = (self.body_mass, self.com_height);
        let (s, c) = psi.sin_cos();
        let a11 = self.rolling_mass;
        let a12 = m * l * c;
        let a22 = self.body_inertia + m * l * l;
        let b1 = m * l * s * rate * rate;
        let b2 = m * G * l * s;
        (a11 * b2 - a12 * b1) / (a11 * a22 - a12 * a12)
    }

    /// The linearized growth rate about upright (1/s).
    fn unstable_eigenvalue(&self) -> f64 {
        (self.pitch_acceleration(1e-6, 0.0) / 1e-6).sqrt()
    }

    /// Time from `START` at rest to `END` (s), RK4 at 10 µs.
    fn fall_time(&self) -> f64 {
        let h = 1e-5;
        let f = |s: [f64; 2]| [s[1], self.pitch_acceleration(s[0], s[1])];
        let (mut t, mut s) = (0.0, [START, 0.0]);
        while s[0] < END {
            let k1 = f(s);
            let k2 = f([s[0] + 0.5 * h * k1[0], s[1] + 0.5 * h * k1[1]]);
            let k3 = f([s[0] + 0.5 * h * k2[0], s[1] + 0.5 * h * k2[1]]);
            let k4 = f([s[0] + h * k3[0], s[1] + h * k3[1]]);
            let next = [
                s[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                s[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            ];
            if next[0] >= END {
                return t + h * (END - s[0]) / (next[0] - s[0]);
            }
            (t, s) = (t + h, next);
        }
        t
    }
}

#[test]
fn torque_off_falls_like_a_pendulum_on_free_wheels() {
    let pendulum = Pendulum::from_urdf(URDF);
    let expected = pendulum.fall_time();
    let simulated = bbot_fall_time();
    let err = (simulated - expected).abs() / expected;
    println!(
        "fall {START} -> {END} rad, torque off: sim {simulated:.4} s, free-wheel pendulum \
         {expected:.4} s ({:.2} %); pendulum eigenvalue {:.2} rad/s",
        100.0 * err,
        pendulum.unstable_eigenvalue()
    );
    assert!(
        err < 0.02,
        "sim {simulated:.4} s vs analytical {expected:.4} s"
    );
}

#[test]
fn free_wheel_pendulum_matches_its_closed_form_eigenvalue() {
    // λ² = m g l / (I + m l² − (m l)²/M_r): a check on the reference itself.
    let p = Pendulum::from_urdf(URDF);
    let ml = p.body_mass * p.com_height;
    let closed = (ml * G / (p.body_inertia + ml * p.com_height - ml * ml / p.rolling_mass)).sqrt();
    assert!((p.unstable_eigenvalue() - closed).abs() < 1e-4 * closed);
    assert!((closed - 13.63).abs() < 0.01, "{closed}");
}
