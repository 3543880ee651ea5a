//! The speed–accuracy benchmark behind `hil-sim bench`.
//!
//! Every demonstration scene is run once through the firmware core and the
//! coil plant at the control tick ([`coil_log`]): that is the path a board
//! and `hil-sim serve` take, and it fixes the coil currents tick by tick.
//! The world is then stepped directly under the field of those currents at
//! several fidelities ([`replay`]): robot model level, integrator, time step
//! and field model. Each run is compared with a converged reference, the
//! same scene at the highest fidelity with a tiny step, itself checked
//! against half that step ([`compare`]). [`suite`] lists the runs of the
//! table; [`order`] measures each integrator's convergence order on the
//! unit's own equation.
//!
//! Replaying the recorded currents at the control tick reproduces
//! [`crate::sim::Simulator`] exactly (a test checks it bit for bit), so the
//! replay isolates the cost and error of the world from the firmware path,
//! whose own cost is measured separately.

pub mod clock;
pub mod coil_log;
pub mod compare;
pub mod floor;
pub mod order;
pub mod replay;
pub mod suite;
pub mod track;

pub use coil_log::CoilLog;
pub use compare::{Errors, Row};
pub use replay::{Fidelity, Outcome};
