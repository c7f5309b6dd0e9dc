//! Prints the wire-time model's prediction of Bbot's control cycle (Sync Write of Goal PWM +
//! Fast Sync Read of the present state) for the two wheels and for all six servos, at 57,600,
//! 1,000,000 and 4,000,000 baud with the USB latency timer at 16 ms (the FTDI default) and 1 ms.
//!
//! `cargo run -p upright-drivers --example dynamixel_wire_time [-- RETURN_DELAY_US]`
//! (default 0 µs, what `Xm430Setup` writes; the factory default is 500 µs).

use std::process::ExitCode;
use std::time::Duration;
use upright_drivers::dynamixel::wire_time::pwm_cycle_table;

fn main() -> ExitCode {
    let arg = std::env::args().nth(1);
    let return_delay_us = match arg.as_deref().map(str::parse::<u64>) {
        None => 0,
        Some(Ok(us)) => us,
        Some(Err(e)) => {
            eprintln!("dynamixel_wire_time: return delay must be whole microseconds: {e}");
            return ExitCode::from(2);
        }
    };
    let rows = match pwm_cycle_table(Duration::from_micros(return_delay_us)) {
        Ok(rows) => rows,
        Err(e) => {
            eprintln!("dynamixel_wire_time: {e}");
            return ExitCode::from(1);
        }
    };
    println!("Bbot cycle, Return Delay Time {return_delay_us} µs");
    println!(
        "| servos | baud | latency timer | bytes out/back | wire | latency | cycle | max rate |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    for row in rows {
        let c = row.cycle;
        println!(
            "| {} | {} | {} ms | {}/{} | {:.3} ms | {:.1} ms | {:.3} ms | {:.0} Hz |",
            row.servos,
            row.link.baud,
            row.link.latency_timer.as_millis(),
            c.bytes_out,
            c.bytes_back,
            c.wire.as_secs_f64() * 1e3,
            c.latency.as_secs_f64() * 1e3,
            c.total.as_secs_f64() * 1e3,
            1.0 / c.total.as_secs_f64()
        );
    }
    ExitCode::SUCCESS
}
