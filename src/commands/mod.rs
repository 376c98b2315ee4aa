//! One module per verb of the command line.

pub mod sense;
pub mod sim;
pub mod worlds;
