#![doc = include_str!("../README.md")]

pub mod client;
pub mod control;
pub mod demo;
pub mod fault;
pub mod fidelity;
pub mod flags;
pub mod plot;
pub mod preview;
pub mod run;
pub mod serial;
pub mod settings;
pub mod tcp;

/// The gait script language ([`helmsman_gait`]), where the host has always
/// had it.
pub use helmsman_gait as gait;
/// Messages for the device's refusals and limits ([`helmsman_gait::explain`]).
pub use helmsman_gait::explain;
/// Text for a terminal ([`helmsman_gait::text`]).
pub use helmsman_gait::text;
