//! The helmsman host library (in progress).
