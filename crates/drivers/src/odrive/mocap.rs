//! Doggo's motion-capture rigid-body packet, streamed over a LoRa radio (robots.md: 32 bytes =
//! 4 bytes of rigid-body information, 3 × f32 position, 4 × f32 quaternion), with a streaming
//! decoder that finds packets in a byte stream and reports dropped and corrupted ones.
//!
//! The 4 header bytes are not documented by the Doggo team; this layout is ours:
//!
//! | byte | field |
//! |---|---|
//! | 0 | sync `0x4D` (`'M'`) |
//! | 1 | rigid-body id |
//! | 2 | sequence number, +1 per packet per body, wrapping at 256 |
//! | 3 | CRC-8 (poly 0x37, init 0x42, as the ODrive stream header) over bytes 0–2 and 4–31 |
//! | 4–15 | position x, y, z (f32 little-endian, metres) |
//! | 16–31 | orientation quaternion x, y, z, w (f32 little-endian, the OptiTrack NatNet order) |
//!
//! The sequence number makes radio drops (1–2 % on Doggo) visible as gaps; the CRC rejects
//! corrupted packets and, with the sync byte, lets the decoder resynchronize byte by byte.

use std::collections::BTreeMap;

use super::crc::{crc8, CRC8_INIT};
use super::error::OdriveError;

/// Bytes per packet.
pub const MOCAP_PACKET_LEN: usize = 32;
/// First byte of every packet.
pub const MOCAP_SYNC: u8 = 0x4D;
/// Offset of the checksum byte.
const CHECKSUM_OFFSET: usize = 3;

/// A unit quaternion, `w + x i + y j + z k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    /// Scalar part.
    pub w: f32,
    /// i component.
    pub x: f32,
    /// j component.
    pub y: f32,
    /// k component.
    pub z: f32,
}

impl Quaternion {
    /// Pitch in radians: the rotation about the body y axis in the Z-Y-X (yaw-pitch-roll)
    /// convention, in [-π/2, π/2]. The quaternion is normalized first; `None` if it is zero or
    /// not finite, so a bad sample cannot reach the estimator as a number.
    pub fn pitch(&self) -> Option<f32> {
        let norm_sq = self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z;
        if !norm_sq.is_finite() || norm_sq < f32::EPSILON {
            return None;
        }
        let sine = 2.0 * (self.w * self.y - self.z * self.x) / norm_sq;
        Some(sine.clamp(-1.0, 1.0).asin())
    }
}

/// One rigid-body sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyPose {
    /// Rigid-body id.
    pub body_id: u8,
    /// Per-body sequence number.
    pub sequence: u8,
    /// Position (m).
    pub position: [f32; 3],
    /// Orientation.
    pub orientation: Quaternion,
}

impl RigidBodyPose {
    /// The 32-byte packet.
    pub fn encode(&self) -> [u8; MOCAP_PACKET_LEN] {
        let mut packet = [0u8; MOCAP_PACKET_LEN];
        packet[0] = MOCAP_SYNC;
        packet[1] = self.body_id;
        packet[2] = self.sequence;
        let q = self.orientation;
        let floats = self.position.into_iter().chain([q.x, q.y, q.z, q.w]);
        for (chunk, value) in packet[4..].chunks_exact_mut(4).zip(floats) {
            chunk.copy_from_slice(&value.to_le_bytes());
        }
        packet[CHECKSUM_OFFSET] = checksum(&packet);
        packet
    }

    /// Decodes one packet (e.g. a UDP datagram), checking sync byte and CRC.
    pub fn decode(bytes: &[u8]) -> Result<Self, OdriveError> {
        let packet: &[u8; MOCAP_PACKET_LEN] =
            bytes.try_into().map_err(|_| OdriveError::PacketTooShort {
                actual: bytes.len(),
                minimum: MOCAP_PACKET_LEN,
            })?;
        let [sync, body_id, sequence, received, ..] = *packet;
        if sync != MOCAP_SYNC {
            return Err(OdriveError::MocapSync {
                actual: sync,
                expected: MOCAP_SYNC,
            });
        }
        let expected = checksum(packet);
        if received != expected {
            return Err(OdriveError::MocapChecksum {
                actual: received,
                expected,
            });
        }
        let mut floats = [0f32; 7];
        for (value, chunk) in floats.iter_mut().zip(packet[4..].chunks_exact(4)) {
            *value = f32::from_le_bytes(chunk.try_into().unwrap_or_default());
        }
        let [px, py, pz, x, y, z, w] = floats;
        Ok(Self {
            body_id,
            sequence,
            position: [px, py, pz],
            orientation: Quaternion { w, x, y, z },
        })
    }

    /// Body pitch angle (rad), see [`Quaternion::pitch`].
    pub fn pitch(&self) -> Option<f32> {
        self.orientation.pitch()
    }
}

/// CRC-8 over the packet with the checksum byte skipped.
fn checksum(packet: &[u8; MOCAP_PACKET_LEN]) -> u8 {
    let (head, rest) = packet.split_at(CHECKSUM_OFFSET);
    crc8(crc8(CRC8_INIT, head), rest.get(1..).unwrap_or_default())
}

/// A decoded sample and what was lost before it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// The pose.
    pub pose: RigidBodyPose,
    /// Packets of this body missing since the previous one (sequence gap).
    pub missed_before: u8,
}

/// Counters of the MoCap stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MocapStats {
    /// Samples delivered.
    pub packets: u64,
    /// Packets inferred lost from sequence gaps.
    pub missed: u64,
    /// Candidates with the sync byte whose CRC failed.
    pub corrupted: u64,
    /// Packets repeated or arriving after a later one (not delivered).
    pub stale: u64,
    /// Bytes skipped while resynchronizing, and partial packets given up on an idle line.
    pub dropped_bytes: u64,
}

/// A sequence step beyond this is taken as an old packet arriving late, not as a gap.
const MAX_FORWARD_GAP: u8 = 128;

/// Streaming decoder for a byte stream of MoCap packets.
#[derive(Debug, Clone, Default)]
pub struct MocapDecoder {
    buf: Vec<u8>,
    last_sequence: BTreeMap<u8, u8>,
    stats: MocapStats,
}

impl MocapDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self {
            buf: Vec::with_capacity(MOCAP_PACKET_LEN),
            ..Self::default()
        }
    }

    /// Counters so far.
    pub const fn stats(&self) -> MocapStats {
        self.stats
    }

    /// Bytes held of a packet not complete yet.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// The stream went quiet (a radio burst ended, a read found nothing for a packet's air
    /// time): the partial packet held is given up and its bytes counted as dropped, so a false
    /// sync byte in noise cannot swallow the start of the next real packet. (Fewer than 32
    /// bytes hold no whole packet, so there is nothing to rescan.)
    pub fn line_idle(&mut self) {
        self.stats.dropped_bytes += self.buf.len() as u64;
        self.buf.clear();
    }

    /// Feeds received bytes; `on_sample` gets each valid, new sample in order.
    pub fn feed(&mut self, bytes: &[u8], mut on_sample: impl FnMut(MocapSample)) {
        self.feed_bytes(bytes, &mut on_sample);
    }

    /// Takes a trait object so that rescanning after a corrupt candidate can recurse; the depth
    /// is bounded because each level holds fewer than 32 bytes.
    fn feed_bytes(&mut self, bytes: &[u8], on_sample: &mut dyn FnMut(MocapSample)) {
        for &byte in bytes {
            if self.buf.is_empty() && byte != MOCAP_SYNC {
                self.stats.dropped_bytes += 1;
                continue;
            }
            self.buf.push(byte);
            if self.buf.len() == MOCAP_PACKET_LEN {
                self.take_packet(on_sample);
            }
        }
    }

    fn take_packet(&mut self, on_sample: &mut dyn FnMut(MocapSample)) {
        match RigidBodyPose::decode(&self.buf) {
            Ok(pose) => {
                self.buf.clear();
                if let Some(sample) = self.track_sequence(pose) {
                    self.stats.packets += 1;
                    on_sample(sample);
                }
            }
            Err(_) => {
                // Drop the sync byte only and rescan: a real packet may start inside this one.
                self.stats.corrupted += 1;
                self.stats.dropped_bytes += 1;
                let rest: Vec<u8> = self.buf.drain(..).skip(1).collect();
                self.feed_bytes(&rest, on_sample);
            }
        }
    }

    fn track_sequence(&mut self, pose: RigidBodyPose) -> Option<MocapSample> {
        let previous = self.last_sequence.get(&pose.body_id).copied();
        let step = previous.map_or(1, |last| pose.sequence.wrapping_sub(last));
        if step == 0 || step > MAX_FORWARD_GAP {
            self.stats.stale += 1;
            return None;
        }
        self.last_sequence.insert(pose.body_id, pose.sequence);
        let missed_before = step - 1;
        self.stats.missed += u64::from(missed_before);
        Some(MocapSample {
            pose,
            missed_before,
        })
    }
}
