//! `upright robustness --robot FILE`: how much the robot as configured survives. For each
//! disturbance (a starting tilt, a push, the body's centre of mass shifted forward, the tilt
//! sensor's latency) the largest value it recovers from on every seed, found by bisection on
//! whole in-process lockstep runs of the configured controller: the same loop, estimator and
//! safety layer as `upright run`, so a table row is what a run would do.

use super::error::AppError;
use super::file_controller::LAG;
use super::file_robot_run::run_simulated_unchecked;
use super::settings::{LoadedRobot, RunSettings};
use crate::config::{Base, MAX_COM_OFFSET_M, MAX_PUSH_IMPULSE, MAX_TILT_RAD};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Bisection steps per disturbance, once a value it recovers from is found: the bracket ends
/// 1/256 of its lower end wide.
const STEPS: usize = 8;
/// Most halvings from the top of the range to find a value it recovers from (1/4096 of it).
const HALVINGS: usize = 12;
/// Simulated time after the disturbance (s): long enough for the last second to show whether
/// the robot settled.
const SETTLE_S: f64 = 4.0;

/// `upright robustness`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct RobustnessArgs {
    /// The robot config (e.g. robots/cartpole.toml).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// Seeds each value must recover on (1 to 64; seed s is the config's sim.seed + s).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub seeds: u32,
}

/// A disturbance the robot is tested against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Disturbance {
    /// The state the tilt channel measures, at the start (rad).
    Tilt,
    /// A horizontal push on the tilting link (N·s), from upright.
    Push,
    /// The centre of mass of a floating base moved forward (m), unknown to the controller.
    ComOffset,
    /// The tilt sensor's samples delivered late (s).
    Latency,
}

impl Disturbance {
    fn name(self) -> &'static str {
        match self {
            Self::Tilt => "initial tilt",
            Self::Push => "push",
            Self::ComOffset => "CoM forward",
            Self::Latency => "tilt sensor latency",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Self::Tilt => "rad",
            Self::Push => "N·s",
            Self::ComOffset => "m",
            Self::Latency => "s",
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Margin {
    /// What was varied.
    pub disturbance: Disturbance,
    /// The largest value recovered from on every seed (0: not even the smallest tried).
    pub recovers: f64,
    /// The smallest value it failed at (`None`: it recovered at the top of the range).
    pub fails: Option<f64>,
    /// Why the disturbance does not apply to this robot, instead of a search.
    pub not_applicable: Option<&'static str>,
}

/// Runs `upright robustness` and returns its exit status: 0 done, 1 bad input, 130 stopped.
pub fn robustness_command(args: &RobustnessArgs, stop: &AtomicBool) -> ExitCode {
    match robustness(&args.robot, args.seeds, stop) {
        Ok(rows) if stop.load(Ordering::Relaxed) => {
            print_table(&args.robot, &rows);
            ExitCode::from(130)
        }
        Ok(rows) => {
            print_table(&args.robot, &rows);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("upright robustness: {e}");
            ExitCode::from(1)
        }
    }
}

/// The margins of the robot in `path`, each value tried on `seeds` seeds.
pub fn robustness(path: &Path, seeds: u32, stop: &AtomicBool) -> Result<Vec<Margin>, AppError> {
    let base = LoadedRobot::from_path(path, &RunSettings::default())?;
    let logs = std::env::temp_dir().join(format!("upright-robustness-{}", std::process::id()));
    let trial = Trial {
        base: &base,
        seeds,
        logs: logs.clone(),
        stop,
    };
    let mut rows = Vec::new();
    for d in [
        Disturbance::Tilt,
        Disturbance::Push,
        Disturbance::ComOffset,
        Disturbance::Latency,
    ] {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        rows.push(trial.margin(d)?);
    }
    let _ = std::fs::remove_dir_all(&logs);
    Ok(rows)
}

/// Runs of one robot with one disturbance set.
struct Trial<'a> {
    base: &'a LoadedRobot,
    seeds: u32,
    logs: PathBuf,
    stop: &'a AtomicBool,
}

impl Trial<'_> {
    /// The searched range of `d` for this robot, or why `d` does not apply.
    fn range(&self, d: Disturbance) -> Result<f64, &'static str> {
        let config = &self.base.config;
        match d {
            Disturbance::Tilt => Ok(MAX_TILT_RAD.min(config.safety.tilt_limit.unwrap_or(1.0))),
            Disturbance::Push => Ok(MAX_PUSH_IMPULSE),
            Disturbance::ComOffset if config.base != Base::Floating => {
                Err("only a floating base's simulation shifts the centre of mass")
            }
            Disturbance::ComOffset => Ok(MAX_COM_OFFSET_M),
            Disturbance::Latency => {
                let rate = *config.loop_.rate_hz.get_ref();
                Ok((LAG - 1) as f64 / rate)
            }
        }
    }

    /// The largest value of `d` recovered from on every seed, by bisection.
    fn margin(&self, d: Disturbance) -> Result<Margin, AppError> {
        let top = match self.range(d) {
            Ok(top) => top,
            Err(why) => {
                return Ok(Margin {
                    disturbance: d,
                    recovers: 0.0,
                    fails: None,
                    not_applicable: Some(why),
                })
            }
        };
        if self.recovers(d, top)? {
            return Ok(Margin {
                disturbance: d,
                recovers: top,
                fails: None,
                not_applicable: None,
            });
        }
        // Halve down from the top until it recovers (a range spans orders of magnitude: a cart
        // falls at a push of 0.08 N·s of the 10 allowed), then bisect that bracket.
        let (mut lo, mut hi) = (0.0, top);
        for _ in 0..HALVINGS {
            if self.stop.load(Ordering::Relaxed) {
                break;
            }
            let half = 0.5 * hi;
            if self.recovers(d, half)? {
                lo = half;
                break;
            }
            hi = half;
        }
        if lo == 0.0 {
            return Ok(Margin {
                disturbance: d,
                recovers: 0.0,
                fails: Some(hi),
                not_applicable: None,
            });
        }
        for _ in 0..STEPS {
            if self.stop.load(Ordering::Relaxed) {
                break;
            }
            let mid = 0.5 * (lo + hi);
            if self.recovers(d, mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Margin {
            disturbance: d,
            recovers: lo,
            fails: Some(hi),
            not_applicable: None,
        })
    }

    /// Whether the robot recovers from `d` of size `value` on every seed.
    fn recovers(&self, d: Disturbance, value: f64) -> Result<bool, AppError> {
        for s in 0..self.seeds {
            let robot = self.disturbed(d, value, s);
            let settle = robot.config.sim.push_at_s.unwrap_or(0.0) + SETTLE_S;
            let settings = RunSettings {
                duration_s: Some(settle),
                log_dir: self.logs.clone(),
                ..RunSettings::default()
            };
            // Unchecked: `upright run` would refuse a disturbance its check finds the actuators far
            // too weak for (an upright start is sized for 0.05 rad), but here the simulation
            // is the judge of whether the robot recovers.
            match run_simulated_unchecked(&robot, &settings, self.stop) {
                Ok(summary) if survived(d, &robot, &summary) => {}
                // A robot the safety layer stopped or whose physics blew up in its fall did not
                // recover; any other error is the file's.
                Ok(_) | Err(AppError::Sim(_)) => return Ok(false),
                Err(e) => return Err(e),
            }
        }
        Ok(true)
    }

    /// The robot with only disturbance `d` of size `value`, on seed offset `seed`.
    fn disturbed(&self, d: Disturbance, value: f64, seed: u32) -> LoadedRobot {
        let mut robot = self.base.clone();
        let sim = &mut robot.config.sim;
        sim.seed = sim.seed.wrapping_add(u64::from(seed));
        sim.initial_pitch = 0.0;
        sim.push_impulse = None;
        sim.com_offset = None;
        match d {
            Disturbance::Tilt => sim.initial_pitch = value,
            Disturbance::Push => {
                sim.push_at_s = Some(sim.push_at_s.unwrap_or(1.0));
                sim.push_impulse = Some(value);
            }
            Disturbance::ComOffset => sim.com_offset = Some([value, 0.0, 0.0]),
            Disturbance::Latency => {
                // Tilted and pushed as the file says: the latency it tolerates doing its job.
                let file = &self.base.config.sim;
                sim.initial_pitch = file.initial_pitch;
                sim.push_impulse = file.push_impulse;
                let tilt = robot.config.safety.tilt_channel.clone();
                for s in &mut robot.config.sensors {
                    if Some(&s.name) == tilt.as_ref() {
                        s.latency_s = Some(value);
                        // The watchdog must not take a first late sample for a dead sensor.
                        let cycles = value * robot.config.loop_.rate_hz.get_ref();
                        s.max_stale_cycles = s.max_stale_cycles.map(|m| m.max(cycles as u32 + 2));
                    }
                }
            }
        }
        robot
    }
}

/// Whether a run survived `d`: it came back upright and settled; with its centre of mass
/// shifted the robot balances leaning (over its wheels), so there it is enough that nothing
/// tripped and the last second stayed within half the tilt limit.
fn survived(d: Disturbance, robot: &LoadedRobot, summary: &super::InprocSummary) -> bool {
    match d {
        Disturbance::ComOffset => {
            let limit = robot.config.safety.tilt_limit.unwrap_or(MAX_TILT_RAD);
            summary.tripped_cycles == 0
                && !summary.stopped
                && summary.balance.tail_peak < 0.5 * limit
        }
        _ => summary.recovered,
    }
}

/// Five significant digits, rounded away from the bracket's inside (`down` for the value it
/// recovers from, up for the one it falls at): the printed value recovers (or falls) as the one
/// found does.
fn figure(x: f64, down: bool) -> String {
    if x <= 0.0 {
        return "0".into();
    }
    let digits = (4 - x.log10().floor() as i32).clamp(0, 12);
    let scale = 10f64.powi(digits);
    let rounded = if down {
        (x * scale).floor()
    } else {
        (x * scale).ceil()
    } / scale;
    format!("{rounded:.*}", digits as usize)
}

fn print_table(path: &Path, rows: &[Margin]) {
    println!("upright robustness: {}", path.display());
    println!("  the largest disturbance recovered from on every seed (each alone from upright;");
    println!("  the latency with the file's own tilt and push)");
    for r in rows {
        let (name, unit) = (r.disturbance.name(), r.disturbance.unit());
        match (r.not_applicable, r.fails) {
            (Some(why), _) => println!("  {name:<20} n/a: {why}"),
            (None, None) => println!(
                "  {name:<20} {} {unit} (the top of the range: recovered)",
                figure(r.recovers, true)
            ),
            (None, Some(fails)) => println!(
                "  {name:<20} {} {unit}, falls at {} {unit}",
                figure(r.recovers, true),
                figure(fails, false)
            ),
        }
    }
}
