//! The Cascaded Tanks benchmark (real data, Schoukens, Mattsson, Wigren & Noël 2016): the lower
//! tank's level sensor reads exactly 10.0 V whenever the tank overflows, which the declared
//! linear model knows nothing of. The tracer must name `output_saturation` at that rail (not an
//! offset standing in for it), and the validation simulation error must improve.

use upright_sysid::{identify, Dataset, EffectKind, IdentifyOptions};

const FILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/cascaded_tanks/dataBenchmark.csv"
);

fn load() -> (Dataset, Dataset) {
    assert!(
        std::path::Path::new(FILE).exists(),
        "Cascaded Tanks data absent: expected {FILE} (see shared/data/SOURCES.md)"
    );
    let all = Dataset::from_csv_path(FILE.as_ref(), Some(4.0)).unwrap_or_else(|e| panic!("{e}"));
    let pair = |u: &str, y: &str| {
        let cols = vec![
            all.column(u).expect("input").to_vec(),
            all.column(y).expect("output").to_vec(),
        ];
        Dataset::from_columns(vec!["u".into(), "y".into()], cols, 4.0).expect("columns")
    };
    (pair("uEst", "yEst"), pair("uVal", "yVal"))
}

#[test]
fn the_overflow_rail_is_named_output_saturation_and_the_simulation_improves() {
    let (est, val) = load();
    for spec in [
        "arx:na=1,nb=1,nk=1",
        "arx:na=2,nb=2,nk=1",
        "arx:na=3,nb=3,nk=1",
    ] {
        let options = IdentifyOptions {
            model: spec.parse().expect("spec"),
            validation: Some(val.clone()),
            ..IdentifyOptions::default()
        };
        let r = identify(&est, &options).expect("identify");
        let first = r.effects.first().expect("an effect");
        assert_eq!(first.kind, EffectKind::OutputSaturation, "{spec}");
        assert_eq!(first.parameters.get("high"), Some(&10.0), "{spec}");
        assert!(!first.parameters.contains_key("low"), "{spec}");
        assert!(
            r.after.rmse < r.before.rmse,
            "{spec}: {} -> {}",
            r.before.rmse,
            r.after.rmse
        );
        // No offset beyond the 0-10 V signal's range is ever a finding.
        for e in &r.effects {
            if e.kind == EffectKind::OutputOffset {
                assert!(e.parameters["value"].abs() <= 10.0, "{spec}: {e:?}");
            }
        }
    }
}
