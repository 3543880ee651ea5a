#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]

pub mod config;
pub mod current;
pub mod limiter;
pub mod safety;
pub mod sequencer;
pub mod sine;
pub mod waveform;

pub use config::{CoilParams, Config, Identity};
