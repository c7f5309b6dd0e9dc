#![cfg(feature = "odrive")]
//! Doggo's MoCap packets: round trip, pitch, and the streaming decoder's handling of garbage,
//! drops and corruption.

use proptest::prelude::*;
use upright_drivers::odrive::mocap::{
    MocapDecoder, MocapSample, Quaternion, RigidBodyPose, MOCAP_PACKET_LEN,
};
use upright_drivers::odrive::OdriveError;

fn pose(sequence: u8, pitch: f32) -> RigidBodyPose {
    RigidBodyPose {
        body_id: 3,
        sequence,
        position: [0.1, -0.2, 0.35],
        orientation: Quaternion {
            w: (pitch / 2.0).cos(),
            x: 0.0,
            y: (pitch / 2.0).sin(),
            z: 0.0,
        },
    }
}

fn decode_all(bytes: &[u8]) -> (Vec<MocapSample>, MocapDecoder) {
    let mut decoder = MocapDecoder::new();
    let mut samples = Vec::new();
    decoder.feed(bytes, |sample| samples.push(sample));
    (samples, decoder)
}

#[test]
fn packet_round_trips_and_is_32_bytes_little_endian() {
    let original = pose(7, 0.3);
    let packet = original.encode();
    assert_eq!(packet.len(), MOCAP_PACKET_LEN);
    assert_eq!(packet[..3], [0x4D, 3, 7]);
    assert_eq!(packet[4..8], 0.1f32.to_le_bytes());
    assert_eq!(
        packet[28..32],
        original.orientation.w.to_le_bytes(),
        "w last"
    );
    assert_eq!(RigidBodyPose::decode(&packet).unwrap(), original);
    let mut corrupt = packet;
    corrupt[10] ^= 0x04;
    assert!(matches!(
        RigidBodyPose::decode(&corrupt),
        Err(OdriveError::MocapChecksum { .. })
    ));
    assert!(matches!(
        RigidBodyPose::decode(&packet[..31]),
        Err(OdriveError::PacketTooShort {
            actual: 31,
            minimum: 32
        })
    ));
    let mut unsynced = packet;
    unsynced[0] = 0;
    assert_eq!(
        RigidBodyPose::decode(&unsynced),
        Err(OdriveError::MocapSync {
            actual: 0,
            expected: 0x4D
        })
    );
}

#[test]
fn pitch_from_quaternion() {
    for degrees in [-80.0f32, -30.0, 0.0, 12.5, 45.0, 89.0] {
        let radians = degrees.to_radians();
        let pitch = pose(0, radians).pitch().unwrap();
        assert!((pitch - radians).abs() < 1e-5, "{degrees}: {pitch}");
    }
    // Yaw alone is no pitch; scaling does not change it.
    let yaw = Quaternion {
        w: 0.8f32.cos(),
        x: 0.0,
        y: 0.0,
        z: 0.8f32.sin(),
    };
    assert!(yaw.pitch().unwrap().abs() < 1e-6);
    let scaled = Quaternion {
        w: 2.0 * 0.2f32.cos(),
        x: 0.0,
        y: 2.0 * 0.2f32.sin(),
        z: 0.0,
    };
    assert!((scaled.pitch().unwrap() - 0.4).abs() < 1e-5);
    assert_eq!(
        Quaternion {
            w: 0.0,
            x: 0.0,
            y: 0.0,
            z: 0.0
        }
        .pitch(),
        None
    );
    assert_eq!(
        Quaternion {
            w: f32::NAN,
            x: 0.0,
            y: 0.0,
            z: 0.0
        }
        .pitch(),
        None
    );
}

#[test]
fn decoder_reports_gaps_corruption_and_resyncs_after_garbage() {
    let mut stream = vec![0x00, 0x4D, 0x13];
    stream.extend(pose(1, 0.1).encode());
    stream.extend(pose(2, 0.1).encode());
    let mut corrupt = pose(3, 0.1).encode();
    corrupt[20] ^= 0x80;
    stream.extend(corrupt);
    stream.extend(pose(5, 0.1).encode()); // 4 lost on the radio
    stream.extend(pose(5, 0.1).encode()); // duplicate
    stream.extend(pose(6, 0.1).encode());
    let (samples, decoder) = decode_all(&stream);
    let sequences: Vec<u8> = samples.iter().map(|sample| sample.pose.sequence).collect();
    assert_eq!(sequences, [1, 2, 5, 6]);
    let missed: Vec<u8> = samples.iter().map(|sample| sample.missed_before).collect();
    assert_eq!(
        missed,
        [0, 0, 2, 0],
        "3 was corrupted and 4 lost: both missing before 5"
    );
    let stats = decoder.stats();
    assert_eq!(stats.packets, 4);
    assert_eq!(stats.missed, 2);
    assert_eq!(stats.stale, 1);
    assert!(
        stats.corrupted >= 2,
        "the garbage sync and packet 3: {stats:?}"
    );
}

#[test]
fn sequence_wraps_without_a_gap() {
    let mut stream = Vec::new();
    for sequence in [254u8, 255, 0, 1] {
        stream.extend(pose(sequence, 0.0).encode());
    }
    let (samples, decoder) = decode_all(&stream);
    assert_eq!(samples.len(), 4);
    assert_eq!(decoder.stats().missed, 0);
}

/// A false sync byte in radio noise, 6 bytes before a real packet, whose 32-byte window (the
/// noise and the packet's first 26 bytes) passes the CRC-8, as 1 in 256 do. Read straight on,
/// it is a sample and the real packet is lost; a pause between them (the burst ended) gives
/// the false start up, and the real packet arrives.
#[test]
fn a_pause_gives_up_a_false_start_before_the_next_packet() {
    let real = pose(9, 0.1).encode();
    let mut noise = vec![0x4D, 7, 1, 0, 0xAB, 0xCD];
    let mut window = noise.clone();
    window.extend_from_slice(&real[..MOCAP_PACKET_LEN - noise.len()]);
    noise[3] = (0..=255u8)
        .find(|&crc| {
            window[3] = crc;
            RigidBodyPose::decode(&window).is_ok()
        })
        .expect("one checksum fits");

    let mut straight = noise.clone();
    straight.extend_from_slice(&real);
    let (samples, _) = decode_all(&straight);
    assert_eq!(samples.len(), 1);
    assert_eq!(samples[0].pose.body_id, 7, "the false start won");

    let mut decoder = MocapDecoder::new();
    let mut samples = Vec::new();
    decoder.feed(&noise, |sample| samples.push(sample));
    assert_eq!(decoder.buffered(), 6);
    decoder.line_idle();
    decoder.feed(&real, |sample| samples.push(sample));
    assert_eq!(samples.len(), 1);
    assert_eq!(samples[0].pose, pose(9, 0.1));
    assert_eq!(decoder.stats().dropped_bytes, 6);
}

proptest! {
    #[test]
    fn garbage_never_panics_and_only_intact_packets_come_out(
        chunks in prop::collection::vec((prop::collection::vec(any::<u8>(), 0..50), any::<u8>()), 1..6),
    ) {
        let mut stream = Vec::new();
        for (junk, sequence) in &chunks {
            stream.extend(junk);
            stream.extend(pose(*sequence, 0.2).encode());
        }
        let (samples, _) = decode_all(&stream);
        for sample in samples {
            let packet = sample.pose.encode();
            prop_assert!(stream.windows(MOCAP_PACKET_LEN).any(|window| window == packet));
        }
    }

    #[test]
    fn every_packet_between_sync_free_garbage_arrives_with_its_gap(
        start in any::<u8>(),
        chunks in prop::collection::vec(
            (prop::collection::vec(any::<u8>().prop_filter("no sync", |b| *b != 0x4D), 0..50), 1u8..6),
            1..8,
        ),
    ) {
        let mut stream = Vec::new();
        let mut sequence = start;
        let mut expected = Vec::new();
        for (junk, step) in &chunks {
            sequence = sequence.wrapping_add(*step);
            stream.extend(junk);
            stream.extend(pose(sequence, 0.2).encode());
            expected.push((sequence, if expected.is_empty() { 0 } else { step - 1 }));
        }
        let (samples, decoder) = decode_all(&stream);
        let got: Vec<(u8, u8)> = samples.iter().map(|s| (s.pose.sequence, s.missed_before)).collect();
        prop_assert_eq!(got, expected);
        prop_assert_eq!(decoder.stats().corrupted, 0);
    }
}
