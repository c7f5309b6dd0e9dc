//! How a log file ends, which decides how its damage reads: a file the writer finished ends
//! with its footer and the MCAP magic, so anything wrong before them is corruption; a file
//! without them was cut short (a crash, `kill -9`), and the record the end cuts is a truncation.

use super::crc32::crc32;
use super::damage::Damage;
use super::walk::Stop;

/// The first and last bytes of every MCAP file.
pub(crate) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Footer record: opcode, length 20, summary start, summary offset start, summary CRC.
const FOOTER_LEN: usize = 9 + 20;

/// Where a file's data section ends, by how the file ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FileEnd {
    /// Footer and magic are there: the data section is `MAGIC.len()..data_end`.
    Finished {
        /// Offset of the summary section, or of the footer when there is no summary.
        data_end: usize,
    },
    /// No footer: the data section runs to the end of the file, wherever the writer stopped.
    Unfinished,
}

/// How `bytes` (which start with the magic) end; the summary CRC is checked when stored.
pub(crate) fn file_end(bytes: &[u8]) -> Result<FileEnd, Stop> {
    if !bytes.ends_with(MAGIC) || bytes.len() <= MAGIC.len() {
        return Ok(FileEnd::Unfinished);
    }
    let footer_at = match bytes.len().checked_sub(MAGIC.len() + FOOTER_LEN) {
        Some(at) if at >= MAGIC.len() => at,
        _ => {
            return Err(bad_footer(
                0,
                "is missing: the file ends with the MCAP magic but is too short to hold one",
            ))
        }
    };
    let footer = &bytes[footer_at..footer_at + FOOTER_LEN];
    let field = |at: usize| u64::from_le_bytes(footer[at..at + 8].try_into().unwrap_or([0; 8]));
    if footer[0] != 0x02 || field(1) != 20 {
        return Err(bad_footer(
            footer_at,
            "is missing or damaged: the file ends with the MCAP magic, not after a footer record",
        ));
    }
    let summary_start = field(9);
    let summary_offsets = field(17);
    let stored = u32::from_le_bytes(footer[25..29].try_into().unwrap_or([0; 4]));
    let footer_at64 = footer_at as u64;
    let in_summary = |x: u64| x == 0 || (MAGIC.len() as u64..=footer_at64).contains(&x);
    if !in_summary(summary_start) || !in_summary(summary_offsets) {
        return Err(bad_footer(
            footer_at,
            &format!("points outside the file (summary at {summary_start}, summary offsets at {summary_offsets}, footer at {footer_at})"),
        ));
    }
    if summary_start == 0 {
        return Ok(FileEnd::Finished {
            data_end: footer_at,
        });
    }
    // In range, so it fits a usize.
    let start = summary_start as usize;
    if stored != 0 {
        // The summary CRC covers the summary section and the footer up to the CRC itself.
        let computed = crc32(&bytes[start..footer_at + FOOTER_LEN - 4]);
        if computed != stored {
            return Err(Stop::Damaged {
                offset: summary_start,
                damage: Damage::BadCrc {
                    what: "summary section",
                    stored,
                    computed,
                },
            });
        }
    }
    Ok(FileEnd::Finished { data_end: start })
}

fn bad_footer(offset: usize, why: &str) -> Stop {
    Stop::Damaged {
        offset: offset as u64,
        damage: Damage::BadFooter {
            why: why.to_string(),
        },
    }
}
