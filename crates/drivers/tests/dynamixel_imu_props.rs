#![cfg(feature = "dynamixel")]
//! The IMU's state block decoder on any bytes: a block of the right length always decodes and
//! encodes back to the same bytes, any other length is a typed error (never a panic); the block
//! of a body in motion reads back each rate within one raw unit (or saturated at the `i16`
//! range), and a Bulk Read of the block whose reply is corrupted anywhere is a typed error or
//! the block as sent (an intact one always the block).

use proptest::prelude::*;
use std::time::Duration;
use upright_drivers::dynamixel::device::{EmulatedBus, EmulatedImu};
use upright_drivers::dynamixel::imu_registers::{ImuState, RATE_SCALE};
use upright_drivers::dynamixel::wire_time::LinkTiming;
use upright_drivers::dynamixel::{BulkReadRecord, EmulatedTransport, Error, Master, Transport};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn any_block_decodes_and_encodes_back(bytes in proptest::collection::vec(any::<u8>(), ImuState::LEN)) {
        let state = ImuState::from_le_bytes(&bytes).unwrap();
        prop_assert_eq!(&state.to_le_bytes()[..], &bytes[..]);
        prop_assert!(state.pitch_rad().is_finite());
        prop_assert!(state.pitch_rad().abs() <= 3.2768);
    }

    #[test]
    fn a_block_of_any_other_length_is_a_typed_error(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
        prop_assume!(bytes.len() != ImuState::LEN);
        let expected = Err(Error::ParameterLength {
            instruction: "IMU state",
            expected: ImuState::LEN,
            actual: bytes.len(),
        });
        prop_assert_eq!(ImuState::from_le_bytes(&bytes), expected);
    }

    #[test]
    fn a_body_in_motion_reads_back_within_one_raw_unit(
        pitch in -3.0f64..3.0,
        rates in proptest::array::uniform3(-40.0f64..40.0),
        sample in any::<u16>(),
    ) {
        let state = ImuState::of_body(pitch, rates, sample);
        let back = ImuState::from_le_bytes(&state.to_le_bytes()).unwrap();
        prop_assert_eq!(back, state);
        prop_assert!((back.pitch_rad() - pitch).abs() <= 0.5e-4 + 1e-12);
        // Gyro Z, Y, X in the block; beyond the i16 range (-32.768 to 32.767 rad/s) the register saturates.
        for (raw, rate) in back.gyro_zyx.iter().rev().zip(rates) {
            let expected = rate.clamp(-32.768, 32.767);
            prop_assert!((f64::from(*raw) * RATE_SCALE - expected).abs() <= 0.5e-3 + 1e-9);
        }
        prop_assert_eq!(back.sample_count, sample);
    }

    #[test]
    fn a_corrupted_bulk_read_reply_is_a_typed_error_or_the_block_as_sent(
        flip in proptest::option::of((0usize..40, 1u8..=255)),
        cut in proptest::option::of(0usize..40),
    ) {
        let sent = ImuState::of_body(0.1, [0.2, -0.3, 0.4], 7);
        let mut bus = EmulatedBus::new();
        let mut imu = EmulatedImu::new(100);
        imu.set_state(&sent);
        bus.add_imu(imu);
        let transport = Corrupting { inner: EmulatedTransport::new(bus), flip, cut, at: 0 };
        let link = LinkTiming {
            baud: 1_000_000,
            latency_timer: Duration::ZERO,
            return_delay: Duration::ZERO,
        };
        let mut master = Master::new(transport, link);
        let record = BulkReadRecord { id: 100, address: ImuState::ADDRESS, length: ImuState::LEN as u16 };
        let mut got = None;
        let result = master.bulk_read(&[record], |_, _, data| {
            got = Some(ImuState::from_le_bytes(data)?);
            Ok(())
        });
        // CRC-16 catches every error burst of up to 16 bits, so one changed byte never passes:
        // the reply is the block as sent, or it is refused with a typed error.
        let intact = flip.is_none_or(|(at, _)| at >= 31) && cut.is_none_or(|c| c >= 31);
        match result {
            Ok(()) => prop_assert_eq!(got, Some(sent)),
            Err(_) => prop_assert!(!intact, "an intact reply was refused: {:?}", result),
        }
    }
}

/// A transport whose replies have the byte at `flip` XORed with its mask and are cut at `cut`.
struct Corrupting {
    inner: EmulatedTransport,
    flip: Option<(usize, u8)>,
    cut: Option<usize>,
    /// Reply bytes handed out so far.
    at: usize,
}

impl Transport for Corrupting {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.inner.write_all(bytes)
    }

    fn read_until(&mut self, buf: &mut [u8], deadline: std::time::Instant) -> Result<usize, Error> {
        let room = self
            .cut
            .map_or(buf.len(), |c| c.saturating_sub(self.at).min(buf.len()));
        let n = self.inner.read_until(&mut buf[..room], deadline)?;
        for (offset, byte) in buf[..n].iter_mut().enumerate() {
            if let Some((_, mask)) = self.flip.filter(|&(at, _)| at == self.at + offset) {
                *byte ^= mask;
            }
        }
        self.at += n;
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), Error> {
        self.inner.discard_input()
    }
}
