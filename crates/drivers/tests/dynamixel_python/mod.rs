//! Which Python runs the official DynamixelSDK, for the SDK test and the cycle benchmark.

use std::path::PathBuf;

/// `$UPRIGHT_DXL_PYTHON`, else the venv `tests/python/run.sh` makes (`$UPRIGHT_DXL_VENV`,
/// default `/tmp/venv-dxl`) if it exists, else `python3`.
pub fn python() -> PathBuf {
    if let Some(python) = std::env::var_os("UPRIGHT_DXL_PYTHON") {
        return python.into();
    }
    let venv = std::env::var_os("UPRIGHT_DXL_VENV").map_or("/tmp/venv-dxl".into(), PathBuf::from);
    let in_venv = venv.join("bin/python");
    if in_venv.exists() {
        in_venv
    } else {
        "python3".into()
    }
}
