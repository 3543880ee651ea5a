//! The helmsman device core (in progress).
#![no_std]
