#![cfg(feature = "odrive")]
//! The client against the emulated device through in-memory transports: pipelined batches,
//! JSON download per firmware, the cache, and typed errors.

mod odrive_support;

use odrive_support::Recorder;
use upright_drivers::odrive::crc::crc16;
use upright_drivers::odrive::device::DeviceConfig;
use upright_drivers::odrive::firmware::AXIS_STATE_CLOSED_LOOP_CONTROL;
use upright_drivers::odrive::{
    AxisSignal, Batch, BatchSlot, Client, ClientConfig, EmulatedOdrive, EndpointCache,
    FirmwareVersion, Framing, Link, LoopbackTransport, OdriveError, TableSource, Value,
};

fn device(firmware: FirmwareVersion, axes: usize) -> EmulatedOdrive {
    EmulatedOdrive::new(DeviceConfig {
        axes,
        ..DeviceConfig::new(firmware)
    })
    .expect("built-in tree")
}

fn client(device: EmulatedOdrive, framing: Framing) -> Client<Recorder<LoopbackTransport>> {
    let link = match framing {
        Framing::Stream => Link::Stream,
        Framing::UsbPacket => Link::Usb,
    };
    Client::new(
        Recorder::new(LoopbackTransport::new(device, link)),
        ClientConfig::new(framing),
    )
}

fn path(firmware: FirmwareVersion, axis: usize, signal: AxisSignal) -> String {
    firmware
        .axis_path(axis, signal)
        .expect("signal exists in this firmware")
}

/// The Doggo cycle: 4 axes, read position and velocity, write the command: 12 requests.
struct Cycle {
    batch: Batch,
    positions: Vec<BatchSlot>,
    velocities: Vec<BatchSlot>,
    commands: Vec<BatchSlot>,
}

fn cycle(client: &Client<Recorder<LoopbackTransport>>, firmware: FirmwareVersion) -> Cycle {
    let table = client.table().unwrap();
    let mut cycle = Cycle {
        batch: Batch::new(),
        positions: Vec::new(),
        velocities: Vec::new(),
        commands: Vec::new(),
    };
    for axis in 0..4 {
        let b = &mut cycle.batch;
        cycle.positions.push(
            b.read(table, &path(firmware, axis, AxisSignal::PosEstimate))
                .unwrap(),
        );
        cycle.velocities.push(
            b.read(table, &path(firmware, axis, AxisSignal::VelEstimate))
                .unwrap(),
        );
        cycle.commands.push(
            b.write(
                table,
                &path(firmware, axis, AxisSignal::TorqueCommand),
                Value::Float(0.0),
            )
            .unwrap(),
        );
    }
    cycle
}

/// Connects, arms all four axes and sets distinct encoder readings.
fn armed_four_axis_client(
    firmware: FirmwareVersion,
    framing: Framing,
) -> Client<Recorder<LoopbackTransport>> {
    let mut client = client(device(firmware, 4), framing);
    client.connect().unwrap();
    for axis in 0..4 {
        client
            .write_number(&path(firmware, axis, AxisSignal::RequestedState), 8.0)
            .unwrap();
        let device = client.transport_mut().inner.device_mut();
        device
            .set_encoder(axis, axis as f32 + 0.25, -(axis as f32) - 0.5)
            .unwrap();
        assert_eq!(
            device.current_state(axis).unwrap(),
            AXIS_STATE_CLOSED_LOOP_CONTROL
        );
    }
    client
}

fn run_and_check(
    client: &mut Client<Recorder<LoopbackTransport>>,
    firmware: FirmwareVersion,
    pipelined: bool,
) -> usize {
    let mut cycle = cycle(client, firmware);
    for (axis, slot) in cycle.commands.iter().enumerate() {
        cycle
            .batch
            .set_value(*slot, Value::Float(0.1 * (axis as f32 + 1.0)))
            .unwrap();
    }
    let writes_before = client.transport_mut().writes();
    if pipelined {
        client.run_pipelined(&mut cycle.batch).unwrap();
    } else {
        client.run_sequential(&mut cycle.batch).unwrap();
    }
    for axis in 0..4 {
        let expected_pos = Value::Float(axis as f32 + 0.25);
        let expected_vel = Value::Float(-(axis as f32) - 0.5);
        assert_eq!(
            cycle.batch.value(cycle.positions[axis]),
            Some(expected_pos),
            "axis {axis}"
        );
        assert_eq!(
            cycle.batch.value(cycle.velocities[axis]),
            Some(expected_vel),
            "axis {axis}"
        );
        assert_eq!(
            cycle.batch.value(cycle.commands[axis]),
            None,
            "writes carry no value"
        );
        let device = client.transport_mut().inner.device();
        let command = 0.1 * (axis as f32 + 1.0);
        match firmware {
            FirmwareVersion::V0_5 => assert_eq!(device.commanded_torque(axis).unwrap(), command),
            FirmwareVersion::V0_4 => assert_eq!(device.commanded_current(axis).unwrap(), command),
        }
    }
    client.transport_mut().writes() - writes_before
}

#[test]
fn pipelined_batch_of_twelve_returns_the_right_values_in_one_burst() {
    for firmware in [FirmwareVersion::V0_5, FirmwareVersion::V0_4] {
        let mut client = armed_four_axis_client(firmware, Framing::Stream);
        assert_eq!(
            run_and_check(&mut client, firmware, true),
            1,
            "{firmware}: one write for 12 requests"
        );
        assert_eq!(
            run_and_check(&mut client, firmware, false),
            12,
            "{firmware}: one write per request"
        );
        assert_eq!(client.stats().stale_responses, 0);
        assert_eq!(client.stats().requests, client.stats().responses);
    }
}

#[test]
fn batches_work_over_usb_and_split_stream_reads() {
    let mut usb = armed_four_axis_client(FirmwareVersion::V0_5, Framing::UsbPacket);
    assert_eq!(
        run_and_check(&mut usb, FirmwareVersion::V0_5, true),
        12,
        "USB: one transfer per request"
    );
    let mut split = armed_four_axis_client(FirmwareVersion::V0_5, Framing::Stream);
    split.transport_mut().inner.set_max_read_len(3);
    assert_eq!(run_and_check(&mut split, FirmwareVersion::V0_5, true), 1);
}

#[test]
fn json_download_uses_the_chunk_size_of_each_firmware_and_link() {
    let cases = [
        (FirmwareVersion::V0_4, Framing::Stream, 30),
        (FirmwareVersion::V0_4, Framing::UsbPacket, 30),
        (FirmwareVersion::V0_5, Framing::Stream, 125),
        (FirmwareVersion::V0_5, Framing::UsbPacket, 61),
    ];
    for (firmware, framing, chunk) in cases {
        let device = device(firmware, 2);
        let json = device.json().to_vec();
        let mut client = client(device, framing);
        assert_eq!(
            client.download_json().unwrap(),
            json,
            "{firmware} {framing:?}"
        );
        assert_eq!(
            client.stats().requests as usize,
            json.len().div_ceil(chunk) + 1,
            "{firmware} {framing:?}"
        );
    }
}

#[test]
fn json_version_id_exists_only_on_0_5() {
    let device05 = device(FirmwareVersion::V0_5, 2);
    let crc = device05.json_crc();
    let expected = (u32::from(crc) << 16) | u32::from(crc16(crc, device05.json()));
    assert_eq!(
        client(device05, Framing::Stream).json_version_id().unwrap(),
        Some(expected)
    );
    assert_eq!(
        client(device(FirmwareVersion::V0_4, 2), Framing::Stream)
            .json_version_id()
            .unwrap(),
        None
    );
}

#[test]
fn cache_skips_the_download_when_the_crc_matches() {
    let dir = std::env::temp_dir().join(format!(
        "upright-odrive-client-cache-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    for firmware in [FirmwareVersion::V0_5, FirmwareVersion::V0_4] {
        let cache = EndpointCache::new(dir.join(format!("{firmware}.json")));
        let mut first = client(device(firmware, 2), Framing::Stream);
        assert_eq!(first.connect_cached(&cache).unwrap(), TableSource::Download);
        let downloaded = first.stats().requests;
        let mut second = client(device(firmware, 2), Framing::Stream);
        assert_eq!(
            second.connect_cached(&cache).unwrap(),
            TableSource::Cache,
            "{firmware}"
        );
        // The CRC check (version id; on 0.4.x also a probe read), then two version reads.
        let expected_requests = match firmware {
            FirmwareVersion::V0_5 => 3,
            FirmwareVersion::V0_4 => 4,
        };
        assert_eq!(second.stats().requests, expected_requests, "{firmware}");
        assert_eq!(second.firmware(), Some(firmware));
        assert!(downloaded > 10);
        assert_eq!(second.read("vbus_voltage").unwrap(), Value::Float(24.0));
        // A device with a different tree (4 axes) has another CRC: the cache is refreshed.
        let mut other = client(device(firmware, 4), Framing::Stream);
        assert_eq!(
            other.connect_cached(&cache).unwrap(),
            TableSource::Download,
            "{firmware}"
        );
        assert!(other
            .table()
            .unwrap()
            .contains("axis3.encoder.pos_estimate"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn connect_reads_the_firmware_version() {
    for firmware in [FirmwareVersion::V0_4, FirmwareVersion::V0_5] {
        let mut client = client(device(firmware, 2), Framing::Stream);
        client.connect().unwrap();
        assert_eq!(client.firmware(), Some(firmware));
    }
    // The version registers win over the names: a 0.5.x-named tree reporting 0.4.
    let mut client = client(device(FirmwareVersion::V0_5, 2), Framing::Stream);
    let device = client.transport_mut().inner.device_mut();
    device.set_value("fw_version_minor", Value::U8(4)).unwrap();
    client.connect().unwrap();
    assert_eq!(client.firmware(), Some(FirmwareVersion::V0_4));
}

#[test]
fn typed_errors_for_misuse() {
    let mut client = client(device(FirmwareVersion::V0_5, 2), Framing::Stream);
    assert_eq!(client.read("vbus_voltage"), Err(OdriveError::NotConnected));
    client.connect().unwrap();
    assert_eq!(
        client.write("axis0.controller.input_torque", Value::U8(1)),
        Err(OdriveError::TypeMismatch {
            name: "axis0.controller.input_torque".into(),
            actual: upright_drivers::odrive::ValueType::U8,
            expected: upright_drivers::odrive::ValueType::Float
        })
    );
    assert_eq!(
        client.write("vbus_voltage", Value::Float(1.0)),
        Err(OdriveError::ReadOnly {
            name: "vbus_voltage".into()
        })
    );
    assert_eq!(
        client.call("test_function", &[]),
        Err(OdriveError::ArgumentCount {
            name: "test_function".into(),
            actual: 0,
            expected: 1
        })
    );
    assert!(matches!(
        client.write_number("axis0.requested_state", 300.0),
        Err(OdriveError::ValueOutOfRange { value, .. }) if value == 300.0
    ));
    assert!(matches!(
        client.read("axis0.encoder.pos_estimat"),
        Err(OdriveError::UnknownEndpoint { .. })
    ));
    assert_eq!(
        client.stats().requests,
        client.stats().responses,
        "no misuse reached the wire"
    );
}

#[test]
fn functions_and_watchdog_through_the_client() {
    let firmware = FirmwareVersion::V0_5;
    let mut client = client(device(firmware, 2), Framing::Stream);
    client.connect().unwrap();
    assert_eq!(
        client.call("test_function", &[Value::I32(3)]).unwrap(),
        vec![Value::I32(3)]
    );
    assert_eq!(
        client.call("test_function", &[Value::I32(-1)]).unwrap(),
        vec![Value::I32(2)]
    );
    client
        .write(
            &path(firmware, 0, AxisSignal::EnableWatchdog),
            Value::Bool(true),
        )
        .unwrap();
    client
        .write(
            &path(firmware, 0, AxisSignal::WatchdogTimeout),
            Value::Float(0.1),
        )
        .unwrap();
    client
        .write_number(&path(firmware, 0, AxisSignal::RequestedState), 8.0)
        .unwrap();
    for _ in 0..5 {
        client.transport_mut().inner.device_mut().advance(0.06);
        client
            .call(&path(firmware, 0, AxisSignal::WatchdogFeed), &[])
            .unwrap();
    }
    assert_eq!(
        client
            .read_f32(&path(firmware, 0, AxisSignal::CurrentState))
            .unwrap(),
        8.0,
        "fed in time"
    );
    client.transport_mut().inner.device_mut().advance(0.11);
    assert_eq!(
        client
            .read_f32(&path(firmware, 0, AxisSignal::CurrentState))
            .unwrap(),
        1.0,
        "starved: idle"
    );
    assert_eq!(
        client.read(&path(firmware, 0, AxisSignal::Error)).unwrap(),
        Value::U32(0x800)
    );
    client.call("clear_errors", &[]).unwrap();
    assert_eq!(
        client.read(&path(firmware, 0, AxisSignal::Error)).unwrap(),
        Value::U32(0)
    );
}

/// A link that delivers each burst's responses in reverse order, preceded by a response to a
/// request nobody sent: the client must match by sequence number, not by position.
struct ReorderingLink {
    inner: LoopbackTransport,
    inbound: Vec<u8>,
}

impl upright_drivers::odrive::Transport for ReorderingLink {
    fn write(&mut self, bytes: &[u8]) -> Result<(), OdriveError> {
        self.inner.write(bytes)?;
        let mut raw = vec![0u8; self.inner.pending_bytes()];
        let len = self.inner.read(&mut raw, std::time::Duration::ZERO)?;
        let mut frames = odrive_support::stream_packets(&raw[..len]);
        frames.reverse();
        frames.insert(0, vec![0x7F, 0xFF, 1, 2, 3, 4]);
        for packet in frames {
            let mut frame = [0u8; 140];
            let len = upright_drivers::odrive::stream::encode_stream_frame(&packet, &mut frame)?;
            self.inbound.extend_from_slice(&frame[..len]);
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: std::time::Duration) -> Result<usize, OdriveError> {
        if self.inbound.is_empty() {
            return Err(OdriveError::TransportTimeout { waited: timeout });
        }
        let len = buf.len().min(self.inbound.len());
        buf[..len].copy_from_slice(&self.inbound[..len]);
        self.inbound.drain(..len);
        Ok(len)
    }
}

#[test]
fn responses_are_matched_by_sequence_number_not_order() {
    let firmware = FirmwareVersion::V0_5;
    let mut device = device(firmware, 4);
    for axis in 0..4 {
        device
            .set_encoder(axis, axis as f32 * 10.0, axis as f32 * -3.0)
            .unwrap();
    }
    let table = device.table().clone();
    let link = ReorderingLink {
        inner: LoopbackTransport::new(device, Link::Stream),
        inbound: Vec::new(),
    };
    let mut client = Client::new(link, ClientConfig::new(Framing::Stream));
    client.use_table(table.clone());
    let mut batch = Batch::new();
    let slots: Vec<(BatchSlot, BatchSlot)> = (0..4)
        .map(|axis| {
            let pos = batch
                .read(&table, &path(firmware, axis, AxisSignal::PosEstimate))
                .unwrap();
            let vel = batch
                .read(&table, &path(firmware, axis, AxisSignal::VelEstimate))
                .unwrap();
            (pos, vel)
        })
        .collect();
    client.run_pipelined(&mut batch).unwrap();
    for (axis, (pos, vel)) in slots.into_iter().enumerate() {
        assert_eq!(batch.value(pos), Some(Value::Float(axis as f32 * 10.0)));
        assert_eq!(batch.value(vel), Some(Value::Float(axis as f32 * -3.0)));
    }
    assert_eq!(client.stats().stale_responses, 1);
    assert_eq!(client.stats().responses, 8);
}

#[test]
fn fire_and_forget_writes_in_a_batch_apply_without_responses() {
    let firmware = FirmwareVersion::V0_5;
    let mut client = armed_four_axis_client(firmware, Framing::Stream);
    let table = client.table().unwrap().clone();
    let mut batch = Batch::new();
    for axis in 0..4 {
        let name = path(firmware, axis, AxisSignal::TorqueCommand);
        batch
            .write_without_ack(&table, &name, Value::Float(-0.5))
            .unwrap();
    }
    let read = batch.read(&table, "vbus_voltage").unwrap();
    let responses_before = client.stats().responses;
    client.run_pipelined(&mut batch).unwrap();
    assert_eq!(
        client.stats().responses - responses_before,
        1,
        "only the read is answered"
    );
    assert_eq!(batch.value(read), Some(Value::Float(24.0)));
    for axis in 0..4 {
        assert_eq!(
            client
                .transport_mut()
                .inner
                .device()
                .commanded_torque(axis)
                .unwrap(),
            -0.5
        );
    }
}

/// A response timeout too long for an `Instant` (Duration::MAX, "wait for ever") is waited
/// as time left, not added to the clock, which panicked.
#[test]
fn an_endless_response_timeout_does_not_panic() {
    let transport = LoopbackTransport::new(device(FirmwareVersion::V0_5, 2), Link::Stream);
    let config = ClientConfig {
        response_timeout: std::time::Duration::MAX,
        ..ClientConfig::new(Framing::Stream)
    };
    let mut client = Client::new(transport, config);
    client.connect().expect("the JSON downloads");
    assert!(matches!(client.read("vbus_voltage"), Ok(Value::Float(_))));
}

#[test]
fn timeouts_read_as_milliseconds() {
    let error = OdriveError::TransportTimeout {
        waited: std::time::Duration::from_micros(1_500),
    };
    assert_eq!(error.to_string(), "transport read timed out after 1.500 ms");
}
