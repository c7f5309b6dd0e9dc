//! What the ODrive backend tests share: a robot file's boards emulated in memory behind links
//! that can lose replies, the MoCap radio as bytes the test pushes, and the radio's packets.

#![allow(dead_code)] // each test file uses part of this

use std::collections::VecDeque;
use std::time::Duration;

use upright::backend::{emulated_boards, FileOdrive, FileOdriveBus};
use upright_drivers::odrive::mocap::{Quaternion, RigidBodyPose};
use upright_drivers::odrive::{
    ClientConfig, EmulatedOdrive, Framing, Link, LoopbackTransport, OdriveError, Transport,
};

/// A loopback board link that can lose the responses of the next few batches.
pub struct Lossy {
    pub inner: LoopbackTransport,
    /// Reads still to lose (each drains what the board sent and times out).
    pub lose_reads: u32,
}

impl Transport for Lossy {
    fn write(&mut self, bytes: &[u8]) -> Result<(), OdriveError> {
        self.inner.write(bytes)
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, OdriveError> {
        if self.lose_reads > 0 {
            self.lose_reads -= 1;
            while self.inner.read(buf, timeout).is_ok() {}
            return Err(OdriveError::TransportTimeout { waited: timeout });
        }
        self.inner.read(buf, timeout)
    }
}

/// The MoCap radio in memory: bytes pushed by the test.
#[derive(Default)]
pub struct Radio(pub VecDeque<u8>);

impl Transport for Radio {
    fn write(&mut self, _: &[u8]) -> Result<(), OdriveError> {
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, OdriveError> {
        if self.0.is_empty() {
            return Err(OdriveError::TransportTimeout { waited: timeout });
        }
        let n = buf.len().min(self.0.len());
        for (slot, byte) in buf.iter_mut().zip(self.0.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

/// The backend on boards and a radio in memory.
pub type MemoryOdrive = FileOdrive<Lossy, Radio>;

/// Each emulated board behind a link that loses nothing yet.
pub fn links(devices: Vec<EmulatedOdrive>) -> Vec<Lossy> {
    devices
        .into_iter()
        .map(|device| Lossy {
            inner: LoopbackTransport::new(device, Link::Stream),
            lose_reads: 0,
        })
        .collect()
}

/// The stream-framed client every test uses.
pub fn client() -> ClientConfig {
    ClientConfig::new(Framing::Stream)
}

/// The backend connected to the boards `bus` declares, emulated, with an empty radio.
pub fn connect_memory(bus: FileOdriveBus) -> MemoryOdrive {
    let devices = emulated_boards(&bus).unwrap();
    MemoryOdrive::connect_with_mocap(links(devices), Some(Radio::default()), bus, &client())
        .unwrap()
}

/// The emulated board `board` behind the backend.
pub fn device(backend: &mut MemoryOdrive, board: usize) -> &mut EmulatedOdrive {
    backend
        .client_mut(board)
        .unwrap()
        .transport_mut()
        .inner
        .device_mut()
}

/// The radio's packet of body 1 pitched `phi` (rad) about y.
pub fn mocap_packet(sequence: u8, phi: f32) -> [u8; 32] {
    RigidBodyPose {
        body_id: 1,
        sequence,
        position: [0.0; 3],
        orientation: Quaternion {
            w: (phi / 2.0).cos(),
            x: 0.0,
            y: (phi / 2.0).sin(),
            z: 0.0,
        },
    }
    .encode()
}

/// Puts `bytes` on the radio.
pub fn push(backend: &mut MemoryOdrive, bytes: &[u8]) {
    backend.mocap_mut().unwrap().source_mut().0.extend(bytes);
}
