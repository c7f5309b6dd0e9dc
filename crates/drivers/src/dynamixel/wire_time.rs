//! A wire-time model of a control cycle on a Dynamixel bus behind a USB-serial adapter (the
//! U2D2's FT232H), to predict how fast a loop can run before building it.
//!
//! Per transaction, the model adds: the request bytes on the wire; if anything answers, each
//! responder's Return Delay Time, the reply bytes on the wire, and one USB latency timer (the
//! FTDI chip holds a short reply back until its latency timer expires, so the worst case waits
//! the whole timer once per reply). Bytes take 10 bits (8N1). Not modelled: USB frame
//! scheduling of the outgoing packet, servo processing time beyond the Return Delay Time, and
//! host software time. The result is therefore a worst-case bus time, not a measurement.

use core::time::Duration;

use super::control_table::{address, PRESENT_STATE_LEN};
use super::error::Error;
use super::fast_read::reply_len;
use super::instruction::{Instruction, InstructionPacket};
use super::packet::BROADCAST_ID;
use super::records::{Records, SyncWriteRecord};
use super::status::{status_len, PingReply};

/// Bits per byte on the wire: start bit, 8 data bits, stop bit.
pub const BITS_PER_BYTE: u64 = 10;

/// The link between host and servos.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkTiming {
    /// Baud rate in bit/s.
    pub baud: u32,
    /// USB latency timer of the FTDI adapter (Linux default 16 ms).
    pub latency_timer: Duration,
    /// Return Delay Time of every servo (default 500 µs).
    pub return_delay: Duration,
}

/// One request and its reply, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transaction {
    /// Bytes of the instruction packet.
    pub request_bytes: usize,
    /// Bytes of all replies together.
    pub reply_bytes: usize,
    /// Servos that answer (each waits its Return Delay Time).
    pub responders: usize,
}

impl Transaction {
    /// The transaction an instruction packet makes, with Status Return Level 2 and unstuffed
    /// replies. A broadcast Ping is counted without replies: who answers is not known.
    pub fn for_packet(packet: &InstructionPacket<'_>) -> Result<Self, Error> {
        let request_bytes = packet.encoded_len()?;
        let (reply_bytes, responders) = reply_size(packet);
        Ok(Self {
            request_bytes,
            reply_bytes,
            responders,
        })
    }
}

/// Bytes and number of replies a packet gets.
fn reply_size(packet: &InstructionPacket<'_>) -> (usize, usize) {
    let instruction = &packet.instruction;
    if let Some(targets) = instruction.read_targets() {
        let lens = targets.map(|target| usize::from(target.length));
        let responders = lens.clone().count();
        let bytes = if instruction.has_combined_reply() {
            reply_len(lens)
        } else {
            lens.map(status_len).sum()
        };
        return (bytes, responders);
    }
    if packet.id == BROADCAST_ID {
        return (0, 0);
    }
    match *instruction {
        Instruction::Ping => (status_len(PingReply::LEN), 1),
        Instruction::Read { length, .. } => (status_len(usize::from(length)), 1),
        _ => (status_len(0), 1),
    }
}

/// The predicted time of one cycle, and where it goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleTime {
    /// Bytes sent by the host.
    pub bytes_out: usize,
    /// Bytes sent by the servos.
    pub bytes_back: usize,
    /// Time of all bytes on the wire.
    pub wire: Duration,
    /// Return Delay Times of all replies.
    pub return_delays: Duration,
    /// USB latency timer waits (one per transaction with a reply).
    pub latency: Duration,
    /// Sum of the above.
    pub total: Duration,
}

impl CycleTime {
    /// The loop rate this cycle time allows, in Hz.
    pub fn max_rate_hz(&self) -> f64 {
        let seconds = self.total.as_secs_f64();
        if seconds > 0.0 {
            1.0 / seconds
        } else {
            f64::INFINITY
        }
    }
}

/// Time `bytes` take on the wire at `baud` (rounded to the nanosecond).
pub fn wire_time(bytes: usize, baud: u32) -> Duration {
    if baud == 0 {
        return Duration::MAX;
    }
    let bits = u128::from(BITS_PER_BYTE) * bytes as u128;
    let nanos = (bits * 1_000_000_000 + u128::from(baud) / 2) / u128::from(baud);
    Duration::from_nanos(u64::try_from(nanos).unwrap_or(u64::MAX))
}

/// Predicts the time of a cycle made of `transactions`, run one after the other.
pub fn predict_cycle(link: &LinkTiming, transactions: &[Transaction]) -> CycleTime {
    let bytes_out = transactions.iter().map(|t| t.request_bytes).sum();
    let bytes_back = transactions.iter().map(|t| t.reply_bytes).sum();
    let responders: u32 = transactions
        .iter()
        .map(|t| u32::try_from(t.responders).unwrap_or(u32::MAX))
        .fold(0, u32::saturating_add);
    let answered = transactions.iter().filter(|t| t.responders > 0).count();
    let wire = wire_time(bytes_out + bytes_back, link.baud);
    let return_delays = link.return_delay.saturating_mul(responders);
    let latency = link
        .latency_timer
        .saturating_mul(u32::try_from(answered).unwrap_or(u32::MAX));
    CycleTime {
        bytes_out,
        bytes_back,
        wire,
        return_delays,
        latency,
        total: wire.saturating_add(return_delays).saturating_add(latency),
    }
}

/// The cycle of a PWM-driven robot on `servos` servos with IDs 1..=servos (a wheeled balancer:
/// two wheels, or the wheels and four leg servos): a Sync Write of Goal PWM (100, 2 bytes)
/// and a Fast Sync Read of Present PWM, Current, Velocity and Position (124, 12 bytes).
pub fn pwm_cycle(servos: u8, link: &LinkTiming) -> Result<CycleTime, Error> {
    let ids: Vec<u8> = (1..=servos).collect();
    let zero_pwm = [0u8; 2];
    let records: Vec<SyncWriteRecord<'_>> = ids
        .iter()
        .map(|&id| SyncWriteRecord {
            id,
            data: &zero_pwm,
        })
        .collect();
    let write = InstructionPacket::broadcast(Instruction::SyncWrite {
        address: address::GOAL_PWM,
        length: 2,
        records: Records::new(&records),
    });
    let read = InstructionPacket::broadcast(Instruction::FastSyncRead {
        address: address::PRESENT_PWM,
        length: PRESENT_STATE_LEN,
        ids: &ids,
    });
    let transactions = [
        Transaction::for_packet(&write)?,
        Transaction::for_packet(&read)?,
    ];
    Ok(predict_cycle(link, &transactions))
}

/// One configuration of [`pwm_cycle_table`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PwmCycleRow {
    /// Servos on the bus (2 = the wheels, 6 = wheels and legs).
    pub servos: u8,
    /// The link.
    pub link: LinkTiming,
    /// The predicted cycle.
    pub cycle: CycleTime,
}

/// [`pwm_cycle`] for two and for six servos, at 57,600, 1,000,000 and
/// 4,000,000 baud, with the latency timer at 16 ms and 1 ms, for one Return Delay Time.
pub fn pwm_cycle_table(return_delay: Duration) -> Result<Vec<PwmCycleRow>, Error> {
    let mut rows = Vec::new();
    for servos in [2u8, 6] {
        for baud in [57_600u32, 1_000_000, 4_000_000] {
            for latency_ms in [16u64, 1] {
                let link = LinkTiming {
                    baud,
                    latency_timer: Duration::from_millis(latency_ms),
                    return_delay,
                };
                rows.push(PwmCycleRow {
                    servos,
                    link,
                    cycle: pwm_cycle(servos, &link)?,
                });
            }
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(baud: u32, latency_ms: u64, return_delay_us: u64) -> LinkTiming {
        LinkTiming {
            baud,
            latency_timer: Duration::from_millis(latency_ms),
            return_delay: Duration::from_micros(return_delay_us),
        }
    }

    #[test]
    fn byte_time_is_ten_bits() {
        assert_eq!(wire_time(1, 1_000_000), Duration::from_micros(10));
        assert_eq!(wire_time(100, 4_000_000), Duration::from_micros(250));
        // 10 / 57600 s = 173.611 µs
        assert_eq!(wire_time(1, 57_600), Duration::from_nanos(173_611));
    }

    // Hand count, two wheels: Sync Write = 7 + LEN(1 + 4 + 2 × 3 + 2 = 13) = 20 bytes (the spec's
    // vector 7 is exactly this packet); Fast Sync Read request = 7 + (1 + 4 + 2 + 2) = 16 bytes;
    // reply = 8 + 2 × (4 + 12) = 40 bytes. 76 bytes in all, one reply, two responders.
    #[test]
    fn two_wheels_by_hand() {
        let at_1m = pwm_cycle(2, &link(1_000_000, 1, 0)).unwrap();
        assert_eq!((at_1m.bytes_out, at_1m.bytes_back), (36, 40));
        assert_eq!(at_1m.wire, Duration::from_micros(760));
        assert_eq!(at_1m.total, Duration::from_micros(1_760));

        // 57,600 baud, 16 ms, default Return Delay 500 µs: 13.194 ms + 2 × 0.5 ms + 16 ms.
        let slow = pwm_cycle(2, &link(57_600, 16, 500)).unwrap();
        assert_eq!(slow.wire, Duration::from_nanos(13_194_444));
        assert_eq!(slow.return_delays, Duration::from_millis(1));
        assert_eq!(slow.total, Duration::from_nanos(30_194_444));
        assert!((slow.max_rate_hz() - 33.118).abs() < 0.01);
    }

    // Six servos: Sync Write 7 + (1 + 4 + 6 × 3 + 2) = 32 bytes; request 7 + (1 + 4 + 6 + 2) =
    // 20 bytes; reply 8 + 6 × 16 = 104 bytes; 156 bytes.
    #[test]
    fn six_servos_by_hand() {
        let fast = pwm_cycle(6, &link(4_000_000, 1, 0)).unwrap();
        assert_eq!((fast.bytes_out, fast.bytes_back), (52, 104));
        assert_eq!(fast.total, Duration::from_micros(1_390));
        let slow = pwm_cycle(6, &link(57_600, 16, 0)).unwrap();
        assert_eq!(slow.total, Duration::from_nanos(43_083_333));
    }

    #[test]
    fn sync_read_counts_one_status_per_servo() {
        let ids = [1, 2];
        let read = InstructionPacket::broadcast(Instruction::SyncRead {
            address: 128,
            length: 8,
            ids: &ids,
        });
        let t = Transaction::for_packet(&read).unwrap();
        // Spec vector 9: a 16-byte request, two 19-byte statuses.
        assert_eq!((t.request_bytes, t.reply_bytes, t.responders), (16, 38, 2));
        let cycle = predict_cycle(&link(1_000_000, 16, 500), &[t]);
        assert_eq!(cycle.total, Duration::from_micros(540 + 1_000 + 16_000));
    }

    #[test]
    fn table_has_every_configuration() {
        let rows = pwm_cycle_table(Duration::ZERO).unwrap();
        assert_eq!(rows.len(), 12);
        let at = |servos, baud, latency_ms| {
            rows.iter()
                .find(|row| {
                    row.servos == servos
                        && row.link.baud == baud
                        && row.link.latency_timer == Duration::from_millis(latency_ms)
                })
                .map(|row| row.cycle.total)
        };
        // 76 bytes at 4 Mbaud = 190 µs.
        assert_eq!(at(2, 4_000_000, 1), Some(Duration::from_micros(1_190)));
        assert_eq!(at(2, 4_000_000, 16), Some(Duration::from_micros(16_190)));
        assert_eq!(at(6, 1_000_000, 1), Some(Duration::from_micros(2_560)));
    }
}
