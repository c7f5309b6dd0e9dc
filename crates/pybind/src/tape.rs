//! A compact record of the calls that changed an object, for objects that pickle by being
//! built again and doing the same calls again (robots, Kalman filters, safety layers).
//!
//! Each call is a kind tag with its numbers and flags, stored flat (a Bbot step costs 29 bytes).
//! The record is bounded: past [`TAPE_LIMIT`] numbers it stops and says so, and the object then
//! refuses to pickle with a message, instead of growing without end in a long-running loop.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

/// Most numbers (and separately flags, and calls) a tape keeps: 2²² (32 MiB of numbers).
pub(crate) const TAPE_LIMIT: usize = 1 << 22;

#[derive(Clone, Copy, Debug)]
struct Entry {
    kind: u8,
    values: u32,
    flags: u32,
}

/// The calls, in order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Tape {
    entries: Vec<Entry>,
    values: Vec<f64>,
    flags: Vec<bool>,
    full: bool,
}

impl Tape {
    /// Records one call; once the tape is full it records nothing more.
    pub(crate) fn record(&mut self, kind: u8, values: &[f64], flags: &[bool]) {
        if self.full
            || self.entries.len() >= TAPE_LIMIT
            || self.values.len() + values.len() > TAPE_LIMIT
            || self.flags.len() + flags.len() > TAPE_LIMIT
        {
            self.full = true;
            return;
        }
        self.entries.push(Entry {
            kind,
            values: values.len() as u32,
            flags: flags.len() as u32,
        });
        self.values.extend_from_slice(values);
        self.flags.extend_from_slice(flags);
    }

    /// The calls recorded: `(kind, numbers, flags)`.
    pub(crate) fn iter(&self) -> impl Iterator<Item = (u8, &[f64], &[bool])> + '_ {
        let (mut v, mut f) = (0, 0);
        self.entries.iter().map(move |e| {
            let (nv, nf) = (e.values as usize, e.flags as usize);
            let item = (e.kind, &self.values[v..v + nv], &self.flags[f..f + nf]);
            v += nv;
            f += nf;
            item
        })
    }

    /// `TypeError` if the tape filled up (the object can no longer be rebuilt from it).
    pub(crate) fn complete(&self, what: &str) -> PyResult<()> {
        if !self.full {
            return Ok(());
        }
        Err(PyTypeError::new_err(format!(
            "cannot pickle this {what}: it is pickled by replaying its history, and that passed \
             {TAPE_LIMIT} numbers (32 MiB) and is no longer kept; pickle it earlier, or build a \
             new one"
        )))
    }
}
