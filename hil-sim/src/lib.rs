//! The simulated helmsman rig (in progress).
