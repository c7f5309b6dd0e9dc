//! When a partial packet is given up. A servo that stops receiving bytes in the middle of a
//! packet for longer than an inter-byte gap drops the packet and goes back to hunting for a
//! header (the e-manual gives 1.5 ms). The stream decoder has no clock: its caller tells it
//! that the line went quiet ([`StreamDecoder::line_idle`]), after waiting [`idle_gap`] for the
//! baud rate, so decoding stays deterministic and testable without a clock.
//!
//! [`StreamDecoder::line_idle`]: super::decoder::StreamDecoder::line_idle

use core::time::Duration;

use super::wire_time::wire_time;

/// The shortest gap that ends a packet: the e-manual's 1.5 ms.
pub const MIN_IDLE_GAP: Duration = Duration::from_micros(1500);
/// Character times of silence that end a packet at rates slow enough for them to exceed
/// [`MIN_IDLE_GAP`] (below about 107 kbit/s): at 9,600 bit/s one character takes 1.04 ms, so
/// a fixed 1.5 ms would cut a packet whose sender paused for two characters.
pub const IDLE_GAP_CHARACTERS: usize = 16;
/// The XM430's factory baud rate (Baud Rate code 1).
pub const DEFAULT_BAUD: u32 = 57_600;

/// The silence after which a partial packet is dropped at `baud` bit/s: 16 character times,
/// and at least 1.5 ms. (At `baud` 0 the line never goes idle.)
pub fn idle_gap(baud: u32) -> Duration {
    wire_time(IDLE_GAP_CHARACTERS, baud).max(MIN_IDLE_GAP)
}

/// The bit rate of an XM430 Baud Rate code (control table address 8), `None` for a code the
/// servo does not define.
pub const fn baud_of_code(code: u8) -> Option<u32> {
    match code {
        0 => Some(9_600),
        1 => Some(57_600),
        2 => Some(115_200),
        3 => Some(1_000_000),
        4 => Some(2_000_000),
        5 => Some(3_000_000),
        6 => Some(4_000_000),
        7 => Some(4_500_000),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gap_is_sixteen_characters_and_at_least_one_and_a_half_milliseconds() {
        // 16 characters of 10 bits at 9,600 bit/s: 16.67 ms.
        assert_eq!(idle_gap(9_600), Duration::from_nanos(16_666_667));
        assert_eq!(idle_gap(57_600), Duration::from_nanos(2_777_778));
        assert_eq!(idle_gap(1_000_000), MIN_IDLE_GAP);
        assert_eq!(idle_gap(4_500_000), MIN_IDLE_GAP);
        assert_eq!(idle_gap(0), Duration::MAX);
    }

    #[test]
    fn baud_codes_follow_the_control_table() {
        assert_eq!(baud_of_code(1), Some(DEFAULT_BAUD));
        assert_eq!(baud_of_code(7), Some(4_500_000));
        assert_eq!(baud_of_code(8), None);
    }
}
