//! ODrive native protocol ("fibre legacy protocol", firmware 0.4.x and 0.5.x).
//!
//! Layers, bottom up (see `shared/specs/odrive-native-protocol.md`):
//! * [`crc`]: CRC-8 / CRC-16 of the stream framing and the JSON CRC.
//! * [`packet`]: request and response packets, sequence numbers.
//! * [`stream`]: stream framing (UART) and USB packet framing, with a resynchronizing decoder.
//! * [`value`], [`endpoints`], [`firmware`], [`cache`]: the endpoint table from the JSON,
//!   typed values, 0.4.x vs 0.5.x naming, and a cache keyed by JSON CRC.
//! * [`transport`], [`batch`], [`client`]: the transport-agnostic client with pipelining.
//! * [`device`], [`device_tree`], [`loopback`]: an emulated ODrive and an in-memory transport.
//! * [`error_bits`]: the names of the error bits, as each firmware family names them.
//! * [`mocap`]: Doggo's 32-byte motion-capture rigid-body packets.
//! * [`serial_transport`], [`usb_transport`]: the real links (serial port with stream framing,
//!   USB bulk on the native interface with packet framing).
//! * `pty_server`, `emulate` (unix): emulated ODrives served over pseudo-terminals (with an
//!   optional `ServeHook` run in the serving thread, where a physics simulation steps in
//!   lockstep with the host, and `StreamPty` for plain byte streams such as MoCap), and the
//!   `upright emulate odrive` entry point.
//!
//! Wiring a real link: implement [`Transport`] for the serial port (stream framing) or the USB
//! bulk endpoints 0x03/0x83 of interface 2 (packet framing, one transfer per call), build a
//! [`Client`] with [`ClientConfig::new`], [`Client::connect_cached`], resolve a [`Batch`] once
//! from [`Client::table`] with names from [`FirmwareVersion::axis_path`], and run it each cycle
//! with [`Client::run_pipelined`].
//!
//! Captured vectors (`shared/specs/odrive-vectors.json`) replay byte-exact in both directions
//! against [`EmulatedOdrive`] serving the spec's test tree, with two documented exceptions:
//! the pipelining capture used seqs 0x0100.., which lack the 0x0080 bit this client always sets
//! (the device side replays exactly; the client's frames match except for the seq), and the
//! reference client numbered one request more than this one between the JSON download and the
//! serial-number read (that exchange replays exactly at the device).

pub mod axis_cycle;
pub mod batch;
pub mod cache;
pub mod client;
pub mod crc;
pub mod device;
mod device_axis;
mod device_rotor;
mod device_store;
pub mod device_tree;
mod edit_distance;
#[cfg(unix)]
pub mod emulate;
pub mod endpoints;
pub mod error;
pub mod error_bits;
pub mod firmware;
mod firmware_parse;
pub mod loopback;
pub mod mocap;
pub mod packet;
#[cfg(unix)]
pub mod pty_server;
pub mod serial_transport;
pub mod stream;
pub mod transport;
pub mod usb_transport;
pub mod value;

pub use axis_cycle::{AxisCycle, AxisReading};
pub use batch::{Batch, BatchSlot};
pub use cache::EndpointCache;
pub use client::{Client, ClientConfig, ClientStats, TableSource};
pub use device::{DeviceConfig, EmulatedOdrive, Link};
#[cfg(unix)]
pub use emulate::{serve_device_until_stopped, serve_until_stopped, EmulatorOptions};
pub use endpoints::{Access, Argument, Endpoint, EndpointTable, Function, Property};
pub use error::OdriveError;
pub use firmware::{AxisSignal, FirmwareVersion};
pub use loopback::LoopbackTransport;
#[cfg(unix)]
pub use pty_server::{PtyServer, PtyServerStats, ServeHook, SharedOdrive, StreamPty};
pub use serial_transport::SerialTransport;
pub use stream::{FrameDecoder, Framing, StreamDecoder};
pub use transport::Transport;
pub use usb_transport::{UsbSelector, UsbTransport};
pub use value::{Value, ValueType};
