#![cfg(feature = "dynamixel")]
#![cfg(unix)]
//! Proof by an independent client: the official ROBOTIS DynamixelSDK for Python drives the
//! emulated bus over a pseudo-terminal (ping, read, write, sync read/write, fast sync read,
//! bulk read, fast bulk read) and checks every value it gets (`tests/python/
//! test_dynamixel_sdk.py`); this test then checks on the bus what the SDK wrote.
//!
//! The interpreter is `$UPRIGHT_DXL_PYTHON`, else the venv `tests/python/run.sh` makes
//! (`$UPRIGHT_DXL_VENV`, default `/tmp/venv-dxl`), else `python3`. Without one that can
//! import `dynamixel_sdk`, the test prints why and passes without running, unless
//! `UPRIGHT_REQUIRE_PEERS` is set (as `scripts/test.sh` does), when it fails.

use std::path::Path;
use std::process::Command;

use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::{EmulatedBus, PresentState};
use upright_drivers::dynamixel::PtyServer;

mod dynamixel_python;
use dynamixel_python::python;

/// Whether `python` can import the SDK; prints why not.
fn sdk_available(python: &Path) -> bool {
    match Command::new(python)
        .args(["-c", "import dynamixel_sdk, serial"])
        .output()
    {
        Ok(output) if output.status.success() => true,
        Ok(output) => {
            eprintln!(
                "SKIPPED dynamixel_python_sdk: {} cannot import dynamixel_sdk ({}); run \
                 crates/drivers/tests/python/run.sh to install it",
                python.display(),
                String::from_utf8_lossy(&output.stderr).trim()
            );
            false
        }
        Err(error) => {
            eprintln!(
                "SKIPPED dynamixel_python_sdk: no Python interpreter at {} ({error}); run \
                 crates/drivers/tests/python/run.sh",
                python.display()
            );
            false
        }
    }
}

#[test]
fn the_official_python_sdk_drives_the_emulated_bus() {
    let python = python();
    if !sdk_available(&python) {
        // scripts/test.sh installs the SDK and sets this: there a skip would hide a failure.
        assert!(
            std::env::var_os("UPRIGHT_REQUIRE_PEERS").is_none(),
            "UPRIGHT_REQUIRE_PEERS is set but the DynamixelSDK is not importable"
        );
        return;
    }
    let mut bus = EmulatedBus::with_ids(&[1, 2]);
    for (id, velocity, position) in [(1, 25, 166), (2, -30, 2079)] {
        if let Some(servo) = bus.servo_mut(id) {
            servo.set_present(PresentState {
                pwm: 0,
                current: 0,
                velocity,
                position,
            });
        }
    }
    let running = PtyServer::open(bus, None).unwrap().spawn().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/test_dynamixel_sdk.py");
    let output = Command::new(&python)
        .arg(&script)
        .arg(running.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "the SDK script failed ({}):\n{stdout}\n{stderr}",
        output.status
    );
    let last = stdout.lines().last().unwrap_or_default();
    assert!(last.starts_with("ok: "), "{stdout}");
    let checks: usize = last
        .trim_start_matches("ok: ")
        .trim_end_matches(" checks")
        .parse()
        .unwrap();
    // Every check of the script ran (update when the script changes).
    assert_eq!(checks, 75, "{stdout}");

    let server = running.stop().unwrap();
    let bus = server.into_bus();
    let (one, two) = (bus.servo(1).unwrap(), bus.servo(2).unwrap());
    assert_eq!((one.goal_pwm(), two.goal_pwm()), (111, -222));
    assert!(one.torque_enabled() && two.torque_enabled());
    assert_eq!(one.value_at(address::OPERATING_MODE), Some(16));
    assert_eq!(two.value_at(address::OPERATING_MODE), Some(16));
    // Written unstuffed by the SDK (its stuffing bug), stored right.
    assert_eq!(one.value_at(20), Some(-131_073));
}
