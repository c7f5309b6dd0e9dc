//! Same configuration and seed give bit-identical sensor traces; another seed does not. Each
//! robot is its files (robots/*.toml) in the generic simulation, the effects asked of it in the
//! file's `[sim]` and sensors.

mod support;

use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_robot::{RobotConfig, VelocitySpikes};
use upright_sim::motor_odrive::ODRIVE_DEADBAND_A;
use upright_sim::RobotSim;

fn noisy_bbot(seed: u64) -> RobotConfig {
    let mut config = support::robot("bbot.toml");
    config.sim.seed = seed;
    config.sim.initial_pitch = 0.02;
    config.set_rate_hz(80.0);
    config.sim.sensor_noise = true;
    config.sim.velocity_spikes = Some(VelocitySpikes {
        probability: 0.05,
        magnitude: 0.5,
    });
    for s in &mut config.sensors {
        s.latency_s = Some(0.0125);
        s.loss = Some(0.02);
    }
    config
}

/// The report's conditions: MoCap 50 ms late with 1.5 % of packets lost (declared), spiky
/// encoder velocities and the 0.0241 A current deadband (undeclared).
fn report_conditions(seed: u64) -> RobotConfig {
    let mut config = support::robot("doggo.toml");
    config.sim.seed = seed;
    let phi = &mut config.sensors[0];
    assert_eq!(phi.name, "phi");
    phi.latency_s = Some(0.05);
    phi.loss = Some(0.015);
    config.sim.velocity_spikes = Some(VelocitySpikes {
        probability: 0.01,
        magnitude: 5.0,
    });
    config.sim.undeclared_deadband = Some(ODRIVE_DEADBAND_A);
    config
}

/// Sensor values (as bits) and freshness of a run driven by a fixed command pattern.
fn trace<H: Hardware<5, 2>>(hw: &mut H, steps: usize) -> Vec<(u64, bool)> {
    let mut frame = SensorFrame::default();
    let mut out = Vec::new();
    for k in 0..steps {
        let u = 200.0 * ((k as f64) * 0.3).sin();
        hw.write(&CommandFrame {
            values: [u, -u * 1e-3],
            enable: true,
        })
        .expect("stays finite");
        hw.read(&mut frame).expect("sim read");
        out.extend(
            frame
                .values
                .iter()
                .zip(frame.fresh)
                .map(|(v, f)| (v.to_bits(), f)),
        );
    }
    out
}

#[test]
fn bbot_traces_repeat_bit_for_bit() {
    let build = |seed| RobotSim::new(&noisy_bbot(seed)).expect("builds");
    let a = trace(&mut build(42), 40);
    let b = trace(&mut build(42), 40);
    let c = trace(&mut build(43), 40);
    assert_eq!(a, b);
    assert_ne!(a, c, "the seed must matter");
}

#[test]
fn doggo_traces_repeat_bit_for_bit() {
    let run = |seed| {
        let mut d = RobotSim::new(&report_conditions(seed)).expect("builds");
        // Small currents so the unbalanced robot stays near upright over the trace.
        let mut frame = SensorFrame::default();
        let mut out = Vec::new();
        for k in 0..60 {
            let u = 0.05 * ((k as f64) * 0.2).sin();
            let command = CommandFrame {
                values: [u, -u],
                enable: true,
            };
            Hardware::<5, 2>::write(&mut d, &command).expect("stays finite");
            Hardware::<5, 2>::read(&mut d, &mut frame).expect("sim read");
            out.extend(
                frame
                    .values
                    .iter()
                    .zip(frame.fresh)
                    .map(|(v, f)| (v.to_bits(), f)),
            );
        }
        (out, d.records().to_vec())
    };
    let (a, ra) = run(7);
    let (b, rb) = run(7);
    let (c, _) = run(8);
    assert_eq!(a, b);
    assert_eq!(ra, rb);
    assert_ne!(a, c, "the seed must matter");
    // The report's conditions: MoCap latency/loss declared; deadband and spikes undeclared.
    assert!(ra
        .iter()
        .any(|r| r.kind == "latency_and_loss" && r.declared));
    assert!(ra.iter().any(|r| r.kind == "deadband" && !r.declared));
    assert!(ra.iter().any(|r| r.kind == "outliers" && !r.declared));
}
