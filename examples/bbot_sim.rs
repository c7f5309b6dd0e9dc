//! The simulated Bbot balancing: 10 s at 1 kHz in lockstep under the LQR designed on the sim's
//! own linearization, pushed at 3 s, every cycle logged under `runs/`, then the summary. The
//! same run as `cargo run --release` and `upright run --robot robots/bbot.toml`.
//!
//! Run: `cargo run --release --example bbot_sim`

use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use upright::demo::{run_demo, DEMO_TOML};

fn main() -> ExitCode {
    let stop = AtomicBool::new(false);
    match run_demo(
        DEMO_TOML,
        Path::new("robots/bbot.toml"),
        Path::new("runs"),
        &stop,
    ) {
        Ok(summary) => {
            println!("{summary}");
            if summary.recovered {
                ExitCode::SUCCESS
            } else {
                eprintln!("bbot_sim: the robot did not recover from the push");
                ExitCode::from(2)
            }
        }
        Err(e) => {
            eprintln!("bbot_sim: {e}");
            ExitCode::from(1)
        }
    }
}
