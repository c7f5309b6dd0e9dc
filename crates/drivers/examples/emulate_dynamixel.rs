//! Serves emulated XM430-W210 servos on a pseudo-terminal: the path is the first line of
//! stdout, and it serves until SIGINT or SIGTERM.
//!
//! `cargo run -p upright-drivers --example emulate_dynamixel -- --ids 1,2 [--link PATH]`

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use upright_drivers::dynamixel::pty_server::emulate;

const USAGE: &str = "usage: emulate_dynamixel --ids 1,2,... [--link PATH]";

fn main() -> ExitCode {
    let (ids, link) = match parse(std::env::args().skip(1)) {
        Ok(parsed) => parsed,
        Err(message) => {
            eprintln!("{message}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    if let Err(error) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("cannot install the signal handler: {error}");
        return ExitCode::FAILURE;
    }
    match emulate(&ids, link.as_deref(), &stop, &mut std::io::stdout()) {
        Ok(stats) => {
            eprintln!("emulate_dynamixel: {stats}");
            ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("emulate_dynamixel: {error}");
            ExitCode::FAILURE
        }
    }
}

/// `--ids 1,2,...` (required) and `--link PATH`.
fn parse(mut args: impl Iterator<Item = String>) -> Result<(Vec<u8>, Option<PathBuf>), String> {
    let (mut ids, mut link) = (None, None);
    while let Some(arg) = args.next() {
        let mut value = || args.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--ids" => {
                let list = value()?;
                let parsed: Result<Vec<u8>, _> =
                    list.split(',').map(|id| id.trim().parse::<u8>()).collect();
                ids = Some(parsed.map_err(|error| format!("--ids {list}: {error}"))?);
            }
            "--link" => link = Some(PathBuf::from(value()?)),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let ids = ids.ok_or("--ids is required")?;
    if let Some(&bad) = ids.iter().find(|&&id| id > 252) {
        return Err(format!("ID {bad} is not a unicast ID (0..=252)"));
    }
    Ok((ids, link))
}
