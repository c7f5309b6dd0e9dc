#![cfg(feature = "dynamixel")]
//! Issue 18: the decoders go back to hunting for a header after a false start: a header is
//! `FF FF FD 00` (the reserved byte must be 00), a packet cut short by a pause is given up, and
//! every byte dropped on the way is counted. For the servos' decoder (the emulated bus) and for
//! the master's; the pauses are events the tests raise, never waits on a clock.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use upright_drivers::dynamixel::device::EmulatedBus;
use upright_drivers::dynamixel::wire_time::LinkTiming;
use upright_drivers::dynamixel::{Error, ErrorField, Master, Status, StreamDecoder, Transport};

/// Ping to ID 1.
const PING: [u8; 10] = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E];
/// A valid header to ID 1 announcing LEN 255: it swallows the next 255 bytes.
const FALSE_START: [u8; 7] = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0x00];

fn then_ping(prefix: &[u8]) -> Vec<u8> {
    let mut bytes = prefix.to_vec();
    bytes.extend_from_slice(&PING);
    bytes
}

#[test]
fn a_header_without_its_reserved_zero_is_not_a_header() {
    for fourth in [0xFF, 0x01, 0x80] {
        let mut ids = Vec::new();
        let mut decoder = StreamDecoder::new();
        decoder.feed_all(&then_ping(&[0xFF, 0xFF, 0xFD, fourth]), |result| {
            ids.push(result.map(|frame| frame.id));
        });
        assert_eq!(ids, [Ok(1)], "fourth byte {fourth:#04x}");
        assert_eq!(decoder.stats().dropped_bytes, 4);
    }
}

/// The case: `FF FF FD` then 26 pings. Each ping is answered as it arrives.
#[test]
fn the_bus_answers_every_ping_after_a_stray_header() {
    let mut bus = EmulatedBus::with_ids(&[1]);
    assert_eq!(bus.receive(&then_ping(&[0xFF, 0xFF, 0xFD])).len(), 1);
    for _ in 0..25 {
        assert_eq!(bus.receive(&PING).len(), 1);
    }
    assert_eq!(bus.input_stats().dropped_bytes, 3);
}

#[test]
fn the_bus_gives_up_a_false_start_when_the_line_goes_idle() {
    let mut bus = EmulatedBus::with_ids(&[1]);
    assert!(bus.receive(&FALSE_START).is_empty());
    assert_eq!(bus.pending_input(), 7);
    assert!(bus.line_idle().is_empty());
    assert_eq!(bus.pending_input(), 0);
    assert_eq!(bus.receive(&PING).len(), 1);
    // A ping swallowed by a false start is found when the pause comes, and answered then.
    assert!(bus.receive(&then_ping(&FALSE_START)).is_empty());
    assert_eq!(bus.line_idle().len(), 1);
    let stats = bus.input_stats();
    assert_eq!((stats.dropped_bytes, stats.truncated_frames), (14, 2));
}

/// Deterministic bytes rich in header fragments: false starts, stuffing escapes, zeros.
fn garbage(len: usize) -> Vec<u8> {
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut bytes = Vec::with_capacity(len);
    while bytes.len() < len {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        match state % 8 {
            0 => bytes.extend_from_slice(&[0xFF, 0xFF, 0xFD]),
            1 => bytes.extend_from_slice(&[0xFF, 0xFF, 0xFD, 0x00]),
            2 => bytes.push(0xFF),
            _ => bytes.push((state >> 32) as u8),
        }
    }
    bytes.truncate(len);
    bytes
}

/// After 1 MiB of garbage and a pause, a ping is answered, and every garbage byte is counted
/// as dropped (the exit line said `dropped_bytes: 0`: that counter was for replies).
#[test]
fn a_mebibyte_of_garbage_is_counted_byte_for_byte() {
    let mut bus = EmulatedBus::with_ids(&[1]);
    let noise = garbage(1 << 20);
    let mut answered = 0;
    for chunk in noise.chunks(977) {
        answered += bus.receive(chunk).len();
    }
    answered += bus.line_idle().len();
    assert_eq!(answered, 0, "no packet in the garbage");
    assert_eq!(bus.receive(&PING).len(), 1);
    let stats = bus.input_stats();
    assert_eq!(stats.dropped_bytes, 1 << 20);
    assert_eq!(stats.frames, 1);
    assert!(
        stats.truncated_frames > 0 && stats.rejected_frames > 0,
        "{stats:?}"
    );
}

fn link() -> LinkTiming {
    LinkTiming {
        baud: 1_000_000,
        latency_timer: Duration::ZERO,
        return_delay: Duration::ZERO,
    }
}

fn ping_status(id: u8) -> Vec<u8> {
    let status = Status {
        id,
        error: ErrorField::OK,
        params: &[0x06, 0x04, 0x26],
    };
    let mut buf = [0u8; 32];
    let len = status.encode(&mut buf).unwrap();
    buf[..len].to_vec()
}

/// Answers each write with a script of reads: each entry is what one read returns, an empty
/// one a read that saw nothing until its deadline (the line quiet for the whole wait).
#[derive(Default)]
struct Script {
    answers: VecDeque<Vec<Vec<u8>>>,
    reads: VecDeque<Vec<u8>>,
}

impl Script {
    fn new(answers: Vec<Vec<Vec<u8>>>) -> Self {
        Self {
            answers: answers.into(),
            reads: VecDeque::new(),
        }
    }
}

impl Transport for Script {
    fn write_all(&mut self, _bytes: &[u8]) -> Result<(), Error> {
        self.reads = self.answers.pop_front().unwrap_or_default().into();
        Ok(())
    }

    fn read_until(&mut self, buf: &mut [u8], _deadline: Instant) -> Result<usize, Error> {
        let read = self.reads.pop_front().unwrap_or_default();
        buf[..read.len()].copy_from_slice(&read);
        Ok(read.len())
    }

    fn discard_input(&mut self) -> Result<(), Error> {
        self.reads.clear();
        Ok(())
    }
}

#[test]
fn the_master_reads_a_reply_right_after_a_stray_header() {
    let mut reply = vec![0xFF, 0xFF, 0xFD];
    reply.extend(ping_status(1));
    let mut master = Master::new(Script::new(vec![vec![reply]]), link());
    assert_eq!(master.ping(1).unwrap().model_number, 1030);
}

#[test]
fn the_master_gives_up_a_false_start_when_the_line_goes_quiet() {
    let reads = vec![FALSE_START.to_vec(), Vec::new(), ping_status(1)];
    let mut master = Master::new(Script::new(vec![reads]), link());
    assert_eq!(master.ping(1).unwrap().model_number, 1030);
    // The reply swallowed by a false start is found when the line goes quiet.
    let mut swallowed = FALSE_START.to_vec();
    swallowed.extend(ping_status(1));
    let master = &mut Master::new(Script::new(vec![vec![swallowed, Vec::new()]]), link());
    assert_eq!(master.ping(1).unwrap().model_number, 1030);
}

#[test]
fn bytes_left_after_a_reply_do_not_swallow_the_next_one() {
    let mut first = ping_status(1);
    first.extend_from_slice(&FALSE_START);
    let script = Script::new(vec![vec![first], vec![ping_status(1)]]);
    let mut master = Master::new(script, link());
    assert_eq!(master.ping(1).unwrap().model_number, 1030);
    assert_eq!(master.ping(1).unwrap().model_number, 1030);
}

#[test]
fn a_false_start_and_silence_is_still_a_timeout() {
    let script = Script::new(vec![vec![FALSE_START.to_vec()]]);
    let mut master = Master::new(script, link());
    assert!(matches!(
        master.ping(1),
        Err(Error::Timeout { received: 7, .. })
    ));
}

/// A link at 0 bit/s makes every wait endless: the master still returns (the script runs
/// dry) instead of panicking on an `Instant` overflow.
#[test]
fn a_link_at_zero_baud_is_a_timeout_not_a_panic() {
    let link = LinkTiming { baud: 0, ..link() };
    let reads = vec![FALSE_START.to_vec()];
    let mut master = Master::new(Script::new(vec![reads]), link);
    assert!(matches!(master.ping(1), Err(Error::Timeout { .. })));
}

#[test]
fn errors_read_as_text() {
    let timeout = Error::Timeout {
        expected_bytes: 14,
        received: 3,
        waited: Duration::from_micros(2_500),
    };
    assert_eq!(
        timeout.to_string(),
        "timeout: expected 14 reply bytes, received 3 in 2.500 ms"
    );
    let io = Error::Io {
        operation: "open serial port",
        kind: std::io::ErrorKind::NotFound,
        message: "No such file or directory".into(),
    };
    assert_eq!(
        io.to_string(),
        "open serial port: No such file or directory (entity not found)"
    );
}
