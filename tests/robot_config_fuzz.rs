//! Fuzz target for the robot-config reader, run on stable as a bounded proptest: the shipped
//! configs with random mutations (numbers replaced by NaN, infinities, negative, huge or tiny
//! values; lines dropped or duplicated; keys renamed; random bytes inserted; the file cut
//! short). Loading must give a config whose every number is finite, or a typed error pointing
//! at a line inside the file; never a panic.

use proptest::prelude::*;
use std::path::Path;
use upright::config::{ModelConfig, RobotConfig};

const BBOT: &str = include_str!("../robots/bbot.toml");
const DOGGO: &str = include_str!("../robots/doggo.toml");

/// Fuzz inputs per run: about 3 s in a debug build.
const CASES: u32 = 3000;

/// The same inputs on every run (a failure reproduces), [`CASES`] of them.
fn config() -> ProptestConfig {
    ProptestConfig {
        cases: CASES,
        rng_seed: proptest::test_runner::RngSeed::Fixed(18),
        ..ProptestConfig::default()
    }
}

/// What a number may become.
const NUMBERS: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "-inf",
    "-1",
    "-5.0",
    "0",
    "0.0",
    "-0.0",
    "1e300",
    "-1e300",
    "1e-300",
    "1e9",
    "3",
    "99",
    "255",
    "256",
    "65536",
    "4294967296",
    "18446744073709551616",
    "1e30",
    "0.7",
    "[1.0, 2.0, 3.0]",
    "[]",
    "\"x\"",
];

/// One edit of a config text; indices are taken modulo what the text has.
#[derive(Clone, Debug)]
enum Mutation {
    /// The `which`-th number becomes `NUMBERS[with]`.
    Number { which: usize, with: usize },
    /// A line is removed.
    DropLine(usize),
    /// A line appears twice.
    DuplicateLine(usize),
    /// The key of a line gets a suffix (an unknown key, and the real one missing).
    RenameKey(usize),
    /// Bytes are inserted (read as UTF-8, lossily, as a text file would be).
    Bytes { at: usize, bytes: Vec<u8> },
    /// The text ends early.
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<usize>(), 0..NUMBERS.len())
            .prop_map(|(which, with)| Mutation::Number { which, with }),
        1 => any::<usize>().prop_map(Mutation::DropLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => any::<usize>().prop_map(Mutation::RenameKey),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, bytes)| Mutation::Bytes { at, bytes }),
        1 => any::<usize>().prop_map(Mutation::Truncate),
    ]
}

/// Byte ranges of the number literals of `text` (a digit, possibly after a sign, through the
/// following digits, letters, dots, underscores and exponent signs).
fn numbers(text: &str) -> Vec<std::ops::Range<usize>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            || (matches!(b[i], b'-' | b'+') && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let after_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !after_word {
            let start = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric()
                    || matches!(b[i], b'.' | b'_')
                    || (matches!(b[i], b'-' | b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push(start..i);
        } else {
            i += 1;
        }
    }
    out
}

fn apply(text: &str, m: &Mutation) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let line = |i: usize| i % lines.len().max(1);
    match m {
        Mutation::Number { which, with } => {
            let spans = numbers(text);
            match spans.get(which % spans.len().max(1)) {
                Some(r) => format!("{}{}{}", &text[..r.start], NUMBERS[*with], &text[r.end..]),
                None => text.to_string(),
            }
        }
        Mutation::DropLine(i) => {
            let mut l = lines.clone();
            if !l.is_empty() {
                l.remove(line(*i));
            }
            l.join("\n")
        }
        Mutation::DuplicateLine(i) => {
            let mut l = lines.clone();
            if !l.is_empty() {
                let at = line(*i);
                l.insert(at, lines[at]);
            }
            l.join("\n")
        }
        Mutation::RenameKey(i) => {
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            if let Some(s) = l.get_mut(line(*i)) {
                if let Some(eq) = s.find(" =") {
                    s.insert_str(eq, "_renamed");
                }
            }
            l.join("\n")
        }
        Mutation::Bytes { at, bytes } => {
            let mut raw = text.as_bytes().to_vec();
            let at = at % (raw.len() + 1);
            raw.splice(at..at, bytes.iter().copied());
            String::from_utf8_lossy(&raw).into_owned()
        }
        Mutation::Truncate(at) => {
            let mut at = at % (text.len() + 1);
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            text[..at].to_string()
        }
    }
}

/// Every float a loaded config holds.
fn floats(c: &RobotConfig) -> Vec<f64> {
    let mut v = vec![*c.loop_.rate_hz.get_ref(), c.loop_.duration_s];
    if let ModelConfig::Matrices { a, b } = &c.model {
        v.extend(a.iter().chain(b).flatten());
    }
    v.extend(c.lqr.q_diag.get_ref());
    v.extend(c.lqr.r_diag.get_ref());
    v.extend(c.estimator.process_noise_diag.get_ref());
    v.extend(c.estimator.gate_chi2);
    for s in &c.sensors {
        v.push(s.noise_variance);
        v.extend(s.window.into_iter().flatten());
    }
    for a in &c.actuators {
        v.extend([a.scale, a.limit, a.deadband_compensation]);
        v.extend(a.rate_limit);
    }
    v.extend(c.safety.tilt_limit);
    v.push(c.sim.initial_pitch);
    v.extend(c.sim.push_at_s);
    v.extend(c.sim.push_impulse);
    v.extend(c.sim.undeclared_deadband);
    v
}

/// What loading `text` must give.
fn check(text: &str) -> Result<(), TestCaseError> {
    let path = Path::new("fuzzed.toml");
    match RobotConfig::from_str_at(text, path) {
        Ok(config) => {
            let bad: Vec<f64> = floats(&config)
                .into_iter()
                .filter(|v| !v.is_finite())
                .collect();
            prop_assert!(bad.is_empty(), "loaded with non-finite {bad:?}");
            prop_assert!(config.lqr.r_diag.get_ref().iter().all(|&r| r > 0.0));
            prop_assert!(config.actuators.iter().all(|a| a.limit > 0.0));
        }
        Err(e) => {
            let message = e.to_string();
            let lines = text.lines().count().max(1);
            let line = e.line();
            prop_assert!(
                line.is_some_and(|l| (1..=lines + 1).contains(&l)),
                "line {line:?} outside 1..={} in {message}",
                lines + 1
            );
            prop_assert!(message.starts_with("fuzzed.toml"), "{message}");
            prop_assert!(!message.contains("Some("), "{message}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_mutated_robot_config_loads_or_names_a_line_of_the_file(
        doggo in any::<bool>(),
        mutations in proptest::collection::vec(mutation(), 1..4),
    ) {
        let mut text = if doggo { DOGGO } else { BBOT }.to_string();
        for m in &mutations {
            text = apply(&text, m);
        }
        check(&text)?;
    }
}

#[test]
fn every_number_of_the_shipped_configs_is_found_by_the_mutator() {
    let found: Vec<&str> = numbers("a = [-0.8, 1e-4]\nb_2 = 10.83 # x1\nc = +3")
        .iter()
        .map(|r| &"a = [-0.8, 1e-4]\nb_2 = 10.83 # x1\nc = +3"[r.clone()])
        .collect();
    assert_eq!(found, ["-0.8", "1e-4", "10.83", "+3"]);
    assert!(numbers(BBOT).len() > 50 && numbers(DOGGO).len() > 100);
}

#[test]
fn deeply_nested_arrays_are_an_error_not_a_stack_overflow() {
    for depth in [100, 10_000] {
        let text = format!("{}\nx = {}{}", BBOT, "[".repeat(depth), "]".repeat(depth));
        check(&text).expect("a typed error");
    }
}
