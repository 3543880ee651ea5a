#![doc = include_str!("../README.md")]

pub mod client;
pub mod demo;
pub mod explain;
pub mod fault;
pub mod fidelity;
pub mod flags;
pub mod gait;
pub mod plot;
pub mod preview;
pub mod run;
pub mod serial;
pub mod settings;
pub mod tcp;
pub mod text;
