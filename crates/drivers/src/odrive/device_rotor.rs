//! An unloaded motor on an emulated axis, as on a bench: a rotor with inertia and viscous
//! friction that the axis's torque turns while it is in closed loop, and an encoder that reports
//! it, in the firmware's units, either way round. A board with no physics coupled to it uses
//! this so that a probe of an axis sees its encoder move; an encoder mounted the other way
//! round (reversed) is how a flipped direction is emulated.

use std::f64::consts::TAU;

/// Rotor inertia (kg·m²), about a 5065-size outrunner's.
pub const ROTOR_INERTIA: f64 = 1e-4;
/// Viscous friction (N·m·s/rad): 0.08 N·m (2 A at 0.04 N·m/A) settles at 8 rad/s.
pub const ROTOR_DAMPING: f64 = 1e-2;

/// One rotor and how its encoder is mounted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rotor {
    /// +1: positive torque turns the encoder positive; -1: the encoder is reversed.
    encoder_sign: f64,
    /// Encoder units per turn (1 for turns, the CPR for counts).
    units_per_turn: f64,
    /// Shaft angle (rad).
    angle: f64,
    /// Shaft speed (rad/s).
    velocity: f64,
}

impl Rotor {
    /// A rotor at rest at angle zero.
    pub(crate) const fn new(reversed: bool, units_per_turn: f64) -> Self {
        Self {
            encoder_sign: if reversed { -1.0 } else { 1.0 },
            units_per_turn,
            angle: 0.0,
            velocity: 0.0,
        }
    }

    /// Advances `dt` seconds under `torque` (N·m), solved exactly for constant torque so that
    /// any step, however long the serving thread was away, is stable and turns the shaft the
    /// way the torque pushes it.
    pub(crate) fn advance(&mut self, torque: f64, dt: f64) {
        if !(dt > 0.0 && torque.is_finite()) {
            return;
        }
        let time_constant = ROTOR_INERTIA / ROTOR_DAMPING;
        let terminal = torque / ROTOR_DAMPING;
        let decay = (-dt / time_constant).exp();
        let excess = self.velocity - terminal;
        self.angle += terminal * dt + excess * time_constant * (1.0 - decay);
        self.velocity = terminal + excess * decay;
    }

    /// The encoder's position and velocity, in its units.
    pub(crate) fn encoder(&self) -> (f32, f32) {
        let scale = self.encoder_sign * self.units_per_turn / TAU;
        ((scale * self.angle) as f32, (scale * self.velocity) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_turns_the_encoder_its_way_whatever_the_step() {
        for dt in [1e-4, 0.01, 5.0] {
            let mut forward = Rotor::new(false, 1.0);
            forward.advance(0.08, dt);
            assert!(forward.encoder().0 > 0.0, "dt {dt}");
            let mut reversed = Rotor::new(true, 8192.0);
            reversed.advance(0.08, dt);
            assert!(reversed.encoder().0 < 0.0, "dt {dt}");
        }
    }

    #[test]
    fn settles_at_torque_over_damping() {
        let mut rotor = Rotor::new(false, TAU);
        rotor.advance(0.08, 10.0);
        assert!((rotor.encoder().1 - 8.0).abs() < 1e-4);
    }
}
