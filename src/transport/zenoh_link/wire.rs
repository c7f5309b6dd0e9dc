//! The loop's messages as bytes on the wire: each field of the `#[repr(C)]` struct in
//! declaration order, little-endian, no padding, no header. Both ends are upright of the same
//! version (the key names the session, not the version): a payload of any other length is
//! refused, never guessed at.
//!
//! | message   | bytes | fields (type × count)                                                       |
//! |-----------|-------|-----------------------------------------------------------------------------|
//! | state     | 176   | seq u64, stamp_ns u64, values f64×16, fresh u8×16, count u32, done u32, controller_id u64 |
//! | command   | 264   | controller_id u64, seq u64, values f64×8, estimate f64×16, enable u32, rejected u32, readmitted u32, publisher u64×2, solved u32, solver_iterations u32, solver_fallback u32, primal_residual f64, dual_residual f64 |
//! | event     | 20    | cycle u64, kind u32, controller_id u64                                      |

use crate::log::record::{MAX_ACTUATORS as NA, MAX_CHANNELS as NC};
use crate::transport::messages::{CommandMsg, EventMsg, StateMsg};

/// Bytes of an encoded [`StateMsg`] (176: the table's counts are `MAX_CHANNELS` = 16 and
/// `MAX_ACTUATORS` = 8).
pub const STATE_BYTES: usize = 8 + 8 + 8 * NC + NC + 4 + 4 + 8;
/// Bytes of an encoded [`CommandMsg`] (264).
pub const COMMAND_BYTES: usize = 8 + 8 + 8 * NA + 8 * NC + 4 + 4 + 4 + 8 * 2 + 4 * 3 + 8 * 2;
/// Bytes of an encoded [`EventMsg`].
pub const EVENT_BYTES: usize = 8 + 4 + 8;

/// Appends little-endian fields.
struct Writer(Vec<u8>);

impl Writer {
    fn with_capacity(n: usize) -> Self {
        Self(Vec::with_capacity(n))
    }
    fn u64(&mut self, v: u64) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u32(&mut self, v: u32) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn f64s(&mut self, v: &[f64]) -> &mut Self {
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
        self
    }
}

/// Takes little-endian fields from the front of a payload of checked length.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        head.try_into().unwrap_or([0; N])
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn f64s<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| f64::from_le_bytes(self.take()))
    }
}

/// A state's bytes.
pub fn encode_state(m: &StateMsg) -> Vec<u8> {
    let mut w = Writer::with_capacity(STATE_BYTES);
    w.u64(m.seq).u64(m.stamp_ns).f64s(&m.values);
    w.0.extend_from_slice(&m.fresh);
    w.u32(m.count).u32(m.done).u64(m.controller_id);
    w.0
}

/// The state of `bytes`, if it has a state's length.
pub fn decode_state(bytes: &[u8]) -> Option<StateMsg> {
    if bytes.len() != STATE_BYTES {
        return None;
    }
    let mut r = Reader(bytes);
    Some(StateMsg {
        seq: r.u64(),
        stamp_ns: r.u64(),
        values: r.f64s(),
        fresh: r.take(),
        count: r.u32(),
        done: r.u32(),
        controller_id: r.u64(),
    })
}

/// A command's bytes.
pub fn encode_command(m: &CommandMsg) -> Vec<u8> {
    let mut w = Writer::with_capacity(COMMAND_BYTES);
    w.u64(m.controller_id)
        .u64(m.seq)
        .f64s(&m.values)
        .f64s(&m.estimate)
        .u32(m.enable)
        .u32(m.rejected)
        .u32(m.readmitted)
        .u64(m.publisher[0])
        .u64(m.publisher[1])
        .u32(m.solved)
        .u32(m.solver_iterations)
        .u32(m.solver_fallback)
        .f64s(&[m.primal_residual, m.dual_residual]);
    w.0
}

/// The command of `bytes`, if it has a command's length.
pub fn decode_command(bytes: &[u8]) -> Option<CommandMsg> {
    if bytes.len() != COMMAND_BYTES {
        return None;
    }
    let mut r = Reader(bytes);
    Some(CommandMsg {
        controller_id: r.u64(),
        seq: r.u64(),
        values: r.f64s(),
        estimate: r.f64s(),
        enable: r.u32(),
        rejected: r.u32(),
        readmitted: r.u32(),
        publisher: [r.u64(), r.u64()],
        solved: r.u32(),
        solver_iterations: r.u32(),
        solver_fallback: r.u32(),
        primal_residual: f64::from_le_bytes(r.take()),
        dual_residual: f64::from_le_bytes(r.take()),
    })
}

/// An event's bytes.
pub fn encode_event(m: &EventMsg) -> Vec<u8> {
    let mut w = Writer::with_capacity(EVENT_BYTES);
    w.u64(m.cycle).u32(m.kind).u64(m.controller_id);
    w.0
}

/// The event of `bytes`, if it has an event's length.
pub fn decode_event(bytes: &[u8]) -> Option<EventMsg> {
    if bytes.len() != EVENT_BYTES {
        return None;
    }
    let mut r = Reader(bytes);
    Some(EventMsg {
        cycle: r.u64(),
        kind: r.u32(),
        controller_id: r.u64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sizes_are_the_documented_ones() {
        assert_eq!((STATE_BYTES, COMMAND_BYTES, EVENT_BYTES), (176, 264, 20));
    }

    #[test]
    fn messages_survive_the_wire_bit_for_bit() {
        let mut state = StateMsg {
            seq: 7,
            stamp_ns: 123_456_789,
            values: [0.0; 16],
            fresh: [0; 16],
            count: 5,
            done: 1,
            controller_id: u64::MAX - 3,
        };
        state.values[4] = -0.1 + 1e-17;
        state.values[15] = f64::MIN_POSITIVE;
        state.fresh[2] = 1;
        let bytes = encode_state(&state);
        assert_eq!(bytes.len(), STATE_BYTES);
        let back = decode_state(&bytes).expect("a state");
        assert_eq!(
            back.values.map(f64::to_bits),
            state.values.map(f64::to_bits)
        );
        assert_eq!(
            (back.seq, back.stamp_ns, back.fresh, back.count, back.done),
            (
                state.seq,
                state.stamp_ns,
                state.fresh,
                state.count,
                state.done
            )
        );
        assert_eq!(back.controller_id, state.controller_id);

        let mut command = CommandMsg {
            controller_id: 42,
            seq: crate::transport::messages::HELLO,
            values: [1.5; 8],
            estimate: [-2.25; 16],
            enable: 1,
            rejected: 2,
            readmitted: 3,
            publisher: [0x0123_4567_89ab_cdef, 9],
            solved: 1,
            solver_iterations: 154,
            solver_fallback: 0,
            primal_residual: 1.5e-7,
            dual_residual: -0.0,
        };
        command.values[7] = f64::NAN;
        let bytes = encode_command(&command);
        assert_eq!(bytes.len(), COMMAND_BYTES);
        let back = decode_command(&bytes).expect("a command");
        assert_eq!(
            back.values.map(f64::to_bits),
            command.values.map(f64::to_bits)
        );
        assert_eq!(back.estimate, command.estimate);
        assert_eq!(
            (
                back.controller_id,
                back.seq,
                back.enable,
                back.rejected,
                back.readmitted
            ),
            (42, command.seq, 1, 2, 3)
        );
        assert_eq!(back.publisher, command.publisher);
        assert_eq!(back.solve(), command.solve());
        assert_eq!(back.solve().map(|s| s.iterations), Some(154));
        assert_eq!(back.dual_residual.to_bits(), (-0.0f64).to_bits());

        let event = EventMsg {
            cycle: 9,
            kind: 3,
            controller_id: 5,
        };
        let back = decode_event(&encode_event(&event)).expect("an event");
        assert_eq!((back.cycle, back.kind, back.controller_id), (9, 3, 5));
    }

    #[test]
    fn a_payload_of_another_length_is_refused() {
        assert!(decode_state(&[0; STATE_BYTES - 1]).is_none());
        assert!(decode_command(&[0; COMMAND_BYTES + 1]).is_none());
        assert!(decode_command(&[0; STATE_BYTES]).is_none());
        assert!(decode_event(&[]).is_none());
    }
}
