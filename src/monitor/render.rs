//! The monitor's text: one line (`--plain`, `--once`, and the last state), or a screen redrawn
//! in place with plain ANSI escapes.

use super::view::Snapshot;
use std::fmt::Write as _;

/// Hides the cursor while the screen is redrawn.
pub(crate) const HIDE_CURSOR: &str = "\x1b[?25l";
/// Shows it again.
pub(crate) const SHOW_CURSOR: &str = "\x1b[?25h";
/// Cursor home, clear to the end of the screen.
const HOME_CLEAR: &str = "\x1b[H\x1b[J";

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn safety(s: &Snapshot) -> String {
    match (&s.tripped, s.safety_known) {
        (Some(reason), _) => format!("TRIPPED ({reason})"),
        (None, true) => "armed".into(),
        (None, false) => "-".into(),
    }
}

fn commands(s: &Snapshot) -> String {
    let each: Vec<String> = s
        .commands
        .iter()
        .map(|(name, v)| format!("{name}={v:+.4}"))
        .collect();
    let enabled = match s.enabled {
        Some(true) => " enabled",
        Some(false) => " disabled",
        None => "",
    };
    format!("{}{enabled}", each.join(" "))
}

/// `robot=cartpole cycle=1234 t=6.170 rate_hz=200.0 period_us=5000.0 period_error_us=12.3
/// overruns=0 pitch(pole_angle)=+0.00120 commands: belt_current=+0.1230 enabled safety=armed
/// lost=0`: `key=value` words a script can split; a run whose controller solves adds
/// `solver_iterations=12 solves=1234 fallbacks=0` at the end.
pub(crate) fn line(s: &Snapshot) -> String {
    let pitch = s.pitch.as_ref().map_or("pitch=-".into(), |(name, v)| {
        format!("pitch({name})={v:+.5}")
    });
    let solver = s.solver.map_or(String::new(), |v| {
        format!(
            " solver_iterations={} solves={} fallbacks={}",
            v.iterations, v.solves, v.fallbacks
        )
    });
    format!(
        "robot={} cycle={} t={} rate_hz={} period_us={} period_error_us={} overruns={} {pitch} \
         commands: {} safety={} lost={}{solver}",
        s.robot,
        s.cycle.map_or("-".into(), |c| c.to_string()),
        opt(s.t_s, 3),
        opt(s.rate_hz, 1),
        opt(s.period_us, 1),
        opt(s.period_error_us, 1),
        s.overruns,
        commands(s),
        safety(s).replace(' ', "_"),
        s.lost
    )
}

/// The whole screen, redrawn from its top left corner.
pub(crate) fn screen(s: &Snapshot) -> String {
    let mut out = String::from(HOME_CLEAR);
    let _ = writeln!(out, "upright monitor: {}   (Ctrl-C to quit)\r", s.robot);
    let cycle = s.cycle.map_or("-".into(), |c| c.to_string());
    let _ = writeln!(out, "  cycle        {cycle} at t {} s\r", opt(s.t_s, 3));
    let _ = writeln!(out, "  rate         {} Hz\r", opt(s.rate_hz, 1));
    let _ = writeln!(
        out,
        "  period       {} us mean, error up to {} us (last second), {} overruns\r",
        opt(s.period_us, 1),
        opt(s.period_error_us, 1),
        s.overruns
    );
    let pitch = s
        .pitch
        .as_ref()
        .map_or("-".into(), |(name, v)| format!("{v:+.5} rad ({name})"));
    let _ = writeln!(out, "  pitch        {pitch}\r");
    let _ = writeln!(out, "  commands     {}\r", commands(s));
    let _ = writeln!(out, "  safety       {}\r", safety(s));
    let _ = writeln!(
        out,
        "  lost         {} cycles missed by this view\r",
        s.lost
    );
    if let Some(v) = s.solver {
        let _ = writeln!(
            out,
            "  solver       {} iterations (last), {} of {} solves fell back\r",
            v.iterations, v.fallbacks, v.solves
        );
    }
    out
}
