//! upright: the runtime around `upright-core`: robot configs, the loop runner, the iceoryx2
//! transport, MCAP logs, `upright run` / `upright node` ([`app`]), LQR files and reports
//! (`upright lqr`) and identification (`upright sysid`). See DESIGN.md.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod app;
pub mod backend;
pub mod bench_identification;
pub mod check;
pub mod closed_loop_demo;
pub use upright_robot as config;
pub mod demo;
pub mod live;
pub mod log;
pub mod lqr_file;
pub mod lqr_report;
pub mod monitor;
pub mod robot;
pub mod runner;
pub mod sysid_command;
pub use upright_robot::toml_span;
pub mod transport;
