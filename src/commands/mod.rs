//! One module per verb of the command line.

pub mod emulate;
pub mod eval;
pub mod plot;
pub mod report;
pub mod robot;
pub mod sense;
pub mod serve;
pub mod sim;
pub mod sweep;
pub mod sweep_task;
pub mod train;
pub mod worlds;
