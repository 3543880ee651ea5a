#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]
#![deny(
    clippy::indexing_slicing,
    clippy::panic,
    clippy::unwrap_used,
    clippy::expect_used
)]
#![cfg_attr(
    test,
    allow(
        clippy::indexing_slicing,
        clippy::panic,
        clippy::unwrap_used,
        clippy::expect_used
    )
)]

mod clip;
pub mod config;
pub mod current;
pub mod device;
pub mod driver;
pub mod limiter;
pub mod outbox;
pub mod preview;
pub mod program;
pub mod safety;
pub mod sense;
pub mod sequencer;
pub mod sine;
pub mod ticks;
pub mod waveform;

pub use config::{CoilParams, Config, Identity};
pub use device::{Device, Output};
pub use driver::{HBridge, OutputStage, SpiDac};
pub use sense::{CurrentSense, SpiAdc};
