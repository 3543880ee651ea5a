//! The `hil-sim` subcommands, one module each: its clap `Args` and `run`.

pub mod bench;
pub mod coil;
pub mod critical;
pub mod energy;
pub mod field;
pub mod run;
pub mod scenes;
pub mod serve;
pub mod sweep;
pub mod threshold;
