//! One kirigami unit: energy, magnetics and tilt-angle dynamics (not written yet).
