//! The HTML report's plots, parsed as SVG (#16): the measured trace is drawn over the models'
//! and is the measured data, and every axis names its unit.

mod common;

use common::*;
use quick_xml::events::Event;
use quick_xml::Reader;
use std::collections::HashMap;
use upright_sysid::inverse_model::IdimOptions;
use upright_sysid::{identify, Dataset, IdentifyOptions, ModelSpec, Report};

/// One SVG element: its tag, attributes and text.
#[derive(Debug)]
struct Element {
    tag: String,
    attrs: HashMap<String, String>,
    text: String,
}

/// Every `<svg>` of the page, each parsed as XML into its elements in document (paint) order.
fn plots(html: &str) -> Vec<Vec<Element>> {
    html.split("<svg")
        .skip(1)
        .map(|rest| {
            let end = rest.find("</svg>").expect("every svg closes") + "</svg>".len();
            parse_svg(&format!("<svg{}", &rest[..end]))
        })
        .collect()
}

fn parse_svg(svg: &str) -> Vec<Element> {
    let mut reader = Reader::from_str(svg);
    let mut elements: Vec<Element> = Vec::new();
    loop {
        match reader.read_event().expect("the plot is well-formed XML") {
            Event::Start(e) | Event::Empty(e) => {
                let attrs = e
                    .attributes()
                    .map(|a| {
                        let a = a.expect("attribute");
                        let key = String::from_utf8(a.key.as_ref().to_vec()).expect("utf-8");
                        (key, a.unescape_value().expect("value").into_owned())
                    })
                    .collect();
                let tag = String::from_utf8(e.name().as_ref().to_vec()).expect("utf-8");
                elements.push(Element {
                    tag,
                    attrs,
                    text: String::new(),
                });
            }
            Event::Text(t) => {
                let text = t.decode().expect("utf-8");
                if let Some(last) = elements.last_mut() {
                    last.text.push_str(&text);
                }
            }
            Event::GeneralRef(r) => {
                let entity = match r.decode().expect("utf-8").as_ref() {
                    "amp" => "&",
                    "lt" => "<",
                    "gt" => ">",
                    "#39" => "'",
                    other => panic!("unexpected entity {other}"),
                };
                if let Some(last) = elements.last_mut() {
                    last.text.push_str(entity);
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    elements
}

fn class<'a>(svg: &'a [Element], name: &str) -> Vec<&'a Element> {
    svg.iter()
        .filter(|e| e.attrs.get("class").map(String::as_str) == Some(name))
        .collect()
}

/// The x and y axis labels of a plot (exactly one each).
fn axis_labels(svg: &[Element]) -> (String, String) {
    let (x, y) = (class(svg, "x-label"), class(svg, "y-label"));
    assert_eq!((x.len(), y.len()), (1, 1), "one label per axis");
    (x[0].text.clone(), y[0].text.clone())
}

/// The unit in a label's trailing parentheses.
fn unit(label: &str) -> &str {
    let open = label
        .rfind(" (")
        .unwrap_or_else(|| panic!("no unit in {label:?}"));
    assert!(label.ends_with(')'), "no unit in {label:?}");
    let unit = &label[open + 2..label.len() - 1];
    assert!(!unit.trim().is_empty(), "empty unit in {label:?}");
    unit
}

fn deadband_data(rng_seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Rng::new(rng_seed);
    let u = random_steps(&mut rng, 2000, 1.0, 30);
    let inj = Injected {
        deadband: Some(0.25),
        ..Default::default()
    };
    let y = first_order_plant(&u, 0.8, 1.0, 0.02, inj, &mut rng);
    (u, y)
}

fn deadband_report() -> Report {
    let (u, y) = deadband_data(7);
    identify(&dataset(u, y, 0.01), &IdentifyOptions::default()).expect("identify")
}

#[test]
fn the_measured_trace_is_drawn_over_the_models_and_is_the_measurement() {
    let report = deadband_report();
    let svg = &plots(&report.to_html())[0];
    let series = class(svg, "series");
    let names: Vec<&str> = series
        .iter()
        .map(|e| e.attrs["data-series"].as_str())
        .collect();
    // Painted last, so on top of both model lines.
    assert_eq!(
        names,
        ["declared model", "with identified effects", "measured"]
    );
    let measured = series[2];
    assert_eq!(measured.tag, "polyline");
    assert_eq!(measured.attrs["stroke-opacity"], "1");
    // The models are pale (see-through) and wider, so they cannot hide the measurement.
    for model in &series[..2] {
        assert!(model.attrs["stroke-opacity"].parse::<f64>().unwrap() < 1.0);
        assert!(
            model.attrs["stroke-width"].parse::<f64>().unwrap()
                > measured.attrs["stroke-width"].parse::<f64>().unwrap()
        );
    }
    // Its points are the measured validation samples: one per sample, at times k dt, and the
    // pixel heights an affine, decreasing image of the measured values (0.1 px rounding).
    let points: Vec<(f64, f64)> = measured.attrs["points"]
        .split(' ')
        .map(|p| {
            let (x, y) = p.split_once(',').expect("x,y");
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect();
    let truth = &report.plots.measured;
    assert_eq!(points.len(), truth.len());
    assert!(truth.len() > 500);
    let (lo, hi) = truth.iter().enumerate().fold((0, 0), |(lo, hi), (k, v)| {
        (
            if *v < truth[lo] { k } else { lo },
            if *v > truth[hi] { k } else { hi },
        )
    });
    let scale = (points[hi].1 - points[lo].1) / (truth[hi] - truth[lo]);
    assert!(scale < 0.0, "higher values are drawn higher up");
    for (k, ((_, py), v)) in points.iter().zip(truth).enumerate() {
        let expected = points[lo].1 + scale * (v - truth[lo]);
        assert!(
            (py - expected).abs() < 0.2,
            "sample {k}: {py} against {expected}"
        );
    }
    // Evenly spaced in time: x_k on the line from the first sample's x to the last one's.
    let (x0, step) = (
        points[0].0,
        (points[points.len() - 1].0 - points[0].0) / (truth.len() - 1) as f64,
    );
    for (k, (px, _)) in points.iter().enumerate() {
        assert!(
            (px - (x0 + k as f64 * step)).abs() < 0.11,
            "sample {k} at x {px}"
        );
    }
}

#[test]
fn every_axis_has_a_unit_and_time_is_in_seconds() {
    let mut report = deadband_report();
    // Without units from the caller, a signal's axis says whose units it is in.
    let labels: Vec<(String, String)> = plots(&report.to_html())
        .iter()
        .map(|s| axis_labels(s))
        .collect();
    assert_eq!(
        labels.len(),
        4,
        "validation, ACF, residual, identified curve"
    );
    assert_eq!(labels[0], ("time (s)".into(), "y (units of y)".into()));
    assert_eq!(
        labels[1],
        (
            "lag (samples)".into(),
            "autocorrelation (dimensionless)".into()
        )
    );
    assert_eq!(
        labels[2],
        ("u (units of u)".into(), "residual (units of y)".into())
    );
    assert_eq!(
        labels[3],
        (
            "u (units of u)".into(),
            "effective input (units of u)".into()
        )
    );
    // With the caller's units, every signal axis prints them.
    report.set_units(Some("V"), Some("rad/s"));
    let labels: Vec<(String, String)> = plots(&report.to_html())
        .iter()
        .map(|s| axis_labels(s))
        .collect();
    assert_eq!(labels[0], ("time (s)".into(), "y (rad/s)".into()));
    assert_eq!(labels[2], ("u (V)".into(), "residual (rad/s)".into()));
    assert_eq!(labels[3], ("u (V)".into(), "effective input (V)".into()));
    for (x, y) in &labels {
        unit(x);
        unit(y);
    }
}

#[test]
fn units_are_read_from_the_column_names() {
    let (u, y) = deadband_data(7);
    let (input, output) = ("command [V]", "wheel velocity (rad/s)");
    let data = Dataset::from_columns(vec![input.into(), output.into()], vec![u, y], 0.01)
        .expect("valid columns");
    let options = IdentifyOptions {
        input: input.into(),
        output: output.into(),
        ..IdentifyOptions::default()
    };
    let report = identify(&data, &options).expect("identify");
    let html = report.to_html();
    let labels: Vec<(String, String)> = plots(&html).iter().map(|s| axis_labels(s)).collect();
    assert_eq!(
        labels[0],
        ("time (s)".into(), "wheel velocity (rad/s)".into())
    );
    assert_eq!(
        labels[3],
        ("command (V)".into(), "effective input (V)".into())
    );
    for (x, y) in &labels {
        assert!(
            !x.contains("units of") && !y.contains("units of"),
            "{x} / {y}"
        );
    }
}

#[test]
fn the_inverse_models_axes_are_force_and_the_positions_rate() {
    // EMPS (real data): position qm in m, effort vir in V times gtau = force in N.
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/emps/");
    let load = |file: &str| {
        let path = format!("{dir}{file}");
        assert!(
            std::path::Path::new(&path).exists(),
            "EMPS data absent: expected {path} (see shared/data/SOURCES.md)"
        );
        Dataset::from_csv_path(path.as_ref(), None).unwrap_or_else(|e| panic!("{path}: {e}"))
    };
    let options = IdentifyOptions {
        input: "qm".into(),
        output: "vir".into(),
        model: ModelSpec::Idim(IdimOptions {
            gain: 35.15065188248547,
            ..IdimOptions::default()
        }),
        validation: Some(load("emps_validation_pulses.csv")),
        ..IdentifyOptions::default()
    };
    let mut report = identify(&load("emps_estimation.csv"), &options).expect("identify EMPS");
    report.set_units(Some("m"), Some("N"));
    let labels: Vec<(String, String)> = plots(&report.to_html())
        .iter()
        .map(|s| axis_labels(s))
        .collect();
    assert_eq!(labels[0], ("time (s)".into(), "force (N)".into()));
    // Coulomb friction first: the residual and the friction curve against velocity in m/s.
    assert_eq!(labels[2], ("velocity (m/s)".into(), "residual (N)".into()));
    assert_eq!(labels[3], ("velocity (m/s)".into(), "friction (N)".into()));
}
