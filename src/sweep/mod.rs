//! Sweeps: a grid of run configs × training seeds trained and evaluated under a protocol fixed
//! in the sweep file before anything trains (`mdrl sweep`), then read back by `mdrl report`.

pub mod evaluate_task;
pub mod layout;
pub mod local;
pub mod pinned_configs;
pub mod provenance;
pub mod slurm;
pub mod spec;
pub mod status;
pub mod task;
pub mod train_task;
