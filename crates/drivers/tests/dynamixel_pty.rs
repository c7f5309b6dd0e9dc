#![cfg(feature = "dynamixel")]
#![cfg(unix)]
//! The master on real bytes: a `serialport` transport opened on the pseudo-terminal of an
//! emulated bus served on its own thread. Also the `emulate` entry point (path on the first
//! line, stop flag), the `--link` symbolic link, and the Linux latency timer check on a fake
//! sysfs tree.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use upright_drivers::dynamixel::control_table::{address, item};
use upright_drivers::dynamixel::device::{EmulatedBus, PresentState};
use upright_drivers::dynamixel::pty_server::emulate;
use upright_drivers::dynamixel::xm430_setup::shutdown;
use upright_drivers::dynamixel::{
    Error, LatencyTimer, Master, PtyServer, SerialTransport, StateRead, Xm430Setup,
};

/// Generous: the emulator thread shares two cores with builds; timing is never asserted.
const MARGIN: Duration = Duration::from_millis(500);

fn state_of(id: u8) -> PresentState {
    let id = i32::from(id);
    PresentState {
        pwm: (id * 11) as i16,
        current: (-id * 3) as i16,
        velocity: id * 40 - 130,
        position: id * 700 - 1,
    }
}

fn seeded_bus(ids: &[u8]) -> EmulatedBus {
    let mut bus = EmulatedBus::with_ids(ids);
    for &id in ids {
        if let Some(servo) = bus.servo_mut(id) {
            servo.set_present(state_of(id));
        }
    }
    bus
}

fn open_master(path: &Path) -> Master<SerialTransport> {
    let transport = SerialTransport::open(&path.to_string_lossy(), 1_000_000).unwrap();
    assert_eq!(transport.latency_timer(), &LatencyTimer::NotUsbSerial);
    let link = transport.link(Duration::from_micros(500));
    Master::new(transport, link).with_margin(MARGIN)
}

#[test]
fn master_over_a_pseudo_terminal() {
    let ids = [1, 2, 3, 4, 5, 6];
    let server = PtyServer::open(seeded_bus(&ids), None).unwrap();
    assert!(server.path().starts_with("/dev/pts"), "{:?}", server.path());
    let running = server.spawn().unwrap();
    let mut master = open_master(running.path());

    let ping = master.ping(3).unwrap();
    assert_eq!((ping.model_number, ping.firmware_version), (1030, 0x26));
    assert_eq!(
        master
            .read_item(2, item("present position").unwrap())
            .unwrap(),
        1399
    );
    // A stuffed write and its stuffed reply, through the terminal.
    let homing = item("homing offset").unwrap();
    master.write_item(1, homing, -131_073).unwrap();
    assert_eq!(master.read_item(1, homing).unwrap(), -131_073);

    // An absent servo: a typed timeout after the deadline, nothing retried.
    match master.ping(42) {
        Err(Error::Timeout {
            expected_bytes,
            received,
            waited,
        }) => {
            assert_eq!((expected_bytes, received), (14, 0));
            assert!(waited >= MARGIN);
        }
        other => panic!("expected a timeout, got {other:?}"),
    }
    // And the bus is usable right after. (Before the setup: the wait would trip the bus
    // watchdog of every servo, which then refuses goals, as a real one does.)
    assert_eq!(master.ping(1).unwrap().model_number, 1030);

    Xm430Setup::default().apply(&mut master, &ids).unwrap();
    for servos in [2usize, 6] {
        let ids = &ids[..servos];
        let goals: Vec<i16> = ids.iter().map(|&id| 40 * i16::from(id) - 150).collect();
        for mode in [StateRead::Fast, StateRead::Sync] {
            let mut present = vec![PresentState::default(); servos];
            master.cycle_with(ids, &goals, &mut present, mode).unwrap();
            let expected: Vec<PresentState> = ids.iter().map(|&id| state_of(id)).collect();
            assert_eq!(present, expected, "{mode:?}, {servos} servos");
        }
    }

    let goals = [123, -45, 0, 0, 0, 0];
    let mut present = [PresentState::default(); 6];
    master.cycle(&ids, &goals, &mut present).unwrap();
    drop(master);

    // A second client on the same terminal.
    let mut master = open_master(running.path());
    shutdown(&mut master, &ids).unwrap();
    drop(master);

    let server = running.stop().unwrap();
    let stats = server.stats();
    assert!(stats.replies > 20, "{stats:?}");
    assert_eq!(stats.unsent_reply_bytes, 0);
    assert_eq!(stats.dropped_input_bytes, 0);
    let bus = server.into_bus();
    for &id in &ids {
        let servo = bus.servo(id).unwrap();
        assert_eq!(servo.value_at(address::OPERATING_MODE), Some(16));
        assert_eq!(servo.value_at(address::RETURN_DELAY_TIME), Some(0));
        assert!(!servo.torque_enabled(), "shut down");
    }
    assert_eq!(bus.servo(1).unwrap().goal_pwm(), 123);
    assert_eq!(bus.servo(2).unwrap().goal_pwm(), -45);
}

#[test]
fn four_and_a_half_megabaud_where_the_system_allows() {
    let running = PtyServer::open(seeded_bus(&[1]), None)
        .unwrap()
        .spawn()
        .unwrap();
    let path = running.path().to_string_lossy().into_owned();
    let mut transport = SerialTransport::open(&path, 4_500_000).unwrap();
    assert_eq!(transport.baud(), 4_500_000);
    assert_eq!(transport.link(Duration::ZERO).baud, 4_500_000);
    transport.set_baud(57_600).unwrap();
    assert_eq!(transport.baud(), 57_600);
    transport.set_baud(4_500_000).unwrap();
    let link = transport.link(Duration::from_micros(500));
    let mut master = Master::new(transport, link).with_margin(MARGIN);
    assert_eq!(master.ping(1).unwrap().model_number, 1030);
}

/// Sends each written chunk to a channel, so the test sees the first line as it is printed.
struct Lines(mpsc::Sender<Vec<u8>>);

impl Write for Lines {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let _ = self.0.send(buf.to_vec());
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("upright-dxl-{}-{name}", std::process::id()))
}

#[test]
fn emulate_prints_the_path_first_links_it_and_stops_on_the_flag() {
    let link = temp_path("link");
    let stop = Arc::new(AtomicBool::new(false));
    let (sender, lines) = mpsc::channel();
    let thread = {
        let (stop, link) = (Arc::clone(&stop), link.clone());
        std::thread::spawn(move || emulate(&[4, 7], Some(&link), &stop, &mut Lines(sender)))
    };
    let printed = lines.recv_timeout(Duration::from_secs(10)).unwrap();
    let printed = String::from_utf8(printed).unwrap();
    let path = printed.strip_suffix('\n').unwrap();
    assert!(path.starts_with("/dev/pts/"), "{printed:?}");
    assert_eq!(std::fs::read_link(&link).unwrap(), Path::new(path));

    // Through the link, as `--link` users do.
    let mut master = open_master(&link);
    assert_eq!(master.ping(7).unwrap().model_number, 1030);
    assert!(matches!(master.ping(1), Err(Error::Timeout { .. })));
    drop(master);

    stop.store(true, Ordering::Relaxed);
    let stats = thread.join().unwrap().unwrap();
    assert_eq!(stats.replies, 1);
    assert!(!link.exists(), "the link is removed on exit");
}

/// A test's own folder under the temp dir, removed when the test passes (kept to look at when
/// it fails).
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Self {
        let dir = temp_path(test);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A sysfs tree in `scratch` whose `device` has the latency timer `contents`.
fn fake_sysfs(scratch: &Scratch, device: &str, contents: &str) -> PathBuf {
    let root = scratch.0.join(format!("sysfs-{device}"));
    let dir = root.join(device);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("latency_timer"), contents).unwrap();
    root
}

#[test]
fn latency_timer_warns_with_the_exact_fix_above_one_ms() {
    let scratch = Scratch::new("latency-timer");
    let root = fake_sysfs(&scratch, "ttyUSB0", "16\n");
    let check = LatencyTimer::of_port_in(&root, Path::new("/dev/ttyUSB0"));
    let file = root.join("ttyUSB0/latency_timer");
    assert_eq!(
        check,
        LatencyTimer::Set {
            device: "ttyUSB0".into(),
            path: file.clone(),
            timer: Duration::from_millis(16),
        }
    );
    assert!(check.is_too_high());
    assert_eq!(check.hold_back(), Duration::from_millis(16));
    let warning = check.warning().unwrap();
    assert!(warning.contains("is 16 ms"), "{warning}");
    assert!(
        warning.contains(&format!("echo 1 | sudo tee {}", file.display())),
        "{warning}"
    );
    assert!(warning.contains("ATTR{latency_timer}=\"1\""), "{warning}");

    let root = fake_sysfs(&scratch, "ttyUSB1", "1\n");
    let fine = LatencyTimer::of_port_in(&root, Path::new("/dev/ttyUSB1"));
    assert_eq!(fine.hold_back(), Duration::from_millis(1));
    assert!(!fine.is_too_high());
    assert_eq!(fine.warning(), None);

    let root = fake_sysfs(&scratch, "ttyUSB2", "fast");
    let unreadable = LatencyTimer::of_port_in(&root, Path::new("/dev/ttyUSB2"));
    assert!(matches!(unreadable, LatencyTimer::Unreadable { .. }));
    assert_eq!(unreadable.hold_back(), Duration::from_millis(16));
    assert!(unreadable.warning().unwrap().contains("16 ms"));

    // No such device in sysfs (a pseudo-terminal, a native UART).
    assert_eq!(
        LatencyTimer::of_port_in(&root, Path::new("/dev/ttyS0")),
        LatencyTimer::NotUsbSerial
    );
}

#[test]
fn latency_timer_follows_links_to_the_device() {
    let scratch = Scratch::new("latency-links");
    let root = fake_sysfs(&scratch, "ttyUSB3", "2");
    let device = scratch.0.join("dev-ttyUSB3");
    std::fs::write(&device, "").unwrap();
    let by_id = scratch
        .0
        .join("usb-FTDI_USB__-__Serial_Converter-if00-port0");
    std::os::unix::fs::symlink(&device, &by_id).unwrap();
    // The resolved file name is "dev-ttyUSB3"; point sysfs at that name.
    let resolved = std::fs::canonicalize(&by_id).unwrap();
    let name = resolved.file_name().unwrap().to_str().unwrap().to_owned();
    std::fs::rename(root.join("ttyUSB3"), root.join(&name)).unwrap();
    match LatencyTimer::of_port_in(&root, &by_id) {
        LatencyTimer::Set { device, timer, .. } => {
            assert_eq!((device, timer), (name, Duration::from_millis(2)));
        }
        other => panic!("expected the timer, got {other:?}"),
    }
}

/// Ping to ID 1.
const PING: [u8; 10] = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E];
/// Bounds every wait of the deafness tests, so that a deaf emulator fails them instead of
/// hanging them. Never reached by a working one, however loaded the machine.
const HANG_GUARD: Duration = Duration::from_secs(10);

/// Writes each of `writes` to the terminal at `path` (one write call each for a short one, so
/// that it arrives whole), then reads until a status packet decodes and returns its ID; `None`
/// if none came within [`HANG_GUARD`].
fn first_status_after(path: &Path, writes: &[&[u8]]) -> Option<u8> {
    use upright_drivers::dynamixel::{StreamDecoder, Transport};
    let mut transport = SerialTransport::open(&path.to_string_lossy(), 57_600).unwrap();
    for bytes in writes {
        transport.write_all(bytes).unwrap();
    }
    let deadline = std::time::Instant::now() + HANG_GUARD;
    let (mut decoder, mut buf) = (StreamDecoder::new(), [0u8; 256]);
    loop {
        let n = transport.read_until(&mut buf, deadline).unwrap();
        if n == 0 {
            return None;
        }
        let mut id = None;
        decoder.feed_all(&buf[..n], |result| {
            if let Ok(frame) = result {
                id = id.or(Some(frame.id));
            }
        });
        if id.is_some() {
            return id;
        }
    }
}

/// Issue 18: `FF FF FD` then a valid ping. The stray header's fourth byte (FF, not the
/// reserved 00) made it a header whose LEN was read from the ping: 253 bytes swallowed.
#[test]
fn the_emulator_answers_a_ping_after_a_stray_header() {
    let running = PtyServer::open(seeded_bus(&[1]), None)
        .unwrap()
        .spawn()
        .unwrap();
    let mut bytes = vec![0xFF, 0xFF, 0xFD];
    bytes.extend_from_slice(&PING);
    assert_eq!(first_status_after(running.path(), &[&bytes]), Some(1));
}

/// Issue 18: a valid header announcing 255 bytes, then a ping, then silence. The pause ends
/// the false packet (a servo drops a packet after an inter-byte gap), and the ping inside it
/// is found. Whether the emulator sees the pause before the ping or after it, it answers.
#[test]
fn the_emulator_drops_a_packet_cut_short_by_a_pause() {
    let running = PtyServer::open(seeded_bus(&[1]), None)
        .unwrap()
        .spawn()
        .unwrap();
    let mut bytes = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0x00];
    bytes.extend_from_slice(&PING);
    assert_eq!(first_status_after(running.path(), &[&bytes]), Some(1));
}

/// Issue 18: after 1 MiB of garbage the exit line said `dropped_bytes: 0` (a count of unread
/// replies). Every garbage byte is now counted as dropped, and the line is plain text.
#[test]
fn garbage_is_counted_and_the_summary_is_text() {
    let running = PtyServer::open(seeded_bus(&[1]), None)
        .unwrap()
        .spawn()
        .unwrap();
    // Header fragments and false starts, never a whole packet (no CRC-valid LEN fits).
    let garbage: Vec<u8> = (0..1usize << 20)
        .map(|i| match i % 11 {
            0 | 1 => 0xFF,
            2 => 0xFD,
            3 => 0x00,
            _ => (i.wrapping_mul(2_654_435_761) >> 13) as u8,
        })
        .collect();
    let mut alone = upright_drivers::dynamixel::StreamDecoder::new();
    let mut frames = 0;
    alone.feed_all(&garbage, |result| frames += usize::from(result.is_ok()));
    alone.flush_idle(|result| frames += usize::from(result.is_ok()));
    assert_eq!(
        frames, 0,
        "the garbage holds no packet, however a pause splits it"
    );
    assert_eq!(
        first_status_after(running.path(), &[&garbage, &PING]),
        Some(1)
    );
    let stats = running.stop().unwrap().stats();
    assert_eq!(stats.bytes_in, (1 << 20) + 10);
    // The ping decoded after all the garbage, so all of it had been dropped by then.
    assert_eq!(stats.dropped_input_bytes, 1 << 20);
    assert!(
        stats.rejected_packets + stats.truncated_packets > 0,
        "{stats:?}"
    );
    let line = stats.to_string();
    assert!(line.contains("1048576 received bytes dropped"), "{line}");
    assert!(
        !line.contains('{') && !line.contains("ServeStats"),
        "{line}"
    );
}
