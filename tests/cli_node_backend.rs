//! `upright node hardware` owns the simulation of a robot's files: asked for real hardware
//! (`--backend dynamixel` or `odrive`) it refuses, naming the file and what to run instead,
//! rather than quietly simulating the robot.

mod common_cli;

use common_cli::{run, text};

#[test]
fn the_hardware_node_refuses_a_hardware_backend_rather_than_simulate_it() {
    for (robot, backend) in [
        ("robots/doggo.toml", "odrive"),
        ("robots/cartpole.toml", "dynamixel"),
    ] {
        let out = run(&[
            "node",
            "hardware",
            "--robot",
            robot,
            "--backend",
            backend,
            "--session",
            &format!("refuse-{backend}-{}", std::process::id()),
        ]);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{robot} {backend}: {stderr}");
        assert!(
            stderr.contains(robot)
                && stderr.contains(&format!("not --backend {backend}"))
                && stderr.contains(&format!("upright run --backend {backend}")),
            "{stderr}"
        );
    }
}
