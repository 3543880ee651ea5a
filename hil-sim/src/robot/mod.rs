//! The bistable kirigami robot.
//!
//! [`mod@unit`] holds one kirigami unit: its elastic energy, the magnetic torque
//! on its disks and its internal (tilt-angle) dynamics. [`world`] holds what
//! the unit does in a scene: planar pose, crawling, rotation, swimming,
//! several modules, and the objects it acts on.

pub mod unit;
pub mod world;
