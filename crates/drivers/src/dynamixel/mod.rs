//! Dynamixel Protocol 2.0: packet framing (CRC-16, byte stuffing), typed instruction and status
//! packets for every instruction, a streaming decoder, the XM430-W210 control table with unit
//! conversions, a wire-time model of a control cycle, an emulated multi-servo XM430 bus, and the
//! register map of an IMU on the same bus (emulated too).
//!
//! Encoding writes into caller-provided buffers and decoding borrows the received bytes, so a
//! control cycle (a Sync Write plus a Fast Sync Read) allocates nothing.
//!
//! One Bbot cycle against the emulated bus (a serial port would sit where `receive` is):
//!
//! ```
//! use upright_drivers::dynamixel::device::EmulatedBus;
//! use upright_drivers::dynamixel::fast_read::decode_reply;
//! use upright_drivers::dynamixel::{
//!     control_table::address, Instruction, InstructionPacket, PresentState, Records,
//!     StreamDecoder, SyncWriteRecord,
//! };
//!
//! let mut bus = EmulatedBus::with_ids(&[1, 2]);
//! let ids = [1, 2];
//! let mut tx = [0u8; 64];
//!
//! // Sync Write of Goal PWM: no reply.
//! let (left, right) = (300i16.to_le_bytes(), (-300i16).to_le_bytes());
//! let records = [SyncWriteRecord { id: 1, data: &left }, SyncWriteRecord { id: 2, data: &right }];
//! let write = InstructionPacket::broadcast(Instruction::SyncWrite {
//!     address: address::GOAL_PWM,
//!     length: 2,
//!     records: Records::new(&records),
//! });
//! let n = write.encode(&mut tx)?;
//! assert!(bus.receive(&tx[..n]).is_empty());
//!
//! // Fast Sync Read of Present PWM, Current, Velocity, Position (124, 12 bytes).
//! let read = InstructionPacket::broadcast(Instruction::FastSyncRead {
//!     address: PresentState::ADDRESS,
//!     length: PresentState::LEN as u16,
//!     ids: &ids,
//! });
//! let n = read.encode(&mut tx)?;
//! let rx: Vec<u8> = bus.receive(&tx[..n]).into_iter().flat_map(|reply| reply.bytes).collect();
//!
//! let mut decoder = StreamDecoder::new();
//! let mut states = Vec::new();
//! decoder.feed_all(&rx, |frame| {
//!     let frame = frame.expect("valid reply");
//!     let targets = read.instruction.read_targets().expect("a read");
//!     for block in decode_reply(&frame, targets).expect("matches the request") {
//!         let block = block.expect("block CRC ok");
//!         states.push((block.id, PresentState::from_le_bytes(block.data).expect("12 bytes")));
//!     }
//! });
//! assert_eq!(states.len(), 2);
//! # Ok::<(), upright_drivers::dynamixel::Error>(())
//! ```

pub mod control_table;
pub mod crc;
pub mod decoder;
pub mod device;
pub mod emulated_transport;
pub mod error;
pub mod fast_read;
pub mod imu_registers;
pub mod instruction;
pub mod latency_timer;
pub mod line_idle;
pub mod master;
pub mod packet;
pub mod present_state;
#[cfg(unix)]
pub mod pty_server;
pub mod records;
pub mod serial_transport;
pub mod status;
pub mod stuffing;
pub mod transport;
pub mod units;
mod wire_bytes;
pub mod wire_time;
pub mod xm430_setup;

pub use decoder::{DecoderStats, RejectedFrame, StreamDecoder};
pub use error::{Error, StatusError};
pub use fast_read::{FastReadBlock, FastReplyWriter};
pub use imu_registers::ImuState;
pub use instruction::{
    BackupOperation, FactoryResetScope, Instruction, InstructionPacket, ReadTarget,
};
pub use packet::{Frame, BROADCAST_ID};
pub use present_state::PresentState;
pub use records::{BulkReadRecord, BulkWriteRecord, Records, SyncWriteRecord};
pub use status::{ErrorField, PingReply, Status};

pub use emulated_transport::EmulatedTransport;
pub use latency_timer::LatencyTimer;
pub use master::{Alerts, Master, StateRead};
#[cfg(unix)]
pub use pty_server::{PtyServer, RunningServer};
pub use serial_transport::SerialTransport;
pub use transport::Transport;
pub use xm430_setup::Xm430Setup;
