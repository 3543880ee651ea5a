//! Coil rig: geometry, field models and the R-L plant of each axis.
//!
//! - [`Rig`]: three coil [`Pair`]s (x, y, z) whose fields superimpose;
//!   [`Rig::default`] is the documented default rig (`docs/rig.md`).
//! - [`FieldModel`]: `Uniform` (centre field times current) or `Exact`
//!   (Biot-Savart of every filament: circular loops by Bulirsch's complete
//!   elliptic integral [`cel`], rectangular loops by closed-form segments).
//! - [`AxisPlant`]: `L dI/dt = V - R I` behind a voltage-limited driver,
//!   integrated exactly.
//!
//! - [`between::TickCurrents`]: the currents between control ticks, as the
//!   world sees them.
//!
//! Units are SI inside (m, A, T, ohm, H, V, s); the CLI speaks mm and mT.

pub mod between;
mod cel;
pub mod circular;
mod pair;
mod plant;
mod rig;
pub mod segment;
mod vec3;
pub mod winding;

pub use cel::cel;
pub use pair::{Pair, PairError, Shape};
pub use plant::AxisPlant;
pub use rig::{FieldModel, Rig, WORKSPACE_M};

/// Vacuum permeability, H/m (CODATA 2018; no longer exactly 4π·10⁻⁷ since
/// the 2019 SI, but the difference is below 10⁻⁹).
pub const MU0: f64 = 1.256_637_062_12e-6;
