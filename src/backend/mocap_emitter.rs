//! The emulated MoCap radio: samples a simulated rigid body's pitch at the MoCap rate, loses a
//! configured fraction of packets (their sequence numbers are used up, so the receiver sees
//! the gap), delivers the rest after a configured latency as the driver's 32-byte rigid-body
//! packets ([`RigidBodyPose::encode`]) on a byte stream, in simulation steps.

use std::collections::VecDeque;
use std::io::Write;
use upright_drivers::odrive::mocap::{Quaternion, RigidBodyPose, MOCAP_PACKET_LEN};
use upright_sim::rng::SimRng;

/// Random stream of the packet losses (apart from the simulation's own streams).
const LOSS_STREAM: u64 = 0x004D_6F43_6170;

/// How the radio behaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapEmission {
    /// Frame rate (Hz); about 100 on the report's Wi-Fi radio.
    pub rate_hz: f64,
    /// Delay from sample to delivery (s); about 50 ms on that radio.
    pub latency_s: f64,
    /// Fraction of packets lost (1-2 % on that radio).
    pub loss: f64,
    /// Seed of the losses.
    pub seed: u64,
    /// Rigid-body id in the packets.
    pub body_id: u8,
}

impl Default for MocapEmission {
    /// 100 Hz, 50 ms, 2 % lost, seed 0, body 1.
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            latency_s: 0.05,
            loss: 0.02,
            seed: 0,
            body_id: 1,
        }
    }
}

/// Counters of the radio.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MocapEmitterStats {
    /// Samples taken.
    pub sampled: u64,
    /// Samples lost on purpose ([`MocapEmission::loss`]).
    pub lost: u64,
    /// Packets written to the stream.
    pub delivered: u64,
    /// Packets corrupted on purpose ([`MocapEmitter::corrupt_next`]), delivered too.
    pub corrupted: u64,
    /// Packets the stream did not take (no reader, full buffer).
    pub refused: u64,
}

/// The radio, stepped with the simulation.
pub struct MocapEmitter {
    emission: MocapEmission,
    /// Control steps per sample and of latency.
    period_steps: u64,
    latency_steps: u64,
    rng: SimRng,
    sequence: u8,
    queue: VecDeque<(u64, [u8; MOCAP_PACKET_LEN])>,
    corrupt_pending: bool,
    stats: MocapEmitterStats,
}

impl MocapEmitter {
    /// A radio for a simulation stepped at `control_hz`.
    pub fn new(emission: MocapEmission, control_hz: f64) -> Self {
        let steps = |seconds: f64| (seconds * control_hz).round().max(0.0) as u64;
        Self {
            period_steps: steps(1.0 / emission.rate_hz.max(f64::MIN_POSITIVE)).max(1),
            latency_steps: steps(emission.latency_s),
            rng: SimRng::new(emission.seed, LOSS_STREAM),
            sequence: 0,
            queue: VecDeque::new(),
            corrupt_pending: false,
            stats: MocapEmitterStats::default(),
            emission,
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> MocapEmitterStats {
        self.stats
    }

    /// At step `step`, with the body's pitch `phi` (rad): samples when due, then writes every packet
    /// whose delivery time has come to `out`.
    pub fn step(&mut self, step: u64, phi: f64, out: Option<&mut dyn Write>) {
        if step % self.period_steps == 0 {
            self.sample(step, phi);
        }
        let mut out = out;
        while let Some(&(due, packet)) = self.queue.front() {
            if due > step {
                break;
            }
            self.queue.pop_front();
            let mut packet = packet;
            if std::mem::take(&mut self.corrupt_pending) {
                packet[MOCAP_PACKET_LEN - 1] ^= 0x5A;
                self.stats.corrupted += 1;
            }
            let taken = out.as_mut().is_some_and(|w| w.write_all(&packet).is_ok());
            if taken {
                self.stats.delivered += 1;
            } else {
                self.stats.refused += 1;
            }
        }
    }

    /// Corrupts the next packet delivered (one byte flipped, so its CRC fails).
    pub fn corrupt_next(&mut self) {
        self.corrupt_pending = true;
    }

    fn sample(&mut self, step: u64, phi: f64) {
        self.stats.sampled += 1;
        let sequence = self.sequence;
        self.sequence = self.sequence.wrapping_add(1);
        if self.rng.chance(self.emission.loss) {
            self.stats.lost += 1;
            return;
        }
        let half = (phi / 2.0) as f32;
        let pose = RigidBodyPose {
            body_id: self.emission.body_id,
            sequence,
            position: [0.0, 0.0, 0.0],
            orientation: Quaternion {
                w: half.cos(),
                x: 0.0,
                y: half.sin(),
                z: 0.0,
            },
        };
        self.queue
            .push_back((step + self.latency_steps, pose.encode()));
    }
}
