#![cfg(unix)]
//! Issue 18: `upright emulate` exit lines are plain text (they printed Rust Debug structs), and
//! the Dynamixel one counts the garbage it dropped (after 1 MiB of garbage it said
//! `dropped_bytes: 0`: that field counted unread replies).

use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};
use upright_drivers::dynamixel::{SerialTransport, StreamDecoder, Transport};

mod common_emulator;

/// Ping to ID 1.
const PING: [u8; 10] = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E];
/// Bounds the wait for a reply, so that a deaf emulator fails the test instead of hanging it.
const HANG_GUARD: Duration = Duration::from_secs(20);

/// Starts `upright emulate ARGS` and reads `lines` terminal paths.
fn emulator(args: &[&str], lines: usize) -> (Child, Vec<String>) {
    common_emulator::start_lines(args, lines)
}

/// SIGINT to the emulator; its exit line.
fn stop(child: Child) -> String {
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let out: Output = child.wait_with_output().expect("the emulator exits");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    stderr
}

fn assert_plain_text(line: &str) {
    for debug in ["{", "}", "Stats", ": 0,"] {
        assert!(!line.contains(debug), "Debug text ({debug:?}) in: {line}");
    }
}

/// Waits for a status packet on `transport`.
fn await_status(transport: &mut SerialTransport) -> bool {
    let deadline = Instant::now() + HANG_GUARD;
    let (mut decoder, mut buf) = (StreamDecoder::new(), [0u8; 256]);
    loop {
        let n = transport.read_until(&mut buf, deadline).expect("read");
        if n == 0 {
            return false;
        }
        let mut seen = false;
        decoder.feed_all(&buf[..n], |result| seen |= result.is_ok());
        if seen {
            return true;
        }
    }
}

#[test]
fn the_dynamixel_emulator_counts_a_mebibyte_of_garbage_in_words() {
    let (child, paths) = emulator(&["dynamixel", "--ids", "1"], 1);
    let mut transport = SerialTransport::open(&paths[0], 57_600).expect("open the pty");
    // False starts and header fragments, never a whole packet.
    let garbage: Vec<u8> = (0..1usize << 20)
        .map(|i| match i % 13 {
            0 | 1 => 0xFF,
            2 => 0xFD,
            3 => 0x00,
            _ => (i.wrapping_mul(2_654_435_761) >> 11) as u8,
        })
        .collect();
    transport.write_all(&garbage).expect("garbage");
    transport.write_all(&PING).expect("ping");
    let answered = await_status(&mut transport);
    drop(transport);
    let line = stop(child);
    assert!(answered, "no reply after the garbage: {line}");
    assert!(
        line.contains("1048586 bytes received, 1 replies sent"),
        "{line}"
    );
    assert!(line.contains("1048576 received bytes dropped"), "{line}");
    assert_plain_text(&line);
}

#[test]
fn the_odrive_emulator_exit_line_is_text() {
    let (child, _) = emulator(&["odrive"], 1);
    let line = stop(child);
    assert!(line.contains("0 bytes received"), "{line}");
    assert_plain_text(&line);
}

#[test]
fn the_physics_emulators_exit_lines_are_text() {
    let (bbot, _) = emulator(
        &[
            "dynamixel",
            "--physics",
            "bbot",
            "--robot",
            "robots/bbot.toml",
        ],
        1,
    );
    let line = stop(bbot);
    assert!(line.contains("0 bytes received, 0 replies sent"), "{line}");
    assert_plain_text(&line);
    let (doggo, _) = emulator(
        &[
            "odrive",
            "--physics",
            "doggo",
            "--robot",
            "robots/doggo.toml",
        ],
        3,
    );
    let line = stop(doggo);
    assert!(line.contains("MoCap: "), "{line}");
    assert_plain_text(&line);
}
