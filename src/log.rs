//! MCAP logs of every cycle: the `upright-log` crate (writer, guarded reader, logs as data
//! sets), re-exported so the runtime's `crate::log` paths stay as they were. The runtime names
//! what a log holds through [`LogLayout`], built from the robot config in `app::run_log`.

pub use upright_log::*;
