//! The data a CSV or a set of columns may give: bounded before anything is allocated, and every
//! refusal says what is wrong (no `t`, no rows, a byte-order mark is not a column name).

use upright_sysid::data::MAX_SAMPLES;
use upright_sysid::{identify, Dataset, IdentifyOptions, SysidError};

/// `rows` samples of `t,u,y` every millisecond, `t` jumping by `jump` seconds halfway.
fn csv_with_jump(rows: usize, jump: f64) -> String {
    let mut s = String::from("t,u,y\n");
    for k in 0..rows {
        let t = k as f64 * 1e-3 + if k >= rows / 2 { jump } else { 0.0 };
        s.push_str(&format!(
            "{t},{},{}\n",
            (k * 7919 % 200) as f64 / 100.0 - 1.0,
            k % 7
        ));
    }
    s
}

#[test]
fn a_jump_in_time_is_refused_before_the_grid_is_allocated() {
    // 98 KB of CSV whose `t` jumps by 1e6 s used to be resampled onto a 1e9-point grid (8 GB)
    // and abort the process.
    let err = Dataset::from_csv_str(&csv_with_jump(2000, 1e6), None).unwrap_err();
    let SysidError::GridTooLarge {
        points,
        limit,
        max_step,
        ..
    } = err
    else {
        panic!("expected GridTooLarge, got {err}");
    };
    assert!(points > 9e8 && limit == MAX_SAMPLES, "{points}");
    assert!(max_step > 9.9e5, "{max_step}");
    let text = err.to_string();
    assert!(
        text.contains("jump in the `t` column") && text.contains("limit of 1000000"),
        "{text}"
    );
}

#[test]
fn a_tiny_dt_on_uneven_time_is_refused() {
    // `--dt 1e-12` on uneven timestamps asked for terabytes.
    let csv = "t,u,y\n0,0,0\n0.1,1,1\n0.25,0,2\n0.3,1,3\n0.4,0,4\n";
    let err = Dataset::from_csv_str(csv, Some(1e-12)).unwrap_err();
    assert!(
        matches!(err, SysidError::GridTooLarge { dt, .. } if dt == 1e-12),
        "{err}"
    );
    // The same dt on a regular axis is a grid too (it used to relabel the samples silently).
    let regular = "t,u,y\n0,0,0\n0.1,1,1\n0.2,0,2\n0.3,1,3\n";
    assert!(matches!(
        Dataset::from_csv_str(regular, Some(1e-12)),
        Err(SysidError::GridTooLarge { .. })
    ));
}

#[test]
fn a_regular_time_axis_is_resampled_onto_the_dt_asked_for() {
    let csv: String = std::iter::once("t,y\n".to_string())
        .chain((0..=10).map(|k| format!("{},{}\n", k as f64 * 0.01, 2.0 * k as f64)))
        .collect();
    let ds = Dataset::from_csv_str(&csv, Some(0.02)).unwrap();
    assert!(ds.timing().resampled && (ds.dt() - 0.02).abs() < 1e-15);
    let y = ds.column("y").unwrap();
    assert_eq!(y.len(), 6);
    for (k, v) in y.iter().enumerate() {
        assert!((v - 4.0 * k as f64).abs() < 1e-9, "{k}: {v}");
    }
    assert!(ds.warnings()[0].contains("0.020000"), "{:?}", ds.warnings());
    // The data's own step changes nothing.
    assert!(
        !Dataset::from_csv_str(&csv, Some(0.01))
            .unwrap()
            .timing()
            .resampled
    );
}

#[test]
fn more_samples_than_the_limit_are_refused() {
    let over = MAX_SAMPLES + 1;
    let err = Dataset::from_columns(vec!["u".into()], vec![vec![0.0; over]], 0.1).unwrap_err();
    assert!(
        matches!(err, SysidError::TooManySamples { found, limit, .. } if found == over && limit == MAX_SAMPLES),
        "{err}"
    );
    let time: Vec<f64> = (0..over).map(|k| k as f64).collect();
    assert!(matches!(
        Dataset::from_timed_columns(vec!["u".into()], &time, vec![vec![0.0; over]], None),
        Err(SysidError::TooManySamples { .. })
    ));
    let mut csv = String::with_capacity(4 * over + 8);
    csv.push_str("u\n");
    for _ in 0..over {
        csv.push_str("1.5\n");
    }
    let err = Dataset::from_csv_str(&csv, Some(1.0)).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("line 1000002") && text.contains("limit of 1000000"),
        "{text}"
    );
    // At the limit it is read.
    let at_limit = &csv[..csv.len() - 4];
    assert_eq!(
        Dataset::from_csv_str(at_limit, Some(1.0)).unwrap().len(),
        MAX_SAMPLES
    );
}

#[test]
fn a_byte_order_mark_is_not_part_of_the_first_column_name() {
    // Used to say "invalid sample time NaN s": the first column was "\u{feff}t", not "t".
    let csv = "\u{feff}t,u,y\n0,1,2\n0.5,3,4\n1.0,5,6\n";
    let ds = Dataset::from_csv_str(csv, None).unwrap();
    assert!((ds.dt() - 0.5).abs() < 1e-12);
    assert_eq!(ds.names(), &["u".to_string(), "y".to_string()]);
    let ds = Dataset::from_csv_str("\u{feff}u,y\n1,2\n3,4\n", Some(0.1)).unwrap();
    assert_eq!(ds.column("u").unwrap(), &[1.0, 3.0]);
}

#[test]
fn no_time_column_and_no_dt_says_what_to_give() {
    // Used to say "invalid sample time NaN s".
    let err = Dataset::from_csv_str("u,y\n1,2\n3,4\n", None).unwrap_err();
    assert!(
        matches!(err, SysidError::MissingTime { ref columns } if columns == &["u", "y"]),
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.contains("no `t` column") && text.contains("--dt") && !text.contains("NaN"),
        "{text}"
    );
    // With dt the rows are evenly spaced samples.
    let ds = Dataset::from_csv_str("u,y\n1,2\n3,4\n5,6\n", Some(0.25)).unwrap();
    assert_eq!((ds.len(), ds.dt()), (3, 0.25));
}

#[test]
fn a_header_without_rows_says_there_are_no_samples() {
    for (csv, dt) in [("t,u,y\n", None), ("u,y\n\n\n", Some(0.1))] {
        let err = Dataset::from_csv_str(csv, dt).unwrap_err();
        assert!(matches!(err, SysidError::NoDataRows { .. }), "{err}");
        assert!(err.to_string().contains("no data rows"), "{err}");
    }
}

#[test]
fn an_empty_data_set_says_it_is_empty() {
    // Used to say "input is not persistently exciting".
    let data = Dataset::from_columns(vec!["u".into(), "y".into()], vec![vec![], vec![]], 0.1)
        .expect("an empty data set is a data set");
    let err = identify(&data, &IdentifyOptions::default()).unwrap_err();
    assert!(matches!(err, SysidError::EmptyData), "{err}");
    assert!(err.to_string().contains("empty"), "{err}");
}

#[test]
fn a_bad_dt_with_a_time_column_is_refused() {
    // Found by the CSV fuzz target: dt = -1 with a `t` column gave an empty data set at -1 s.
    let csv = "t,u\n0,1\n0.1,2\n0.2,3\n";
    for dt in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
        let err = Dataset::from_csv_str(csv, Some(dt)).unwrap_err();
        assert!(
            matches!(err, SysidError::InvalidSampleTime(_)),
            "{dt}: {err}"
        );
    }
}
