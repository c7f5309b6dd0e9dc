//! Bbot's control cycle over one pseudo-terminal against the emulated XM430 bus, for 2 and 6
//! servos: Sync Write of Goal PWM + a read of Present PWM, Current, Velocity and Position
//! (124, 12 bytes), side by side for
//! - upright's `Master::cycle` (Fast Sync Read) and `Master::cycle_with(.., StateRead::Sync)`,
//! - the `dynamixel2` crate (Sync Read: it has no Fast Sync Read),
//! - upright's cycle on `EmulatedTransport`, in memory: the protocol work alone,
//! - the official Python DynamixelSDK (Fast Sync Read; `tests/python/bench_cycle.py`, timed
//!   inside Python; skipped with a message when `dynamixel_sdk` is not importable).
//!
//! The servos are set up first (Return Delay 0, PWM mode, torque on, no watchdog). The
//! emulator serves on its own thread; a pseudo-terminal has no wire time, so this measures
//! the software on both sides and the kernel's terminal layer. The row `pty floor` is that
//! layer alone: the same number of bytes each way, answered by a thread that does no protocol
//! work, through upright's `SerialTransport`. No client can be faster than it.
//!
//! Every row over the pty runs twice: with the CPUs' default idle states, and with idle CPUs
//! held awake (`CpuWakeLatency::hold(0)`, what `upright run --rt` asks for): waking an idle
//! vCPU is what makes most of a pseudo-terminal round trip on a virtual machine. The second
//! set is skipped with a message when `/dev/cpu_dma_latency` cannot be written (not root).
//!
//! Each row also prints the CPU time of the client's thread per cycle (`client CPU per
//! cycle`). The Python SDK busy-polls its port (pyserial with a zero timeout), so its figure
//! is close to its wall time and counts its waiting too.
//!
//! `cargo bench -p upright-drivers --bench dynamixel_cycle`

use std::hint::black_box;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use dynamixel2::instructions::SyncWriteData;
use upright_drivers::cpu_wake_latency::CpuWakeLatency;
use upright_drivers::dynamixel::device::{EmulatedBus, PresentState};
use upright_drivers::dynamixel::wire_time::{pwm_cycle, LinkTiming};
use upright_drivers::dynamixel::{
    EmulatedTransport, Master, PtyServer, RunningServer, SerialTransport, StateRead, Transport,
    Xm430Setup,
};

#[path = "../tests/dynamixel_python/mod.rs"]
mod dynamixel_python;
use dynamixel_python::python;

type Bencher<'a> = criterion::Bencher<'a, WallTime>;

const IDS: [u8; 6] = [1, 2, 3, 4, 5, 6];
const BAUD: u32 = 4_000_000;

/// The six servos, set up, with distinct present states, served on a pseudo-terminal.
fn serve() -> RunningServer {
    PtyServer::open(set_up_bus(), None)
        .expect("pseudo-terminal")
        .spawn()
        .expect("server thread")
}

/// The six servos, set up (Return Delay 0, PWM mode, torque on, no watchdog), with distinct
/// present states.
fn set_up_bus() -> EmulatedBus {
    let mut bus = EmulatedBus::with_ids(&IDS);
    for &id in &IDS {
        let id32 = i32::from(id);
        bus.servo_mut(id).expect("servo").set_present(PresentState {
            pwm: i16::from(id),
            current: -i16::from(id),
            velocity: 10 * id32,
            position: 1000 * id32,
        });
    }
    let link = LinkTiming {
        baud: BAUD,
        latency_timer: Duration::ZERO,
        return_delay: Duration::from_micros(500),
    };
    let mut master = Master::new(EmulatedTransport::new(bus), link);
    let setup = Xm430Setup {
        bus_watchdog: 0,
        ..Xm430Setup::default()
    };
    setup.apply(&mut master, &IDS).expect("setup");
    master.into_transport().into_bus()
}

fn upright_master(path: &Path) -> Master<SerialTransport> {
    let transport = SerialTransport::open(&path.to_string_lossy(), BAUD).expect("open");
    let link = transport.link(Duration::ZERO);
    // The emulator thread competes for two cores: a generous margin, never hit when healthy.
    Master::new(transport, link).with_margin(Duration::from_millis(100))
}

fn goals(servos: usize, i: u64) -> [i16; 6] {
    let goal = (i % 200) as i16 - 100;
    let mut goals = [0i16; 6];
    goals.iter_mut().take(servos).for_each(|g| *g = goal);
    goals
}

/// What a row's cycles cost beyond their wall time: how many ran, the CPU time the client's
/// thread spent on them (its own work and its system calls; not its waiting, unless it
/// busy-polls, as the Python SDK does) and how many
/// failed (a timeout when the machine stalls the emulator; a control loop would lose those
/// cycles, so they are counted, not retried).
struct Tally {
    cycles: u64,
    /// `None` once a reading was unavailable.
    cpu: Option<Duration>,
    failures: u64,
}

impl Default for Tally {
    fn default() -> Self {
        Self {
            cycles: 0,
            cpu: Some(Duration::ZERO),
            failures: 0,
        }
    }
}

impl Tally {
    /// Prints the row's CPU time per cycle, and its failures if any.
    fn report(&self, group: &str, name: &str) {
        if self.cycles == 0 {
            return; // filtered out or listed, not run
        }
        match self.cpu {
            Some(cpu) => {
                let per_cycle = cpu.as_secs_f64() * 1e6 / self.cycles as f64;
                eprintln!("client CPU per cycle: {per_cycle:8.2} µs  {group}/{name}");
            }
            None => eprintln!("client CPU per cycle: not available  {group}/{name}"),
        }
        if self.failures > 0 {
            eprintln!("{group}/{name}: {} cycles failed", self.failures);
        }
    }
}

/// CPU time the calling thread has run (`/proc/thread-self/schedstat`, nanoseconds); `None`
/// where the kernel does not provide it.
fn thread_cpu() -> Option<Duration> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace()
        .next()?
        .parse()
        .ok()
        .map(Duration::from_nanos)
}

/// Times `cycle` (true: it succeeded) for criterion, adding the CPU time of the timed batches
/// (not criterion's own analysis) and the cycle count to `tally`.
fn timed_cycles(b: &mut Bencher<'_>, tally: &mut Tally, mut cycle: impl FnMut(u64) -> bool) {
    b.iter_custom(|iters| {
        let (cpu, wall) = (thread_cpu(), Instant::now());
        for _ in 0..iters {
            tally.cycles += 1;
            tally.failures += u64::from(!cycle(tally.cycles));
        }
        let elapsed = wall.elapsed();
        tally.cpu = match (tally.cpu, cpu, thread_cpu()) {
            (Some(sum), Some(start), Some(end)) => Some(sum + end.saturating_sub(start)),
            _ => None,
        };
        elapsed
    });
}

type Group<'a> = BenchmarkGroup<'a, WallTime>;

/// Upright's cycle through `master`; `place` says where its emulator is.
fn bench_upright<T: Transport>(
    c: &mut Group<'_>,
    group: &str,
    mut master: Master<T>,
    place: &str,
    servos: usize,
    mode: StateRead,
) {
    let ids = &IDS[..servos];
    let mut present = [PresentState::default(); 6];
    let name = match mode {
        StateRead::Fast => format!("upright{place} (fast sync read)"),
        StateRead::Sync => format!("upright{place} (sync read)"),
    };
    let mut tally = Tally::default();
    c.bench_function(&name, |b| {
        timed_cycles(b, &mut tally, |i| {
            let goals = goals(servos, i);
            let result = master.cycle_with(ids, &goals[..servos], &mut present[..servos], mode);
            black_box(&present);
            result.is_ok()
        })
    });
    tally.report(group, &name);
    if tally.cycles > 0 {
        assert_eq!(present[servos - 1].position, 1000 * servos as i32);
    }
}

/// A master on the emulator in memory: the protocol work of client and emulator together,
/// without a kernel in between.
fn in_memory_master() -> Master<EmulatedTransport> {
    let link = LinkTiming {
        baud: BAUD,
        latency_timer: Duration::ZERO,
        return_delay: Duration::ZERO,
    };
    Master::new(EmulatedTransport::new(set_up_bus()), link)
}

fn bench_dynamixel2(c: &mut Group<'_>, group: &str, path: &Path, servos: usize) {
    let name = "dynamixel2 (sync read)";
    let ids = &IDS[..servos];
    let mut bus = dynamixel2::Bus::open(path, BAUD).expect("open");
    let mut positions = [0i32; 6];
    let mut tally = Tally::default();
    c.bench_function(name, |b| {
        timed_cycles(b, &mut tally, |i| {
            let goals = goals(servos, i);
            let data = ids
                .iter()
                .zip(goals)
                .map(|(&motor_id, goal)| SyncWriteData {
                    motor_id,
                    data: goal.to_le_bytes(),
                });
            if bus.sync_write(100, 2, data).is_err() {
                return false;
            }
            let (mut k, mut ok) = (0, true);
            let read = bus.sync_read_cb(ids, PresentState::ADDRESS, 12, |response| {
                let state = response
                    .ok()
                    .and_then(|response| PresentState::from_le_bytes(response.data).ok());
                match (state, positions.get_mut(k)) {
                    (Some(state), Some(slot)) => *slot = state.position,
                    _ => ok = false,
                }
                k += 1;
            });
            black_box(&positions);
            ok && read.is_ok()
        })
    });
    tally.report(group, name);
    if tally.cycles > 0 {
        assert_eq!(positions[servos - 1], 1000 * servos as i32);
    }
}

/// A running `bench_cycle.py`: write an iteration count, read the nanoseconds it took, the
/// failures and the CPU nanoseconds of its thread.
struct PythonWorker {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl PythonWorker {
    fn start(path: &Path, servos: usize) -> Option<Self> {
        let python = python();
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/bench_cycle.py");
        let mut child = Command::new(&python)
            .arg(script)
            .arg(path)
            .arg(servos.to_string())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .ok()?;
        let stdin = child.stdin.take()?;
        let mut stdout = BufReader::new(child.stdout.take()?);
        let mut line = String::new();
        if stdout.read_line(&mut line).ok()? == 0 || line.trim() != "ready" {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        Some(Self {
            child,
            stdin,
            stdout,
        })
    }

    /// Runs `iters` cycles; returns the time they took, adding their CPU time, count and
    /// failures to `tally`.
    fn run(&mut self, iters: u64, tally: &mut Tally) -> Duration {
        writeln!(self.stdin, "{iters}").expect("worker stdin");
        self.stdin.flush().expect("worker stdin");
        let mut line = String::new();
        self.stdout.read_line(&mut line).expect("worker stdout");
        let fields: Vec<u64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .unwrap_or_default();
        let [nanos, failures, cpu_nanos] = fields[..] else {
            panic!("unexpected worker output {line:?}");
        };
        tally.cycles += iters;
        tally.failures += failures;
        tally.cpu = tally.cpu.map(|sum| sum + Duration::from_nanos(cpu_nanos));
        Duration::from_nanos(nanos)
    }
}

impl Drop for PythonWorker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn bench_python(c: &mut Group<'_>, group: &str, path: &Path, servos: usize) {
    let name = "python-dynamixel-sdk (fast sync read)";
    let Some(mut worker) = PythonWorker::start(path, servos) else {
        eprintln!(
            "SKIPPED python-dynamixel-sdk: {} cannot run tests/python/bench_cycle.py (is \
             dynamixel_sdk installed? run crates/drivers/tests/python/run.sh)",
            python().display()
        );
        return;
    };
    let mut tally = Tally::default();
    c.bench_function(name, |b| {
        b.iter_custom(|iters| worker.run(iters, &mut tally))
    });
    tally.report(group, name);
}

/// A thread on a fresh pseudo-terminal that answers every `request` bytes with `reply` bytes
/// of nothing in particular; returns the terminal's path. It lives until the process ends.
fn serve_floor(request: usize, reply: usize) -> PathBuf {
    use std::io::Read;
    let pty = nix::pty::openpty(None, None).expect("pseudo-terminal");
    let mut termios = nix::sys::termios::tcgetattr(&pty.slave).expect("terminal settings");
    nix::sys::termios::cfmakeraw(&mut termios);
    nix::sys::termios::tcsetattr(&pty.slave, nix::sys::termios::SetArg::TCSANOW, &termios)
        .expect("raw mode");
    let path = nix::unistd::ttyname(&pty.slave).expect("terminal name");
    let mut master = std::fs::File::from(pty.master);
    std::thread::spawn(move || {
        let _slave = pty.slave; // keeps the terminal open between clients
        let (mut buf, answer) = ([0u8; 1024], vec![0u8; reply]);
        let mut pending = 0;
        while let Ok(n) = master.read(&mut buf) {
            pending += n;
            while pending >= request {
                pending -= request;
                if master.write_all(&answer).is_err() {
                    return;
                }
            }
        }
    });
    path
}

/// The pseudo-terminal round trip of a cycle's bytes, with no protocol work on either side.
fn bench_floor(c: &mut Group<'_>, group: &str, servos: usize) {
    let name = "pty floor (no protocol work)";
    let link = LinkTiming {
        baud: BAUD,
        latency_timer: Duration::ZERO,
        return_delay: Duration::ZERO,
    };
    let bytes = pwm_cycle(servos as u8, &link).expect("cycle bytes");
    let path = serve_floor(bytes.bytes_out, bytes.bytes_back);
    let mut port = SerialTransport::open(&path.to_string_lossy(), BAUD).expect("open");
    let (request, mut reply) = (vec![0u8; bytes.bytes_out], vec![0u8; bytes.bytes_back]);
    let mut tally = Tally::default();
    c.bench_function(name, |b| {
        timed_cycles(b, &mut tally, |_| {
            let ok = floor_round_trip(&mut port, &request, &mut reply);
            if !ok {
                // A late reply must not be read as the next cycle's.
                let _ = port.discard_input();
            }
            black_box(&reply);
            ok
        })
    });
    tally.report(group, name);
}

/// One request out and its whole reply back, within 100 ms.
fn floor_round_trip(port: &mut SerialTransport, request: &[u8], reply: &mut [u8]) -> bool {
    let deadline = Instant::now() + Duration::from_millis(100);
    if port.write_all(request).is_err() {
        return false;
    }
    let mut got = 0;
    while got < reply.len() {
        match port.read_until(&mut reply[got..], deadline) {
            Ok(0) | Err(_) => return false,
            Ok(n) => got += n,
        }
    }
    true
}

/// Every row for 2 and 6 servos, in groups named `dynamixel_cycle/{servos} servos{suffix}`.
fn all_rows(c: &mut Criterion, path: &Path, suffix: &str) {
    for servos in [2, 6] {
        let name = format!("dynamixel_cycle/{servos} servos{suffix}");
        let mut group = c.benchmark_group(&name);
        bench_floor(&mut group, &name, servos);
        for mode in [StateRead::Fast, StateRead::Sync] {
            bench_upright(&mut group, &name, upright_master(path), "", servos, mode);
        }
        bench_dynamixel2(&mut group, &name, path, servos);
        bench_python(&mut group, &name, path, servos);
        group.finish();
    }
}

fn cycle(c: &mut Criterion) {
    for servos in [2, 6] {
        let name = format!("dynamixel_cycle/{servos} servos");
        let mut group = c.benchmark_group(&name);
        for mode in [StateRead::Fast, StateRead::Sync] {
            bench_upright(
                &mut group,
                &name,
                in_memory_master(),
                " in memory",
                servos,
                mode,
            );
        }
        group.finish();
    }
    let server = serve();
    let path = server.path().to_owned();
    all_rows(c, &path, "");
    match CpuWakeLatency::hold(Duration::ZERO) {
        Ok(_awake) => all_rows(c, &path, ", idle CPUs poll"),
        Err(error) => eprintln!("SKIPPED the rows with idle CPUs held awake: {error}"),
    }
    let stats = server.stop().expect("server").stats();
    eprintln!("emulator: {stats}");
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    targets = cycle
}
criterion_main!(benches);
