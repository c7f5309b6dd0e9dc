//! A self-contained HTML report with inline SVG plots, written by hand (no plotting crate).

use crate::report::{EffectReport, PlotAxis, PlotData, Report};
use crate::text::fmt_number as fmt;
use crate::units::label;
use std::fmt::Write;

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 250.0;
/// Plot area inside the SVG: room for tick labels left and below, the legend on top.
const LEFT: f64 = 66.0;
const RIGHT: f64 = 14.0;
const TOP: f64 = 28.0;
const BOTTOM: f64 = 36.0;
/// Most points drawn per series: longer series are thinned (min/max per bucket keeps spikes).
const MAX_POINTS: usize = 1500;
const BLUE: &str = "#1f77b4";
const ORANGE: &str = "#e8710a";
const GREEN: &str = "#2a9d3f";
const GREY: &str = "#777";
/// The measured trace: near black, drawn over the models.
const INK: &str = "#111";

/// Renders the report.
pub fn render(r: &Report) -> String {
    let mut body = String::new();
    let _ = write!(
        body,
        "<h1>System identification report</h1><p class=sub>{} samples, dt = {} s, model <code>{}</code></p>",
        r.samples,
        fmt(r.dt),
        escape(r.model.get("spec").and_then(|v| v.as_str()).unwrap_or("?"))
    );
    body.push_str(&warnings(r));
    body.push_str(&summary_table(r));
    body.push_str(&effects_table(&r.effects, r.unexplained.is_some()));
    body.push_str(&parameters_table(r));
    let p = &r.plots;
    let t: Vec<f64> = (0..p.measured.len()).map(|k| k as f64 * p.dt).collect();
    // The measured trace is drawn last, dark and thin, over the wider pale model lines: where
    // a model fits, the measurement still shows on top of it.
    body.push_str(&figure(
        "Validation: measured and predicted (free run)",
        &chart(
            &[
                Series::model("declared model", &t, &p.predicted_before, ORANGE),
                Series::model("with identified effects", &t, &p.predicted_after, BLUE),
                Series::measured("measured", &t, &p.measured),
            ],
            &axis_label(p, PlotAxis::Time, None),
            &axis_label(p, PlotAxis::Output, None),
        ),
    ));
    body.push_str(&figure(
        "Residual autocorrelation with the 99 % bound (±2.58/√N)",
        &acf_chart(
            &r.residual.before.acf,
            &r.residual.after.acf,
            r.residual.before.bound,
        ),
    ));
    if !p.probe_axis.is_empty() {
        let n = p.probe_axis.len().min(p.residual_before.len());
        body.push_str(&figure(
            &format!(
                "Declared model's residual against the {}",
                escape(&p.probe_label)
            ),
            &chart(
                &[Series::scatter(
                    "residual",
                    &p.probe_axis[..n],
                    &p.residual_before[..n],
                    ORANGE,
                )],
                &axis_label(p, p.probe_x, None),
                &axis_label(p, PlotAxis::Output, Some("residual")),
            ),
        ));
    }
    if !p.effect_curve.is_empty() {
        let (x, y): (Vec<f64>, Vec<f64>) = p.effect_curve.iter().copied().unzip();
        let (y_axis, y_name) = &p.effect_y;
        body.push_str(&figure(
            &escape(&p.effect_label),
            &chart(
                &[Series::line("identified term", &x, &y, GREEN)],
                &axis_label(p, p.effect_x, None),
                &axis_label(p, *y_axis, Some(y_name)),
            ),
        ));
    }
    format!(
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8><title>upright sysid report</title>\
         <style>{STYLE}</style></head><body>{body}</body></html>\n"
    )
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;max-width:800px;\
margin:2em auto;color:#222;padding:0 1em}h1{font-weight:600;margin-bottom:.2em}.sub{color:#666;margin-top:0}\
table{border-collapse:collapse;margin:1em 0;width:100%}td,th{border-bottom:1px solid #ddd;padding:.35em .6em;\
text-align:left;font-variant-numeric:tabular-nums}th{background:#f5f5f5}figure{margin:1.5em 0}\
figcaption{font-weight:600;margin-bottom:.3em}svg{background:#fcfcfc;border:1px solid #e5e5e5;border-radius:4px}\
code{background:#f2f2f2;padding:0 .3em;border-radius:3px}\
.warn{background:#fff6e0;border-left:3px solid #e8a200;padding:.5em 1.5em}";

fn summary_table(r: &Report) -> String {
    format!(
        "<table><tr><th></th><th>fit % (free run, validation)</th><th>RMSE</th><th>Ljung-Box p</th></tr>\
         <tr><td>declared model</td><td>{}</td><td>{}</td><td>{}</td></tr>\
         <tr><td>with effects</td><td>{}</td><td>{}</td><td>{}</td></tr></table>",
        fmt(r.before.fit_percent),
        fmt(r.before.rmse),
        fmt(r.residual.before.ljung_box_p),
        fmt(r.after.fit_percent),
        fmt(r.after.rmse),
        fmt(r.residual.after.ljung_box_p)
    )
}

fn warnings(r: &Report) -> String {
    let mut list: Vec<String> = r
        .data
        .get("warnings")
        .and_then(|w| w.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|w| w.as_str())
                .map(|w| format!("<li>{}</li>", escape(w)))
                .collect()
        })
        .unwrap_or_default();
    // The unexplained part and the noise's verdict are findings too; they go first.
    let notes = r
        .notes()
        .into_iter()
        .map(|n| format!("<li>{}</li>", escape(&n)));
    list.splice(0..0, notes);
    if list.is_empty() {
        String::new()
    } else {
        format!("<ul class=warn>{}</ul>", list.join(""))
    }
}

/// Declared against identified parameters, side by side.
fn parameters_table(r: &Report) -> String {
    let (Some(declared), Some(identified)) = (
        r.model.get("declared").and_then(|v| v.as_object()),
        r.model.get("identified").and_then(|v| v.as_object()),
    ) else {
        return String::new();
    };
    let mut s = String::from(
        "<table><tr><th>parameter</th><th>declared model</th><th>with effects</th></tr>",
    );
    let names: std::collections::BTreeSet<&String> =
        declared.keys().chain(identified.keys()).collect();
    for name in names {
        let cell = |m: &serde_json::Map<String, serde_json::Value>| {
            m.get(name.as_str())
                .and_then(|v| v.as_f64())
                .map_or("–".into(), fmt)
        };
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(name),
            cell(declared),
            cell(identified)
        );
    }
    s.push_str("</table>");
    s
}

fn effects_table(effects: &[EffectReport], unexplained: bool) -> String {
    if effects.is_empty() && unexplained {
        return "<p>No catalogue effect found, and the declared model does not explain the data (see the notes above).</p>".into();
    }
    if effects.is_empty() {
        return "<p>No effect found: the declared model explains the data.</p>".into();
    }
    let mut s =
        String::from("<table><tr><th>#</th><th>effect</th><th>parameters</th><th>ΔBIC</th></tr>");
    for (i, e) in effects.iter().enumerate() {
        let params: Vec<String> = e
            .parameters
            .iter()
            .map(|(k, v)| format!("{} = {}", escape(k), fmt(*v)))
            .collect();
        let bic = e
            .evidence
            .get("delta_bic")
            .and_then(|v| v.as_f64())
            .map_or("–".into(), fmt);
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            i + 1,
            e.kind.name(),
            params.join(", "),
            bic
        );
    }
    s.push_str("</table>");
    s
}

/// An axis's label with its unit: seconds for time, the caller's units for the signals.
fn axis_label(p: &PlotData, axis: PlotAxis, quantity: Option<&str>) -> String {
    let (input, output) = (&p.input, &p.output);
    match axis {
        PlotAxis::Time => label(quantity.unwrap_or("time"), "s"),
        PlotAxis::Input => label(quantity.unwrap_or(&input.name), &input.unit_text()),
        // The inverse model predicts the force, the effort column times the spec's gain.
        PlotAxis::Output if p.inverse_model => {
            label(quantity.unwrap_or("force"), &output.unit_text())
        }
        PlotAxis::Output => label(quantity.unwrap_or(&output.name), &output.unit_text()),
        // The inverse model's velocity is the position's (the input's) rate; ARX models a
        // velocity output, whose own previous value the friction term's sign is taken of.
        PlotAxis::Velocity if p.inverse_model => {
            label(quantity.unwrap_or("velocity"), &input.rate_unit_text())
        }
        PlotAxis::Velocity => label(quantity.unwrap_or(&output.name), &output.unit_text()),
    }
}

fn figure(caption: &str, svg: &str) -> String {
    format!("<figure><figcaption>{caption}</figcaption>{svg}</figure>")
}

/// One data series of a chart.
struct Series<'a> {
    label: &'a str,
    x: &'a [f64],
    y: &'a [f64],
    colour: &'a str,
    dots: bool,
    /// Line width and opacity: models wide and pale, the measurement thin and dark on top.
    width: f64,
    opacity: f64,
}

impl<'a> Series<'a> {
    fn line(label: &'a str, x: &'a [f64], y: &'a [f64], colour: &'a str) -> Self {
        Self {
            label,
            x,
            y,
            colour,
            dots: false,
            width: 1.3,
            opacity: 1.0,
        }
    }
    fn model(label: &'a str, x: &'a [f64], y: &'a [f64], colour: &'a str) -> Self {
        Self {
            width: 2.6,
            opacity: 0.55,
            ..Self::line(label, x, y, colour)
        }
    }
    fn measured(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            width: 1.0,
            ..Self::line(label, x, y, INK)
        }
    }
    fn scatter(label: &'a str, x: &'a [f64], y: &'a [f64], colour: &'a str) -> Self {
        Self {
            dots: true,
            ..Self::line(label, x, y, colour)
        }
    }
}

/// Maps data coordinates to the plot area.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn fit(series: &[Series<'_>]) -> Self {
        let range = |v: &mut dyn Iterator<Item = f64>| {
            v.filter(|x| x.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                })
        };
        let (x0, x1) = range(&mut series.iter().flat_map(|s| s.x.iter().copied()));
        let (y0, y1) = range(&mut series.iter().flat_map(|s| s.y.iter().copied()));
        let widen = |a: f64, b: f64| {
            if !(a.is_finite() && b.is_finite()) {
                (0.0, 1.0)
            } else if b - a <= 0.0 {
                (a - 0.5, b + 0.5)
            } else {
                let pad = 0.05 * (b - a);
                (a - pad, b + pad)
            }
        };
        let ((x0, x1), (y0, y1)) = (widen(x0, x1), widen(y0, y1));
        Self { x0, x1, y0, y1 }
    }
    fn px(&self, x: f64) -> f64 {
        LEFT + (x - self.x0) / (self.x1 - self.x0) * (WIDTH - LEFT - RIGHT)
    }
    fn py(&self, y: f64) -> f64 {
        HEIGHT - BOTTOM - (y - self.y0) / (self.y1 - self.y0) * (HEIGHT - TOP - BOTTOM)
    }
}

fn chart(series: &[Series<'_>], x_label: &str, y_label: &str) -> String {
    let f = Frame::fit(series);
    let mut s = svg_open();
    s.push_str(&axes(&f, x_label, y_label));
    for (i, ser) in series.iter().enumerate() {
        let points = thin(ser.x, ser.y);
        if ser.dots {
            for (x, y) in &points {
                let _ = write!(
                    s,
                    "<circle class='series' data-series='{}' cx='{:.1}' cy='{:.1}' r='1.6' fill='{}' fill-opacity='.45'/>",
                    escape(ser.label),
                    f.px(*x),
                    f.py(*y),
                    ser.colour
                );
            }
        } else {
            let path: Vec<String> = points
                .iter()
                .map(|(x, y)| format!("{:.1},{:.1}", f.px(*x), f.py(*y)))
                .collect();
            let _ = write!(
                s,
                "<polyline class='series' data-series='{}' fill='none' stroke='{}' stroke-width='{}' \
                 stroke-opacity='{}' points='{}'/>",
                escape(ser.label),
                ser.colour,
                ser.width,
                ser.opacity,
                path.join(" ")
            );
        }
        legend(&mut s, i, ser.label, ser.colour);
    }
    s.push_str("</svg>");
    s
}

fn acf_chart(before: &[f64], after: &[f64], bound: f64) -> String {
    let lags: Vec<f64> = (0..before.len().max(after.len()))
        .map(|k| k as f64)
        .collect();
    let f = Frame {
        x0: -1.0,
        x1: lags.len() as f64,
        y0: -1.05,
        y1: 1.05,
    };
    let mut s = svg_open();
    s.push_str(&axes(
        &f,
        &label("lag", "samples"),
        &label("autocorrelation", "dimensionless"),
    ));
    for b in [bound, -bound] {
        let _ = write!(
            s,
            "<line x1='{:.1}' x2='{:.1}' y1='{y:.1}' y2='{y:.1}' stroke='#c00' stroke-dasharray='4 3'/>",
            f.px(f.x0),
            f.px(f.x1),
            y = f.py(b)
        );
    }
    for (series, shift, colour) in [(before, -0.17, ORANGE), (after, 0.17, BLUE)] {
        for (k, r) in series.iter().enumerate() {
            let x = f.px(k as f64 + shift);
            let _ = write!(
                s,
                "<line x1='{x:.1}' x2='{x:.1}' y1='{:.1}' y2='{:.1}' stroke='{colour}' stroke-width='3'/>",
                f.py(0.0),
                f.py(*r)
            );
        }
    }
    legend(&mut s, 0, "declared model", ORANGE);
    legend(&mut s, 1, "with effects", BLUE);
    s.push_str("</svg>");
    s
}

fn svg_open() -> String {
    format!("<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 {WIDTH} {HEIGHT}' width='100%' font-size='11'>")
}

fn axes(f: &Frame, x_label: &str, y_label: &str) -> String {
    let mut s = String::new();
    for y in nice_ticks(f.y0, f.y1) {
        let _ = write!(
            s,
            "<line x1='{:.1}' x2='{:.1}' y1='{py:.1}' y2='{py:.1}' stroke='#e6e6e6'/>\
             <text x='{:.1}' y='{:.1}' text-anchor='end' fill='{GREY}'>{}</text>",
            f.px(f.x0),
            f.px(f.x1),
            LEFT - 5.0,
            f.py(y) + 4.0,
            fmt(y),
            py = f.py(y)
        );
    }
    for x in nice_ticks(f.x0, f.x1) {
        let _ = write!(
            s,
            "<line x1='{px:.1}' x2='{px:.1}' y1='{:.1}' y2='{:.1}' stroke='#ccc'/>\
             <text x='{px:.1}' y='{:.1}' text-anchor='middle' fill='{GREY}'>{}</text>",
            f.py(f.y0),
            f.py(f.y0) + 4.0,
            f.py(f.y0) + 16.0,
            fmt(x),
            px = f.px(x)
        );
    }
    let _ = write!(
        s,
        "<rect x='{LEFT}' y='{TOP}' width='{:.1}' height='{:.1}' fill='none' stroke='#ccc'/>\
         <text class='x-label' x='{:.1}' y='{:.1}' text-anchor='middle' fill='#444'>{}</text>",
        WIDTH - LEFT - RIGHT,
        HEIGHT - TOP - BOTTOM,
        LEFT + 0.5 * (WIDTH - LEFT - RIGHT),
        HEIGHT - 4.0,
        escape(x_label)
    );
    // The y label runs up the left edge, left of the tick labels.
    let (x, y) = (12.0, TOP + 0.5 * (HEIGHT - TOP - BOTTOM));
    let _ = write!(
        s,
        "<text class='y-label' x='{x:.1}' y='{y:.1}' transform='rotate(-90 {x:.1} {y:.1})' \
         text-anchor='middle' fill='#444'>{}</text>",
        escape(y_label)
    );
    s
}

/// Round tick values (1, 2 or 5 times a power of ten) covering [lo, hi] with about 5 ticks.
fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return Vec::new();
    }
    let raw = span / 5.0;
    let power = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * power)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * power);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

/// Legend entries sit in a row above the plot area.
fn legend(s: &mut String, index: usize, label: &str, colour: &str) {
    let x = LEFT + 170.0 * index as f64;
    let _ = write!(
        s,
        "<rect x='{x:.1}' y='9' width='10' height='10' rx='2' fill='{colour}'/>\
         <text x='{:.1}' y='18'>{}</text>",
        x + 14.0,
        escape(label)
    );
}

/// Thins a series to at most about MAX_POINTS points, keeping each bucket's min and max.
fn thin(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .copied()
        .zip(y.iter().copied())
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .collect();
    if pts.len() <= MAX_POINTS {
        return pts;
    }
    let bucket = pts.len().div_ceil(MAX_POINTS / 2);
    pts.chunks(bucket)
        .flat_map(|c| {
            let lo = c.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1));
            let hi = c.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1));
            let mut pair: Vec<(f64, f64)> = lo.into_iter().chain(hi).collect();
            pair.sort_by(|a, b| a.0.total_cmp(&b.0));
            pair
        })
        .collect()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('\'', "&#39;")
}
