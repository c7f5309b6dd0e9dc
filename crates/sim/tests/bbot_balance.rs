//! Bbot balances under an LQR designed on the sim's own linearization, at 80 Hz and at 1 kHz,
//! and recovers from a push. The controller only uses the sensor frame and its own commands.
//! Bbot is its files (robots/bbot.toml and bbot.urdf) in the generic simulation.

mod support;

use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_sim::motor_xm430::PWM_FULL_SCALE;
use upright_sim::{RobotSim, Xm430Params};

/// Horizontal impulse on the body at t = 2 s (N·s): 0.15 m/s on a 1.3 kg robot.
const PUSH: f64 = 0.2;
const PUSH_AT: f64 = 2.0;
const DURATION: f64 = 6.0;
/// Largest |pitch| allowed after the push (rad).
const MAX_PITCH: f64 = 0.12;

struct Outcome {
    max_pitch_after_push: f64,
    /// RMS of the pitch from the push to the end (rad).
    pitch_rms_after_push: f64,
    final_pitch: f64,
    final_wheel_rate: f64,
    spectral_radius: f64,
}

/// Wheel angle from integrated wheel speeds, voltage from the servo model and the commands sent.
struct Observer {
    wheel_angle: f64,
    voltage: f64,
    pole: f64,
    gain: f64,
    dt: f64,
}

impl Observer {
    fn state(&mut self, frame: &SensorFrame<5>) -> [f64; 5] {
        let wheel_rate = 0.5 * (frame.values[3] + frame.values[4]);
        self.wheel_angle += wheel_rate * self.dt;
        [
            self.wheel_angle,
            frame.values[0],
            wheel_rate,
            frame.values[1],
            self.voltage,
        ]
    }

    fn sent(&mut self, pwm: f64) {
        self.voltage = self.pole * self.voltage + (1.0 - self.pole) * self.gain * pwm;
    }
}

fn run(hz: f64) -> Outcome {
    let mut config = support::robot("bbot.toml");
    config.set_rate_hz(hz);
    config.sim.initial_pitch = 0.05;
    config.sim.push_at_s = Some(PUSH_AT);
    config.sim.push_impulse = Some(PUSH);
    let mut bot = RobotSim::new(&config).expect("Bbot's files build");
    // The sampled model at the loop rate: the continuous one (the mechanics with the servos'
    // back-EMF and voltage lag) held over the period.
    let model = bot.linearize();
    let q = support::diag(&[1.0, 100.0, 0.1, 1.0, 0.0]);
    let r = support::diag(&[1e-4]);
    let (k, rho) = support::dlqr_discrete(&model, &q, &r);
    let params = Xm430Params::default();
    let dt = 1.0 / hz;
    let mut obs = Observer {
        wheel_angle: 0.0,
        voltage: 0.0,
        pole: (-dt / params.time_constant).exp(),
        gain: params.bus_voltage / PWM_FULL_SCALE,
        dt,
    };
    let mut frame = SensorFrame::default();
    let mut max_after = 0.0f64;
    let (mut sum_sq, mut count) = (0.0, 0usize);
    let steps = (DURATION * hz) as usize;
    for _ in 0..steps {
        Hardware::<5, 2>::read(&mut bot, &mut frame).expect("sim read");
        let x = obs.state(&frame);
        let pwm = support::feedback(&k, &x)[0].clamp(-PWM_FULL_SCALE, PWM_FULL_SCALE);
        obs.sent(pwm);
        // The push of `[sim]` acts over the period that starts at PUSH_AT.
        let command = CommandFrame {
            values: [pwm, pwm],
            enable: true,
        };
        Hardware::<5, 2>::write(&mut bot, &command).expect("stays finite");
        if bot.time() > PUSH_AT {
            max_after = max_after.max(frame.values[0].abs());
            sum_sq += frame.values[0] * frame.values[0];
            count += 1;
        }
    }
    // [wheel angle, pitch, wheel rate, pitch rate, voltage]
    let s = bot.plant().state();
    Outcome {
        max_pitch_after_push: max_after,
        pitch_rms_after_push: (sum_sq / count.max(1) as f64).sqrt(),
        final_pitch: s[1],
        final_wheel_rate: s[2],
        spectral_radius: rho,
    }
}

fn check(hz: f64) -> f64 {
    let o = run(hz);
    println!(
        "{hz} Hz: closed-loop spectral radius {:.4}, push {PUSH} N·s -> max |pitch| {:.4} rad, pitch RMS after the push {:.4} rad, final pitch {:.2e} rad, wheel rate {:.2e} rad/s",
        o.spectral_radius, o.max_pitch_after_push, o.pitch_rms_after_push, o.final_pitch, o.final_wheel_rate
    );
    assert!(o.spectral_radius < 1.0);
    assert!(
        o.max_pitch_after_push < MAX_PITCH,
        "pitch reached {}",
        o.max_pitch_after_push
    );
    assert!(
        o.final_pitch.abs() < 0.01,
        "did not settle: {}",
        o.final_pitch
    );
    assert!(
        o.final_wheel_rate.abs() < 0.2,
        "still rolling: {}",
        o.final_wheel_rate
    );
    o.pitch_rms_after_push
}

/// The loop-rate effect Bbot's team lived with: the same robot, the same push, an LQR designed
/// with the same weights at each rate; the pitch RMS after the push grows as the loop slows
/// (`cargo test -p upright-sim --test bbot_balance -- --nocapture` prints the three figures).
#[test]
fn balances_at_80_200_and_1000_hz_and_pitch_rms_grows_as_the_loop_slows() {
    let rms: Vec<f64> = [80.0, 200.0, 1000.0].into_iter().map(check).collect();
    println!(
        "pitch RMS after a {PUSH} N·s push: 80 Hz {:.4} rad, 200 Hz {:.4} rad, 1 kHz {:.4} rad",
        rms[0], rms[1], rms[2]
    );
    assert!(
        rms[0] > rms[1] && rms[1] > rms[2],
        "pitch RMS at 80 / 200 / 1000 Hz: {rms:?}"
    );
}
