#![doc = include_str!("../README.md")]

pub mod explain;
pub mod gait;
pub mod client;
pub mod serial;
pub mod run;
pub mod plot;
pub mod preview;
pub mod demo;
