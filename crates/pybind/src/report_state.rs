//! A whole identification report as bytes, for pickling `upright.sysid.Report`: the report's
//! serialized fields and the HTML plots beside them (the JSON interface leaves the plots out),
//! in CBOR, which writes each `f64` with its bits (JSON would turn NaN into null and may round).

use serde::{Deserialize, Serialize};
use upright_sysid::report::PlotData;
use upright_sysid::Report;

/// What is saved, borrowed from the report.
#[derive(Serialize)]
struct Saved<'a> {
    report: &'a Report,
    plots: &'a PlotData,
}

/// What is read back.
#[derive(Deserialize)]
struct Loaded {
    report: Report,
    plots: PlotData,
}

/// The report and its plots as bytes.
pub(crate) fn encode(report: &Report) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    ciborium::into_writer(
        &Saved {
            report,
            plots: &report.plots,
        },
        &mut bytes,
    )
    .map_err(|e| format!("cannot save the report: {e}"))?;
    Ok(bytes)
}

/// The report [`encode`] saved.
pub(crate) fn decode(bytes: &[u8]) -> Result<Report, String> {
    let loaded: Loaded = ciborium::from_reader(bytes)
        .map_err(|e| format!("not a saved upright.sysid.Report: {e}"))?;
    let mut report = loaded.report;
    report.plots = loaded.plots;
    Ok(report)
}
