//! `upright sysid`: fit the declared model to measured data (CSV or an upright MCAP log), trace
//! the residual to the effects the model lacks, print the error before and after, and write the
//! JSON report (the interface fixed in DESIGN.md) and the HTML report when asked.

mod interrupt;
mod load;
mod progress;

use clap::Args;
use interrupt::{run_until_stopped, Outcome};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use upright_sysid::{identify_cancellable, IdentifyOptions, ModelSpec, SysidError};

pub use load::{load_dataset, LoadError};

/// Exit status of a run that failed on its input, its data or its output files.
pub const EXIT_FAILURE: u8 = 1;
/// Exit status of a run stopped by SIGINT or SIGTERM (128 + SIGINT, as a shell reports).
pub const EXIT_INTERRUPTED: u8 = 130;

/// The arguments of `upright sysid`.
#[derive(Args, Debug, Clone)]
#[command(
    about = "Identify a model from measured data and trace what it lacks",
    long_about = "Fit the declared model to measured data, analyse the residual, trace it to the \
                  effect the model lacks (deadband, saturation, input delay, Coulomb friction, \
                  backlash, output offset, quantization, outliers), add that effect, and report \
                  the error before and after on held-out data (the last 30 % of the samples, or \
                  --validate DATA2).\n\nDATA is a CSV file with a header row (an optional `t` \
                  column in seconds; without one, --dt gives the time between rows) or an upright MCAP log, whose fields are named \
                  `channel.field` (e.g. `command.applied_left`, `sensors.pitch`).",
    after_help = "Examples:\n  upright sysid run.csv --input pwm --output velocity --json report.json\n  \
                  upright sysid runs/bbot.mcap --input command.applied_left --output sensors.wheel_velocity \
                  --model arx:na=1,nb=1,nk=1 --report report.html\n  upright sysid \
                  emps_estimation.csv --input qm --output vir --model idim:gain=35.15065188248547 \
                  --validate emps_validation_pulses.csv\n\nExit status: 0 identified; 1 bad input, \
                  data or output file; 2 bad command line; 130 stopped by a signal.\n\nAt most \
                  1,000,000 samples (rows, or points of the resampling grid)."
)]
pub struct SysidArgs {
    /// Measured data: a CSV file with a header row, or an upright MCAP log.
    #[arg(value_name = "DATA")]
    pub data: PathBuf,
    /// Input column (for `idim`: the position). CSV default `u`; for a log, `channel.field`.
    #[arg(long, value_name = "COL")]
    pub input: Option<String>,
    /// Output column (for `idim`: the effort). CSV default `y`; for a log, `channel.field`.
    #[arg(long, value_name = "COL")]
    pub output: Option<String>,
    /// Sample time in seconds: needed without a `t` column; with one, the resampling grid.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// The declared model: `arx:na=N,nb=M,nk=K` or `idim[:cutoff=HZ,order=N,decimate=R,gain=G]`.
    #[arg(long, value_name = "SPEC", default_value = "arx:na=1,nb=1,nk=1")]
    pub model: ModelSpec,
    /// Write the report as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the report as a self-contained HTML page to FILE.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Validate on this data set (same columns) instead of the last 30 % of DATA.
    #[arg(long, value_name = "DATA2")]
    pub validate: Option<PathBuf>,
}

/// Why `upright sysid` failed; every message names the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// A data file could not be read or lacks what was asked of it.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The identification itself failed (e.g. too few samples, an input that does not excite).
    #[error("{path}: identification failed: {source}")]
    Identify {
        /// The data file.
        path: PathBuf,
        /// What the identification said.
        source: SysidError,
    },
    /// A report file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Runs `upright sysid`: prints the before/after table to stdout, or the error to stderr and
/// returns [`EXIT_FAILURE`]; returns [`EXIT_INTERRUPTED`] at once when `stop` is raised (by the
/// SIGINT/SIGTERM handler), whatever the work is doing.
pub fn run(args: &SysidArgs, stop: &Arc<AtomicBool>) -> ExitCode {
    let (work_args, flag) = (args.clone(), stop.clone());
    let outcome = run_until_stopped(stop, move || {
        execute_cancellable(&work_args, &|| flag.load(Ordering::Relaxed))
    });
    match outcome {
        Outcome::Done(Ok(table)) => {
            print!("{table}");
            ExitCode::SUCCESS
        }
        Outcome::Stopped
        | Outcome::Done(Err(CommandError::Identify {
            source: SysidError::Cancelled,
            ..
        })) => {
            eprintln!("upright sysid: interrupted");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Outcome::Done(Err(e)) => {
            eprintln!("upright sysid: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
        Outcome::Panicked => {
            eprintln!("upright sysid: internal error (please report): the identification panicked");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

/// Does the work of [`run`] and returns the text it prints.
pub fn execute(args: &SysidArgs) -> Result<String, CommandError> {
    execute_cancellable(args, &|| false)
}

/// [`execute`] that asks `cancel` between the identification's model fits.
pub fn execute_cancellable(
    args: &SysidArgs,
    cancel: &dyn Fn() -> bool,
) -> Result<String, CommandError> {
    let (input, output) = column_names(args)?;
    let columns = [input.as_str(), output.as_str()];
    let data = load_dataset(&args.data, &columns, args.dt)?;
    let validation = args
        .validate
        .as_deref()
        .map(|path| load_dataset(path, &columns, args.dt))
        .transpose()?;
    let options = IdentifyOptions {
        input,
        output,
        model: args.model,
        validation,
        ..IdentifyOptions::default()
    };
    let mut bar = progress::Progress::start(data.len());
    let result = identify_cancellable(
        &data,
        &options,
        &mut |fraction, stage| bar.update(fraction, stage),
        cancel,
    );
    bar.finish();
    let report = result.map_err(|source| CommandError::Identify {
        path: args.data.clone(),
        source,
    })?;
    if let Some(path) = &args.json {
        write(path, &report.to_json())?;
    }
    if let Some(path) = &args.report {
        write(path, &report.to_html())?;
    }
    let validation = match &args.validate {
        Some(v) => format!(", validation data {}", v.display()),
        None => String::new(),
    };
    Ok(format!(
        "upright sysid: {}{validation}\n{}",
        args.data.display(),
        report.to_text()
    ))
}

/// The input and output column names: CSV defaults `u` and `y`; a log has no defaults.
fn column_names(args: &SysidArgs) -> Result<(String, String), CommandError> {
    match (&args.input, &args.output) {
        (Some(i), Some(o)) => Ok((i.clone(), o.clone())),
        (i, o) => {
            if load::is_mcap(&args.data)? {
                return Err(LoadError::LogNeedsColumns {
                    path: args.data.clone(),
                    channels: load::describe_channels(&args.data)?,
                }
                .into());
            }
            Ok((
                i.clone().unwrap_or_else(|| "u".into()),
                o.clone().unwrap_or_else(|| "y".into()),
            ))
        }
    }
}

fn write(path: &Path, text: &str) -> Result<(), CommandError> {
    std::fs::write(path, text).map_err(|source| CommandError::Write {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// The subcommand's arguments as the binary sees them.
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: SysidArgs,
    }

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("upright-sysid-cmd-{}-{name}", std::process::id()))
    }

    /// y[k] = 0.8 y[k-1] + 0.5 u[k-1] with a deterministic input and a little dither.
    fn first_order_csv() -> String {
        let mut s = String::from("t,u,y\n");
        let mut y = 0.0;
        let mut u_prev = 0.0;
        for k in 0..600 {
            let u = (((k / 9) * 7919) % 200) as f64 / 100.0 - 1.0;
            y = 0.8 * y + 0.5 * u_prev + 1e-3 * (((k * 37) % 11) as f64 - 5.0);
            s.push_str(&format!("{},{u},{y}\n", k as f64 * 0.01));
            u_prev = u;
        }
        s
    }

    #[test]
    fn csv_run_writes_the_json_interface() {
        let data = temp("plant.csv");
        let json = temp("plant.json");
        std::fs::write(&data, first_order_csv()).unwrap();
        let cli = Cli::try_parse_from([
            "sysid".as_ref(),
            data.as_os_str(),
            "--json".as_ref(),
            json.as_os_str(),
        ])
        .unwrap();
        let table = execute(&cli.args).unwrap();
        assert!(
            table.contains("declared") && table.contains("identified"),
            "{table}"
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(v["samples"], 600);
        assert!(v["after"]["fit_percent"].as_f64().unwrap() > 99.0);
        let a1 = v["model"]["identified"]["a1"].as_f64().unwrap();
        assert!((a1 - 0.8).abs() < 0.01, "a1 {a1}");
        let _ = std::fs::remove_file(&data);
        let _ = std::fs::remove_file(&json);
    }

    #[test]
    fn errors_name_the_file_and_column() {
        let data = temp("missing.csv");
        std::fs::write(&data, first_order_csv()).unwrap();
        let cli = Cli::try_parse_from([
            "sysid".as_ref(),
            data.as_os_str(),
            "--output".as_ref(),
            "speed".as_ref(),
        ])
        .unwrap();
        let err = execute(&cli.args).unwrap_err().to_string();
        assert!(
            err.contains("missing.csv") && err.contains("`speed`"),
            "{err}"
        );
        assert!(err.contains("u, y"), "{err}");
        let _ = std::fs::remove_file(&data);
    }

    #[test]
    fn a_bad_model_spec_is_a_usage_error() {
        let err = Cli::try_parse_from(["sysid", "x.csv", "--model", "arx:nq=1"])
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("unknown ARX order"), "{err}");
    }
}
