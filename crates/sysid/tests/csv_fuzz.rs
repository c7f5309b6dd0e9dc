//! Fuzz target of the CSV reader, run on stable as a bounded proptest: random bytes and mangled
//! valid CSVs always give a data set or a typed error, never a panic, and never an allocation
//! larger than the sample limit allows (a counting allocator measures the largest request).
//!
//! Fixed case counts keep CI time bounded: see `CASES` and `IDENTIFY_CASES`.

use proptest::prelude::*;
use proptest::test_runner::Config;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use upright_sysid::data::MAX_SAMPLES;
use upright_sysid::{identify, Dataset, IdentifyOptions};

/// Inputs per reader target.
const CASES: u32 = 3000;
/// Inputs that are read and then identified (each identification is a few milliseconds).
const IDENTIFY_CASES: u32 = 200;

/// Tracks the largest allocation of the thread it is asked on (the harness allocates on its
/// own threads meanwhile).
struct Largest;

std::thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

fn note(size: usize) {
    // `try_with`: the thread-local may already be gone while a thread shuts down.
    let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
}

#[global_allocator]
static ALLOCATOR: Largest = Largest;

/// Reads `text` with `dt` and checks the outcome; returns the data set when there is one.
fn read_checked(text: &str, dt: Option<f64>) -> Result<Option<Dataset>, TestCaseError> {
    LARGEST.with(|l| l.set(0));
    let result = Dataset::from_csv_str(text, dt);
    // A column of the limit's length (8 bytes a sample), or a copy of the text: nothing more.
    let bound = 8 * MAX_SAMPLES + 16 * text.len() + 4096;
    let largest = LARGEST.with(Cell::get);
    prop_assert!(
        largest <= bound,
        "allocated {largest} bytes for {} bytes of CSV",
        text.len()
    );
    match result {
        Ok(ds) => {
            prop_assert!(ds.len() <= MAX_SAMPLES);
            prop_assert!(ds.dt().is_finite() && ds.dt() > 0.0);
            for name in ds.names() {
                // Finite, or a typed error naming the row.
                let _ = ds.column(name);
            }
            Ok(Some(ds))
        }
        Err(e) => {
            // Every error renders as a message, not as its Debug form.
            let text = e.to_string();
            prop_assert!(!text.is_empty() && text != format!("{e:?}"), "{text}");
            Ok(None)
        }
    }
}

/// A valid `t,u,y` CSV of `rows` rows every `dt` seconds.
fn valid_csv(rows: usize, dt: f64, seed: u64) -> String {
    let mut s = String::from("t,u,y\n");
    for k in 0..rows as u64 {
        let u = ((k + seed) * 2_654_435_761 % 1000) as f64 / 500.0 - 1.0;
        s.push_str(&format!(
            "{},{u},{}\n",
            k as f64 * dt,
            (k % 13) as f64 * 0.1
        ));
    }
    s
}

/// One edit of a CSV's bytes.
#[derive(Debug, Clone)]
enum Mangle {
    /// Replace the character at a position by one of the reader's special characters or text.
    Replace(usize, &'static str),
    /// Delete a range.
    Delete(usize, usize),
    /// Repeat a line.
    Duplicate(usize),
    /// Insert text at a position.
    Insert(usize, &'static str),
}

const PIECES: &[&str] = &[
    ",",
    "\n",
    "\r\n",
    "-",
    "e",
    "9",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "\"",
    "\u{feff}",
    " ",
    "",
    "t",
    "t,",
    ",,,,",
    "0x1p3",
    "١",
    "\u{0}",
    "1e6",
    "99999999999",
];

fn mangle() -> impl Strategy<Value = Mangle> {
    let piece = prop::sample::select(PIECES);
    prop_oneof![
        (any::<usize>(), piece.clone()).prop_map(|(at, p)| Mangle::Replace(at, p)),
        (any::<usize>(), 0usize..40).prop_map(|(at, len)| Mangle::Delete(at, len)),
        any::<usize>().prop_map(Mangle::Duplicate),
        (any::<usize>(), piece).prop_map(|(at, p)| Mangle::Insert(at, p)),
    ]
}

/// The character boundary at or before `at % (len + 1)`.
fn boundary(text: &str, at: usize) -> usize {
    let mut i = at % (text.len() + 1);
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(mut text: String, edits: &[Mangle]) -> String {
    for edit in edits {
        match *edit {
            Mangle::Replace(at, piece) => {
                let i = boundary(&text, at);
                let end = text[i..].chars().next().map_or(i, |c| i + c.len_utf8());
                text.replace_range(i..end, piece);
            }
            Mangle::Delete(at, len) => {
                let i = boundary(&text, at);
                let end = boundary(&text, i + len).max(i);
                text.replace_range(i..end, "");
            }
            Mangle::Duplicate(at) => {
                let lines: Vec<&str> = text.lines().collect();
                if !lines.is_empty() {
                    let k = at % lines.len();
                    let mut out: Vec<&str> = lines[..=k].to_vec();
                    out.extend(&lines[k..]);
                    text = out.join("\n");
                }
            }
            Mangle::Insert(at, piece) => {
                let i = boundary(&text, at);
                text.insert_str(i, piece);
            }
        }
    }
    text
}

fn dt_choice() -> impl Strategy<Value = Option<f64>> {
    prop_oneof![
        Just(None),
        (1e-12f64..10.0).prop_map(Some),
        prop::sample::select(vec![0.0, -1.0, f64::NAN, f64::INFINITY, 1e-300, 1e300])
            .prop_map(Some),
    ]
}

proptest! {
    #![proptest_config(Config { cases: CASES, ..Config::default() })]

    #[test]
    fn random_bytes_are_read_or_refused(
        bytes in prop::collection::vec(any::<u8>(), 0..2048),
        dt in dt_choice(),
    ) {
        let text = String::from_utf8_lossy(&bytes);
        read_checked(&text, dt)?;
        read_checked(&format!("t,u,y\n{text}"), dt)?;
    }

    #[test]
    fn mangled_csvs_are_read_or_refused(
        rows in 0usize..300,
        step in prop::sample::select(vec![1e-3, 0.01, 0.1, 1.0]),
        seed in 0u64..1000,
        edits in prop::collection::vec(mangle(), 1..8),
        dt in dt_choice(),
    ) {
        let text = apply(valid_csv(rows, step, seed), &edits);
        read_checked(&text, dt)?;
    }
}

proptest! {
    #![proptest_config(Config { cases: IDENTIFY_CASES, ..Config::default() })]

    #[test]
    fn what_is_read_is_identified_or_refused(
        rows in 0usize..400,
        seed in 0u64..1000,
        edits in prop::collection::vec(mangle(), 0..4),
    ) {
        let text = apply(valid_csv(rows, 0.01, seed), &edits);
        if let Some(ds) = read_checked(&text, None)? {
            if let Err(e) = identify(&ds, &IdentifyOptions::default()) {
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }
}
