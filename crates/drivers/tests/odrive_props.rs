#![cfg(feature = "odrive")]
//! Property tests: framing round trips, garbage and corruption never panic and never pass a
//! bad CRC, and a response that never comes is a typed timeout naming the request.

mod odrive_support;

use std::time::Duration;

use odrive_support::{read_spec, test_tree_device};
use proptest::prelude::*;
use upright_drivers::odrive::crc::{crc16, crc8, CRC16_INIT, CRC8_INIT};
use upright_drivers::odrive::device::DeviceConfig;
use upright_drivers::odrive::packet::{Request, Response};
use upright_drivers::odrive::stream::{
    encode_stream_frame, StreamDecoder, MAX_STREAM_FRAME_LEN, MAX_STREAM_PACKET_LEN,
};
use upright_drivers::odrive::{
    Batch, Client, ClientConfig, EmulatedOdrive, EndpointTable, FirmwareVersion, Framing,
    OdriveError, Transport, Value, ValueType,
};

fn frame(packet: &[u8]) -> Vec<u8> {
    let mut out = [0u8; MAX_STREAM_FRAME_LEN];
    let len = encode_stream_frame(packet, &mut out).expect("packet fits");
    out[..len].to_vec()
}

/// Feeds `bytes` in pieces at `splits` and returns the packets.
fn decode(bytes: &[u8], splits: &[usize]) -> (Vec<Vec<u8>>, StreamDecoder) {
    let mut decoder = StreamDecoder::new();
    let mut packets = Vec::new();
    let mut rest = bytes;
    for &split in splits {
        let (head, tail) = rest.split_at(split.min(rest.len()));
        decoder.feed(head, |packet| packets.push(packet.to_vec()));
        rest = tail;
    }
    decoder.feed(rest, |packet| packets.push(packet.to_vec()));
    (packets, decoder)
}

/// An independent reference for a reader that resynchronizes: at each position, the intact
/// frame that starts there (then on after it), else the next position. Each packet comes with
/// the span of its frame in `bytes`.
fn resynchronizing_reader(bytes: &[u8]) -> Vec<(Vec<u8>, std::ops::Range<usize>)> {
    let (mut found, mut start) = (Vec::new(), 0);
    while start < bytes.len() {
        let rest = &bytes[start..];
        let len = rest.get(1).map_or(usize::MAX, |&len| usize::from(len));
        let end = len.saturating_add(3 + 2); // header, packet, CRC-16
        let intact = rest.first() == Some(&0xAA)
            && len <= MAX_STREAM_PACKET_LEN
            && rest.len() >= end
            && crc8(CRC8_INIT, &rest[..3]) == 0
            && crc16(CRC16_INIT, &rest[3..end]) == 0;
        if intact {
            found.push((rest[3..3 + len].to_vec(), start..start + end));
            start += end;
        } else {
            start += 1;
        }
    }
    found
}

/// Feeds `bytes` whole, then tells the decoder the line went idle.
fn decode_then_idle(bytes: &[u8]) -> Vec<Vec<u8>> {
    let (mut decoded, mut decoder) = decode(bytes, &[]);
    decoder.flush_idle(|p| decoded.push(p.to_vec()));
    decoded
}

/// Checks what the decoder made of `wire` against the reference reader, and that the frame at
/// `real` (a span of `wire`) came through unless a frame that happens to be intact overlaps it
/// (a false header whose CRCs check by chance, about 1 in 2^24, or a truncated frame completed
/// by the bytes after it, about 1 in 2^16 when it lacks only part of its CRC).
fn assert_resynchronized(
    wire: &[u8],
    real: std::ops::Range<usize>,
    packet: &[u8],
) -> Result<(), TestCaseError> {
    let decoded = decode_then_idle(wire);
    let reference = resynchronizing_reader(wire);
    let packets: Vec<Vec<u8>> = reference.iter().map(|(p, _)| p.clone()).collect();
    prop_assert_eq!(&decoded, &packets);
    let overlapped = reference
        .iter()
        .any(|(_, span)| span.start < real.end && real.start < span.end && *span != real);
    if !overlapped {
        prop_assert_eq!(decoded.last().map(Vec::as_slice), Some(packet));
    }
    Ok(())
}

/// Whether a delivered packet's frame really occurs, intact, in the input.
fn occurs_intact(input: &[u8], packet: &[u8]) -> bool {
    let framed = frame(packet);
    crc8(CRC8_INIT, &framed[..3]) == 0
        && crc16(CRC16_INIT, &framed[3..]) == 0
        && input
            .windows(framed.len())
            .any(|window| window == framed.as_slice())
}

proptest! {
    #[test]
    fn stream_frames_round_trip_in_any_split(
        packets in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..=127), 1..6),
        splits in prop::collection::vec(0usize..40, 0..8),
    ) {
        let wire: Vec<u8> = packets.iter().flat_map(|packet| frame(packet)).collect();
        let (decoded, decoder) = decode(&wire, &splits);
        prop_assert_eq!(decoded, packets);
        prop_assert_eq!(decoder.stats().dropped_bytes, 0);
        prop_assert_eq!(decoder.buffered(), 0);
    }

    #[test]
    fn random_bytes_never_panic_nor_pass_a_bad_frame(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let (decoded, decoder) = decode(&bytes, &[]);
        prop_assert!(decoder.buffered() <= MAX_STREAM_FRAME_LEN);
        for packet in &decoded {
            prop_assert!(occurs_intact(&bytes, packet));
        }
    }

    #[test]
    fn random_bytes_then_a_frame_resynchronizes(
        garbage in prop::collection::vec(any::<u8>(), 0..300),
        packet in prop::collection::vec(any::<u8>(), 0..=127),
    ) {
        // A false header in the garbage may still be waiting for bytes when the frame has
        // arrived: only an idle line tells, so the decoder is told.
        let mut wire = garbage.clone();
        wire.extend(frame(&packet));
        assert_resynchronized(&wire, garbage.len()..wire.len(), &packet)?;
    }

    #[test]
    fn a_flipped_bit_is_never_delivered(
        packet in prop::collection::vec(any::<u8>().prop_filter("no embedded sync", |b| *b != 0xAA), 0..=127),
        bit in any::<prop::sample::Index>(),
    ) {
        let mut wire = frame(&packet);
        let bit = bit.index(wire.len() * 8);
        wire[bit / 8] ^= 1 << (bit % 8);
        let (decoded, decoder) = decode(&wire, &[]);
        prop_assert!(decoded.is_empty(), "delivered {:?}", decoded);
        // Then a clean frame still gets through.
        let mut decoder = decoder;
        let mut after = Vec::new();
        decoder.feed(&frame(&packet), |p| after.push(p.to_vec()));
        prop_assert_eq!(after, vec![packet]);
    }

    #[test]
    fn a_truncated_frame_is_not_delivered_and_the_next_one_is(
        packet in prop::collection::vec(any::<u8>(), 0..=127),
        cut in any::<prop::sample::Index>(),
        next in prop::collection::vec(any::<u8>(), 0..=127),
    ) {
        let full = frame(&packet);
        let truncated = &full[..cut.index(full.len())];
        let alone = decode_then_idle(truncated);
        prop_assert!(!alone.contains(&packet));
        let reference: Vec<Vec<u8>> =
            resynchronizing_reader(truncated).into_iter().map(|(p, _)| p).collect();
        prop_assert_eq!(alone, reference);
        // The truncated header may still be waiting for bytes: only an idle line tells.
        let mut wire = truncated.to_vec();
        wire.extend(frame(&next));
        assert_resynchronized(&wire, truncated.len()..wire.len(), &next)?;
        let (_, mut decoder) = decode(&wire, &[]);
        decoder.flush_idle(|_| {});
        prop_assert_eq!(decoder.buffered(), 0);
    }

    #[test]
    fn requests_round_trip(
        seq in 0u16..=0x7FFF,
        endpoint in 0u16..=0x7FFF,
        ack in any::<bool>(),
        max_response_len in any::<u16>(),
        payload in prop::collection::vec(any::<u8>(), 0..=119),
        json_crc in any::<u16>(),
    ) {
        let request = Request::new(seq, endpoint, ack, max_response_len, &payload, json_crc);
        let mut out = [0u8; 127];
        let len = request.encode(&mut out).unwrap();
        prop_assert_eq!(len, 8 + payload.len());
        prop_assert_eq!(Request::decode(&out[..len]).unwrap(), request);
        let response = Response { seq, payload: &payload };
        let len = response.encode(&mut out).unwrap();
        prop_assert_eq!(Response::decode(&out[..len]).unwrap(), response);
    }

    #[test]
    fn packet_decoders_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..140)) {
        let _ = Request::decode(&bytes);
        let _ = Response::decode(&bytes);
        let _ = EndpointTable::from_json(&bytes);
        let _ = EndpointTable::from_flat_ids(&bytes, 0);
    }

    #[test]
    fn device_never_panics_on_random_input(bytes in prop::collection::vec(any::<u8>(), 0..300), usb in any::<bool>()) {
        let mut device = test_tree_device();
        if usb {
            let _ = device.handle_usb_transfer(&bytes);
        } else {
            let _ = device.handle_stream_bytes(&bytes);
        }
    }

    #[test]
    fn mutated_json_never_panics(index in any::<prop::sample::Index>(), byte in any::<u8>()) {
        let mut json = read_spec("odrive-test-tree.json");
        let at = index.index(json.len());
        json[at] = byte;
        let _ = EndpointTable::from_json(&json);
    }

    #[test]
    fn values_round_trip(bits in any::<u64>(), type_index in 0usize..11) {
        let value_type = ValueType::ALL[type_index];
        let bytes = bits.to_le_bytes();
        let value = Value::decode(value_type, &bytes[..value_type.size()]).unwrap();
        let (encoded, len) = value.to_le_bytes();
        prop_assert_eq!(len, value_type.size());
        let normalized = if value_type == ValueType::Bool { [u8::from(bytes[0] != 0)].to_vec() } else { bytes[..len].to_vec() };
        prop_assert_eq!(&encoded[..len], normalized.as_slice());
    }

    /// The response to request `lost` of a 12-request batch is dropped on the way back: the
    /// client reports a timeout naming exactly that request, pipelined or sequential.
    #[test]
    fn a_lost_response_is_a_timeout_naming_its_request(lost in 0usize..12, pipelined in any::<bool>()) {
        let (mut client, mut batch, labels) = four_axis_batch(Some(lost));
        let outcome = if pipelined { client.run_pipelined(&mut batch) } else { client.run_sequential(&mut batch) };
        match outcome {
            Err(OdriveError::Timeout { request, seq, waited }) => {
                prop_assert_eq!(&request, &labels[lost]);
                prop_assert!(seq & 0x0080 != 0);
                prop_assert_eq!(waited, Duration::from_millis(5));
            }
            other => prop_assert!(false, "expected a timeout, got {:?}", other),
        }
    }
}

/// A stream link to an emulated device that loses the response to the `drop_index`-th request.
struct LossyLink {
    device: EmulatedOdrive,
    splitter: StreamDecoder,
    requests: usize,
    drop_index: Option<usize>,
    inbound: Vec<u8>,
}

impl Transport for LossyLink {
    fn write(&mut self, bytes: &[u8]) -> Result<(), OdriveError> {
        let mut frames = Vec::new();
        self.splitter
            .feed(bytes, |packet| frames.push(frame(packet)));
        for framed in frames {
            let response = self.device.handle_stream_bytes(&framed);
            if Some(self.requests) != self.drop_index {
                self.inbound.extend(response);
            }
            self.requests += 1;
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, OdriveError> {
        if self.inbound.is_empty() {
            return Err(OdriveError::TransportTimeout { waited: timeout });
        }
        let len = buf.len().min(self.inbound.len());
        buf[..len].copy_from_slice(&self.inbound[..len]);
        self.inbound.drain(..len);
        Ok(len)
    }
}

fn four_axis_batch(lost: Option<usize>) -> (Client<LossyLink>, Batch, Vec<String>) {
    let config = DeviceConfig {
        axes: 4,
        ..DeviceConfig::new(FirmwareVersion::V0_5)
    };
    let device = EmulatedOdrive::new(config).unwrap();
    let table = device.table().clone();
    let link = LossyLink {
        device,
        splitter: StreamDecoder::new(),
        requests: 0,
        drop_index: lost,
        inbound: Vec::new(),
    };
    let mut client_config = ClientConfig::new(Framing::Stream);
    client_config.response_timeout = Duration::from_millis(5);
    let mut client = Client::new(link, client_config);
    client.use_table(table.clone());
    let mut batch = Batch::new();
    let mut labels = Vec::new();
    for axis in 0..4 {
        for name in ["encoder.pos_estimate", "encoder.vel_estimate"] {
            let name = format!("axis{axis}.{name}");
            batch.read(&table, &name).unwrap();
            labels.push(format!("read {name}"));
        }
        let name = format!("axis{axis}.controller.input_torque");
        batch.write(&table, &name, Value::Float(0.1)).unwrap();
        labels.push(format!("write {name}"));
    }
    (client, batch, labels)
}
