//! Walking MCAP records (opcode, u64 length, body) through a byte range, with every length
//! checked against the bytes that are there before anything is sliced: no byte sequence makes it
//! panic, allocate, or loop (each step consumes at least the 9-byte record header).

use super::damage::{Cut, Damage, Truncation};

/// No record upright writes comes near this (chunks close at ~120 KiB; the largest metadata is
/// the robot's TOML), so in a file cut short, a record claiming more is corruption, not a cut.
pub(crate) const MAX_RECORD_LEN: u64 = 256 << 20;

/// Bytes of a record's opcode and length.
const RECORD_HEADER: usize = 9;

/// One record.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RawRecord<'a> {
    /// Byte offset of the record in the file.
    pub offset: u64,
    /// Its opcode.
    pub opcode: u8,
    /// Its body.
    pub body: &'a [u8],
}

/// Why a walk stopped before the end of its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Stop {
    /// Corruption at `offset`.
    Damaged {
        /// Byte offset in the file.
        offset: u64,
        /// What is wrong.
        damage: Damage,
    },
    /// The writer did not finish: the file stops here.
    Cut(Truncation),
}

/// What the end of the walked bytes is.
#[derive(Clone, Copy, Debug)]
pub(crate) enum End {
    /// The end of a file the writer may not have finished: a record running past it was cut.
    FileCut,
    /// A boundary the records must respect ("in the file", "in its chunk"): running past it is
    /// corruption.
    Bound(&'static str),
}

/// An iterator over the records of `bytes`; it ends at the first [`Stop`].
pub(crate) struct Walker<'a> {
    bytes: &'a [u8],
    pos: usize,
    base: u64,
    end: End,
}

impl<'a> Walker<'a> {
    /// Walks `bytes`, which start at byte `base` of the file.
    pub(crate) fn new(bytes: &'a [u8], base: u64, end: End) -> Self {
        Self {
            bytes,
            pos: 0,
            base,
            end,
        }
    }

    /// The file offset of the next record.
    pub(crate) fn offset(&self) -> u64 {
        self.base + self.pos as u64
    }

    fn step(&mut self) -> Result<RawRecord<'a>, Stop> {
        let offset = self.offset();
        let rest = &self.bytes[self.pos..];
        let left = rest.len() as u64;
        if matches!(self.end, End::FileCut) && rest.iter().all(|&b| b == 0) {
            let cut = Cut::ZeroTail { bytes: left };
            return Err(Stop::Cut(Truncation { offset, cut }));
        }
        let Some((head, body)) = rest.split_first_chunk::<RECORD_HEADER>() else {
            return Err(
                self.past_end(offset, Cut::InHeader { available: left }, |within| {
                    Damage::HeaderCut {
                        available: left,
                        within,
                    }
                }),
            );
        };
        let opcode = head[0];
        if !(0x01..=0x0F).contains(&opcode) {
            return Err(Stop::Damaged {
                offset,
                damage: Damage::UnknownOpcode { opcode },
            });
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&head[1..]);
        let length = u64::from_le_bytes(len);
        let available = body.len() as u64;
        match usize::try_from(length).ok().filter(|&n| n <= body.len()) {
            Some(n) => {
                self.pos += RECORD_HEADER + n;
                Ok(RawRecord {
                    offset,
                    opcode,
                    body: &body[..n],
                })
            }
            None if matches!(self.end, End::FileCut) && length > MAX_RECORD_LEN => {
                Err(Stop::Damaged {
                    offset,
                    damage: Damage::LengthPastEnd {
                        opcode,
                        length,
                        available,
                        within: "in the file",
                    },
                })
            }
            None => {
                let cut = Cut::InRecord {
                    opcode,
                    length,
                    available,
                };
                Err(self.past_end(offset, cut, |within| Damage::LengthPastEnd {
                    opcode,
                    length,
                    available,
                    within,
                }))
            }
        }
    }

    /// A record that runs past the end: a cut in a file cut short, else corruption.
    fn past_end(&self, offset: u64, cut: Cut, damage: impl FnOnce(&'static str) -> Damage) -> Stop {
        match self.end {
            End::FileCut => Stop::Cut(Truncation { offset, cut }),
            End::Bound(within) => Stop::Damaged {
                offset,
                damage: damage(within),
            },
        }
    }
}

impl<'a> Iterator for Walker<'a> {
    type Item = Result<RawRecord<'a>, Stop>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let step = self.step();
        if step.is_err() {
            // Nothing after a stop can be trusted: the walk ends.
            self.pos = self.bytes.len();
        }
        Some(step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(opcode: u8, length: u64, body: &[u8]) -> Vec<u8> {
        let mut r = vec![opcode];
        r.extend_from_slice(&length.to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    #[test]
    fn walks_records_and_reports_their_file_offsets() {
        let mut bytes = record(0x01, 2, b"ab");
        bytes.extend(record(0x0F, 0, b""));
        let got: Vec<_> = Walker::new(&bytes, 8, End::Bound("in the file"))
            .map(|r| r.map(|r| (r.offset, r.opcode, r.body.len())))
            .collect();
        assert_eq!(got, vec![Ok((8, 0x01, 2)), Ok((19, 0x0F, 0))]);
    }

    #[test]
    fn a_huge_length_is_damage_even_where_a_cut_is_allowed() {
        let bytes = record(0x01, u64::MAX, b"abc");
        for end in [End::FileCut, End::Bound("in the file")] {
            let first = Walker::new(&bytes, 8, end).next().unwrap();
            assert!(
                matches!(
                    first,
                    Err(Stop::Damaged {
                        offset: 8,
                        damage: Damage::LengthPastEnd {
                            length: u64::MAX,
                            available: 3,
                            ..
                        }
                    })
                ),
                "{first:?}"
            );
        }
    }

    #[test]
    fn a_record_cut_by_the_end_of_the_file_is_a_cut_and_by_a_bound_damage() {
        let bytes = record(0x06, 100, b"abc");
        let cut = Walker::new(&bytes, 8, End::FileCut).next().unwrap();
        assert!(matches!(
            cut,
            Err(Stop::Cut(Truncation {
                offset: 8,
                cut: Cut::InRecord { .. }
            }))
        ));
        let bound = Walker::new(&bytes, 8, End::Bound("in its chunk"))
            .next()
            .unwrap();
        assert!(matches!(bound, Err(Stop::Damaged { offset: 8, .. })));
        let header = Walker::new(&bytes[..4], 8, End::FileCut).next().unwrap();
        assert!(matches!(
            header,
            Err(Stop::Cut(Truncation {
                cut: Cut::InHeader { available: 4 },
                ..
            }))
        ));
    }

    #[test]
    fn an_unknown_opcode_is_damage_and_a_zero_tail_a_cut() {
        let bytes = record(0x42, 0, b"");
        let first = Walker::new(&bytes, 8, End::FileCut).next().unwrap();
        assert!(matches!(
            first,
            Err(Stop::Damaged {
                damage: Damage::UnknownOpcode { opcode: 0x42 },
                ..
            })
        ));
        let zeros = [0u8; 40];
        let first = Walker::new(&zeros, 8, End::FileCut).next().unwrap();
        assert!(matches!(
            first,
            Err(Stop::Cut(Truncation {
                cut: Cut::ZeroTail { bytes: 40 },
                ..
            }))
        ));
        let first = Walker::new(&zeros, 8, End::Bound("in the file"))
            .next()
            .unwrap();
        assert!(matches!(
            first,
            Err(Stop::Damaged {
                damage: Damage::UnknownOpcode { opcode: 0 },
                ..
            })
        ));
    }
}
