//! The two-node split over iceoryx2, with the nodes on two threads: same trajectory as in
//! process (however slow the controller), the command watchdog, foreign controllers ignored, a
//! second node on a session refused, a vanished peer noticed, owner-only shared memory.

mod common_cart;

use common_cart::lockstep::{inproc_trajectory, node_options};
use common_cart::{cart_controller, cart_limits, Cart};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use upright::transport::{run_controller_node, run_hardware_node, HardwareNodeOptions};
use upright_core::{Safety, TripReason};

fn session(name: &str) -> String {
    format!("test-{}-{name}", std::process::id())
}

fn hw_options(cycles: u64) -> HardwareNodeOptions {
    node_options(cycles, Duration::from_secs(10))
}

#[test]
fn shm_lockstep_matches_inproc_trajectory() {
    let inproc = inproc_trajectory(300);

    // Split over shared memory.
    let name = session("same");
    let stop = Arc::new(AtomicBool::new(false));
    let (n2, s2) = (name.clone(), stop.clone());
    let controller = std::thread::spawn(move || {
        let mut ctl = cart_controller();
        run_controller_node::<_, 1, 1>(&mut ctl, &n2, 42, Duration::from_secs(5), &s2)
    });
    let mut cart = Cart::new(1.0);
    let mut safety = Safety::new(cart_limits()).unwrap();
    let out =
        run_hardware_node(&mut cart, &mut safety, &name, &hw_options(300), &stop, None).unwrap();
    let ctl_out = controller.join().unwrap().unwrap();
    assert_eq!(out.cycles, 300);
    assert_eq!(ctl_out.cycles, 300);
    assert_eq!(out.controller_id, 42);
    assert_eq!(out.watchdog_trip_cycle, None);
    assert_eq!(cart.trajectory.len(), inproc.len());
    let worst = cart
        .trajectory
        .iter()
        .zip(&inproc)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert_eq!(worst, 0.0, "shm and inproc trajectories differ by {worst}");
}

#[test]
fn watchdog_trips_within_three_cycles_of_the_last_command() {
    let name = session("watchdog");
    let stop = Arc::new(AtomicBool::new(false));
    let ctl_stop = Arc::new(AtomicBool::new(false));
    let (n2, s2) = (name.clone(), ctl_stop.clone());
    let controller = std::thread::spawn(move || {
        let mut ctl = cart_controller();
        run_controller_node::<_, 1, 1>(&mut ctl, &n2, 7, Duration::from_secs(5), &s2)
    });
    let mut cart = Cart::new(0.2);
    cart.on_write = Some(Box::new(move |writes: usize| {
        if writes == 50 {
            ctl_stop.store(true, Ordering::Relaxed); // the controller goes silent after ~50 cycles
        }
    }));
    let mut safety = Safety::new(cart_limits()).unwrap();
    let out =
        run_hardware_node(&mut cart, &mut safety, &name, &hw_options(120), &stop, None).unwrap();
    controller.join().unwrap().unwrap();
    let last = out.last_command_cycle.expect("commands arrived");
    let trip = out.watchdog_trip_cycle.expect("watchdog must trip");
    assert!(
        trip > last && trip - last <= 3,
        "last command at {last}, trip at {trip}"
    );
    assert!(matches!(
        safety.tripped(),
        Some(TripReason::CommandTimeout { .. })
    ));
    // After the trip every write is the disabled safe command.
    assert!(cart.writes[(trip as usize + 1)..].iter().all(|w| !w.enable));
}

#[test]
fn commands_from_a_foreign_controller_are_ignored() {
    let name = session("foreign");
    let stop = Arc::new(AtomicBool::new(false));
    let (n2, s2) = (name.clone(), stop.clone());
    let controller = std::thread::spawn(move || {
        let mut ctl = cart_controller();
        run_controller_node::<_, 1, 1>(&mut ctl, &n2, 1, Duration::from_secs(5), &s2)
    });
    // An impostor answering every state it sees with a full-scale command of that cycle. It
    // never says hello, so only its commands can be refused. The hardware node's first write
    // waits until the impostor listens, and its second until a forged command is out, so the
    // two overlap on any machine, however loaded: no sleep decides it.
    let listening = Arc::new(AtomicBool::new(false));
    let forged = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let (n3, s3, l3, f3) = (
        name.clone(),
        stop.clone(),
        listening.clone(),
        forged.clone(),
    );
    let impostor = std::thread::spawn(move || {
        let s = upright::transport::services::Session::open(&n3).unwrap();
        let states = s.state.subscriber_builder().create().unwrap();
        let publisher = s.command.publisher_builder().create().unwrap();
        l3.store(true, Ordering::Release);
        while !s3.load(Ordering::Relaxed) {
            let Some(state) = states.receive().unwrap() else {
                std::thread::yield_now();
                continue;
            };
            let mut msg = upright::transport::CommandMsg {
                controller_id: 666,
                seq: state.seq,
                values: [0.0; 8],
                estimate: [0.0; 16],
                enable: 1,
                rejected: 0,
                readmitted: 0,
                publisher: [0; 2],
                ..Default::default()
            };
            msg.values[0] = 50.0;
            if publisher.send_copy(msg).is_ok() {
                f3.fetch_add(1, Ordering::Release);
            }
        }
    });
    let mut cart = Cart::new(0.5);
    let forged_seen = forged.clone();
    cart.on_write = Some(Box::new(move |writes: usize| {
        while writes == 1 && !listening.load(Ordering::Acquire) {
            std::thread::sleep(Duration::from_millis(1));
        }
        while writes == 2 && forged_seen.load(Ordering::Acquire) == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }));
    let mut safety = Safety::new(cart_limits()).unwrap();
    let out =
        run_hardware_node(&mut cart, &mut safety, &name, &hw_options(200), &stop, None).unwrap();
    stop.store(true, Ordering::Relaxed);
    controller.join().unwrap().unwrap();
    impostor.join().unwrap();
    assert!(
        forged.load(Ordering::Acquire) > 0,
        "the impostor saw no state"
    );
    assert_eq!(
        out.controller_id, 1,
        "the first hello is the accepted controller"
    );
    assert!(
        out.ignored_commands > 0,
        "the impostor's commands were not seen"
    );
    assert!(
        cart.writes.iter().all(|w| w.values[0] < 50.0),
        "an impostor command reached the actuator"
    );
    assert!(
        cart.x[0].abs() < 0.5,
        "the real controller kept regulating: x = {}",
        cart.x[0]
    );
}

#[test]
fn shared_memory_is_owner_only() {
    let name = session("perm");
    let s = upright::transport::services::Session::open(&name).unwrap();
    let _publisher = s.state.publisher_builder().create().unwrap();
    let _subscriber = s.state.subscriber_builder().create().unwrap();
    let mut checked = 0;
    for entry in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let meta = entry.metadata().unwrap();
        let file = entry.file_name().to_string_lossy().into_owned();
        // iceoryx2's 16-byte global node-id counter is shared by every user by design; it holds
        // no data. Every segment of a session (data, management) must be the owner's alone.
        if file.contains("iox2") && !file.ends_with("global_mgmt") && meta.is_file() {
            use std::os::unix::fs::PermissionsExt;
            let mode = meta.permissions().mode() & 0o777;
            assert_eq!(mode & 0o077, 0, "{:?} has mode {mode:o}", entry.path());
            checked += 1;
        }
    }
    assert!(checked > 0, "no iceoryx2 segments found in /dev/shm");
}

/// A controller whose first cycle is slow (first-touch page faults, a cold cache).
struct SlowStart<C> {
    inner: C,
    first: bool,
}

impl<C: upright::runner::LoopController<1, 1>> upright::runner::LoopController<1, 1>
    for SlowStart<C>
{
    fn cycle(
        &mut self,
        sensors: &upright_core::SensorFrame<1>,
    ) -> Result<upright::runner::CycleOutput<1>, String> {
        if std::mem::take(&mut self.first) {
            std::thread::sleep(Duration::from_millis(100));
        }
        self.inner.cycle(sensors)
    }
}

#[test]
fn a_controller_slow_to_its_first_command_is_not_taken_for_dead() {
    let name = session("slowstart");
    let stop = Arc::new(AtomicBool::new(false));
    let (n2, s2) = (name.clone(), stop.clone());
    let controller = std::thread::spawn(move || {
        let mut ctl = SlowStart {
            inner: cart_controller(),
            first: true,
        };
        run_controller_node::<_, 1, 1>(&mut ctl, &n2, 9, Duration::from_secs(5), &s2)
    });
    let mut cart = Cart::new(0.5);
    let mut safety = Safety::new(cart_limits()).unwrap();
    let out =
        run_hardware_node(&mut cart, &mut safety, &name, &hw_options(100), &stop, None).unwrap();
    controller.join().unwrap().unwrap();
    // Lockstep waited for the slow first answer: nothing was late, nothing was missed.
    assert_eq!(out.ignored_commands, 0, "a lockstep command came late");
    assert_eq!(
        out.watchdog_trip_cycle, None,
        "tripped before the first command"
    );
    assert_eq!(out.last_command_cycle, Some(99));
    assert!(safety.tripped().is_none());
}

/// A controller that is descheduled for longer than the old per-command wall-clock timeout
/// (200 ms) on every tenth cycle, as on a loaded machine.
struct Descheduled<C> {
    inner: C,
    cycles: u64,
}

impl<C: upright::runner::LoopController<1, 1>> upright::runner::LoopController<1, 1>
    for Descheduled<C>
{
    fn cycle(
        &mut self,
        sensors: &upright_core::SensorFrame<1>,
    ) -> Result<upright::runner::CycleOutput<1>, String> {
        self.cycles += 1;
        if self.cycles % 10 == 5 {
            std::thread::sleep(Duration::from_millis(300));
        }
        self.inner.cycle(sensors)
    }
}

#[test]
fn lockstep_waits_for_a_slow_controller_and_keeps_the_inproc_trajectory() {
    let inproc = inproc_trajectory(40);

    let name = session("slow");
    let stop = Arc::new(AtomicBool::new(false));
    let (n2, s2) = (name.clone(), stop.clone());
    let controller = std::thread::spawn(move || {
        let mut ctl = Descheduled {
            inner: cart_controller(),
            cycles: 0,
        };
        run_controller_node::<_, 1, 1>(&mut ctl, &n2, 5, Duration::from_secs(30), &s2)
    });
    let mut cart = Cart::new(1.0);
    let mut safety = Safety::new(cart_limits()).unwrap();
    let out =
        run_hardware_node(&mut cart, &mut safety, &name, &hw_options(40), &stop, None).unwrap();
    controller.join().unwrap().unwrap();
    assert_eq!(out.watchdog_trip_cycle, None);
    assert_eq!(out.ignored_commands, 0);
    assert_eq!(
        cart.trajectory, inproc,
        "a slow controller changed the lockstep trajectory"
    );
}

/// Waits (bounded) until `check` holds, polling.
fn eventually(what: &str, mut check: impl FnMut() -> bool) {
    for _ in 0..6000 {
        if check() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("{what} did not happen within 60 s");
}

#[test]
fn a_second_hardware_node_on_a_session_is_refused() {
    let name = session("twohw");
    let stop = Arc::new(AtomicBool::new(false));
    let (n1, s1) = (name.clone(), stop.clone());
    let first = std::thread::spawn(move || {
        let mut cart = Cart::new(0.5);
        let mut safety = Safety::new(cart_limits()).unwrap();
        run_hardware_node(&mut cart, &mut safety, &n1, &hw_options(10), &s1, None)
            .map(|o| o.stopped)
    });
    let probe = upright::transport::services::Session::open(&name).unwrap();
    eventually("the first hardware node's start", || {
        probe.state_publishers() == 1
    });
    let mut cart = Cart::new(0.5);
    let mut safety = Safety::new(cart_limits()).unwrap();
    let second = run_hardware_node(&mut cart, &mut safety, &name, &hw_options(10), &stop, None);
    let message = second
        .expect_err("a second hardware node was accepted")
        .to_string();
    assert!(message.contains("already has a hardware node"), "{message}");
    assert!(
        cart.writes.is_empty(),
        "the refused node drove its hardware"
    );
    stop.store(true, Ordering::Relaxed);
    assert!(
        first.join().unwrap().unwrap(),
        "the first node ends on stop"
    );
}

#[test]
fn a_second_controller_on_a_session_is_refused() {
    let name = session("twoctl");
    let stop = Arc::new(AtomicBool::new(false));
    let (n1, s1) = (name.clone(), stop.clone());
    let first = std::thread::spawn(move || {
        let mut ctl = cart_controller();
        run_controller_node::<_, 1, 1>(&mut ctl, &n1, 1, Duration::from_secs(30), &s1)
    });
    let (n0, s0) = (name.clone(), stop.clone());
    let hardware = std::thread::spawn(move || {
        let mut cart = Cart::new(0.1);
        let mut safety = Safety::new(cart_limits()).unwrap();
        run_hardware_node(
            &mut cart,
            &mut safety,
            &n0,
            &hw_options(u64::MAX),
            &s0,
            None,
        )
    });
    // Once the hardware node serves controller 1, a second controller joins.
    let probe = upright::transport::services::Session::open(&name).unwrap();
    let states = probe.state.subscriber_builder().create().unwrap();
    eventually("a state for controller 1", || {
        std::iter::from_fn(|| states.receive().ok().flatten()).any(|s| s.controller_id == 1)
    });
    let mut ctl = cart_controller();
    let never = AtomicBool::new(false);
    let second =
        run_controller_node::<_, 1, 1>(&mut ctl, &name, 2, Duration::from_secs(30), &never);
    let message = second.expect_err("a second controller ran").to_string();
    assert!(
        message.contains("already has a controller (identity 1)"),
        "{message}"
    );
    stop.store(true, Ordering::Relaxed);
    let out = hardware.join().unwrap().unwrap();
    if let Err(e) = first.join().unwrap() {
        panic!("controller 1: {e}");
    }
    assert_eq!(out.controller_id, 1);
    assert_eq!(
        out.watchdog_trip_cycle, None,
        "controller 1 kept commanding"
    );
}

#[test]
fn a_controller_notices_at_once_that_its_hardware_node_is_gone() {
    let name = session("hwgone");
    let hw_stop = Arc::new(AtomicBool::new(false));
    let never = Arc::new(AtomicBool::new(false));
    let (n1, s1) = (name.clone(), never.clone());
    // A silence timeout no test waits out: only the hardware node's absence can end the run.
    let controller = std::thread::spawn(move || {
        let mut ctl = cart_controller();
        run_controller_node::<_, 1, 1>(&mut ctl, &n1, 3, Duration::from_secs(3600), &s1)
    });
    let mut cart = Cart::new(0.1);
    let stopper = hw_stop.clone();
    cart.on_write = Some(Box::new(move |writes: usize| {
        if writes == 20 {
            stopper.store(true, Ordering::Relaxed); // stops without a `done` state
        }
    }));
    let mut safety = Safety::new(cart_limits()).unwrap();
    let out = run_hardware_node(
        &mut cart,
        &mut safety,
        &name,
        &hw_options(u64::MAX),
        &hw_stop,
        None,
    )
    .unwrap();
    assert!(out.stopped);
    let lost = controller
        .join()
        .unwrap()
        .expect_err("the controller must notice");
    assert!(
        matches!(
            lost,
            upright::transport::ControllerNodeError::HardwareLost { waited, .. } if waited.is_zero()
        ),
        "{lost}"
    );
}
