//! Coil rig: geometry, field models and the R-L plant of each axis.
