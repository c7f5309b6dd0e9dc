//! A rigid body's pitch from the MoCap radio (Doggo's body angle, any robot file's link): whatever bytes the stream holds are drained
//! without waiting and fed to the driver's [`MocapDecoder`], which drops corrupted packets and
//! counts lost ones from sequence gaps. A cycle without a new intact sample of the robot's
//! body leaves the channel stale; the safety layer's stale-sensor watchdog decides.
//!
//! Two polls in a row that find no byte mean the radio has been quiet for two loop periods,
//! longer than any packet takes on the air: the decoder is told the line went idle, so a
//! partial packet begun by a false sync byte in noise cannot swallow the next real one.

use std::time::Duration;
use upright_drivers::odrive::mocap::{MocapDecoder, MocapStats};
use upright_drivers::odrive::{OdriveError, Transport};

/// Reads per poll at most, so a flooding stream cannot hold the cycle.
const MAX_READS_PER_POLL: usize = 16;
/// Bytes per read.
const READ_CHUNK: usize = 512;

/// The MoCap stream of one rigid body.
pub struct MocapStream<M: Transport> {
    source: M,
    decoder: MocapDecoder,
    body_id: u8,
    buf: [u8; READ_CHUNK],
    /// Polls in a row that found no byte.
    quiet_polls: u32,
}

impl<M: Transport> MocapStream<M> {
    /// Reads the samples of `body_id` from `source`.
    pub fn new(source: M, body_id: u8) -> Self {
        Self {
            source,
            decoder: MocapDecoder::new(),
            body_id,
            buf: [0; READ_CHUNK],
            quiet_polls: 0,
        }
    }

    /// The decoder's counters (samples, gaps, corrupted packets).
    pub fn stats(&self) -> MocapStats {
        self.decoder.stats()
    }

    /// The byte source (e.g. to inject bytes in tests).
    pub fn source_mut(&mut self) -> &mut M {
        &mut self.source
    }

    /// Drains the stream; returns the body's pitch (rad) in the newest intact sample, or
    /// `None` if none arrived since the last poll. An error is the port's (not a timeout).
    pub fn poll(&mut self) -> Result<Option<f64>, OdriveError> {
        let mut newest = None;
        let mut got = 0usize;
        for _ in 0..MAX_READS_PER_POLL {
            let received = match self.source.read(&mut self.buf, Duration::ZERO) {
                Ok(received) => received,
                Err(OdriveError::TransportTimeout { .. }) => break,
                Err(source) => return Err(source),
            };
            got += received;
            let body_id = self.body_id;
            let bytes = self.buf.get(..received).unwrap_or_default();
            self.decoder.feed(bytes, |sample| {
                if sample.pose.body_id == body_id {
                    if let Some(pitch) = sample.pose.pitch() {
                        newest = Some(f64::from(pitch));
                    }
                }
            });
            if received < self.buf.len() {
                break;
            }
        }
        self.quiet_polls = if got == 0 { self.quiet_polls + 1 } else { 0 };
        if self.quiet_polls == 2 {
            self.decoder.line_idle();
        }
        Ok(newest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;
    use upright_drivers::odrive::mocap::{Quaternion, RigidBodyPose, MOCAP_SYNC};

    /// Byte chunks handed out one per read; an empty queue times out.
    struct Chunks(VecDeque<Vec<u8>>);

    impl Transport for Chunks {
        fn write(&mut self, _: &[u8]) -> Result<(), OdriveError> {
            Ok(())
        }
        fn read(&mut self, buf: &mut [u8], _: Duration) -> Result<usize, OdriveError> {
            match self.0.pop_front() {
                Some(c) if !c.is_empty() => {
                    buf[..c.len()].copy_from_slice(&c);
                    Ok(c.len())
                }
                _ => Err(OdriveError::TransportTimeout {
                    waited: Duration::ZERO,
                }),
            }
        }
    }

    fn packet(sequence: u8) -> Vec<u8> {
        RigidBodyPose {
            body_id: 1,
            sequence,
            position: [0.0; 3],
            orientation: Quaternion {
                w: 1.0,
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
        }
        .encode()
        .to_vec()
    }

    #[test]
    fn a_false_sync_byte_before_a_quiet_spell_does_not_swallow_the_next_packet() {
        // Noise: a sync byte and a few bytes, then the radio is quiet for two polls, then a
        // real packet. Without the idle event the packet's first bytes would complete the
        // false start's 32-byte window.
        let noise = vec![MOCAP_SYNC, 1, 9, 0, 7];
        let chunks = VecDeque::from([noise, vec![], vec![], packet(0)]);
        let mut stream = MocapStream::new(Chunks(chunks), 1);
        let mut samples = Vec::new();
        for _ in 0..4 {
            samples.extend(stream.poll().ok().flatten());
        }
        assert_eq!(samples, vec![0.0], "the real packet was lost");
        assert_eq!(stream.stats().dropped_bytes, 5);
    }
}
