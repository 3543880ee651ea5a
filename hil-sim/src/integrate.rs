//! Time integrators for the robot models (not written yet).
