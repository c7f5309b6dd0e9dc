//! The whole analysis `upright sysid` runs on a CSV, timed end to end: read the file, identify
//! (fit, every candidate search, the final tests), render the JSON, the text and the HTML.
//!
//! `cargo run --release -p upright-sysid --example full_analysis -- FILE.csv [DT|-] [MODEL]
//! [INPUT OUTPUT]` (DT when the file has no `t` column; columns `u` and `y` by default).
//! Prints the time of each stage.

use std::time::Instant;
use upright_sysid::{identify, Dataset, IdentifyOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: full_analysis FILE.csv [DT|-] [MODEL] [INPUT OUTPUT]")?;
    let dt: Option<f64> = args
        .next()
        .filter(|s| s != "-")
        .map(|s| s.parse())
        .transpose()?;
    let model = args.next().unwrap_or_else(|| "arx:na=1,nb=1,nk=1".into());
    let input = args.next().unwrap_or_else(|| "u".into());
    let output = args.next().unwrap_or_else(|| "y".into());
    let start = Instant::now();
    let text = std::fs::read_to_string(&path)?;
    let data = Dataset::from_csv_str(&text, dt)?;
    let read = start.elapsed();
    let options = IdentifyOptions {
        model: model.parse()?,
        input,
        output,
        ..IdentifyOptions::default()
    };
    let report = identify(&data, &options)?;
    let identified = start.elapsed();
    let rendered = report.to_json().len() + report.to_text().len() + report.to_html().len();
    let total = start.elapsed();
    println!(
        "{} samples: read {:.3} s, identify {:.3} s, report {:.3} s ({rendered} bytes), total {:.3} s",
        data.len(),
        read.as_secs_f64(),
        (identified - read).as_secs_f64(),
        (total - identified).as_secs_f64(),
        total.as_secs_f64()
    );
    print!("{}", report.to_text());
    Ok(())
}
