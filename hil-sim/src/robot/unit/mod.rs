//! One kirigami unit of the study: elastic energy, the magnetic torque on
//! its four disks, and its internal (tilt-angle) dynamics.
//!
//! The unit has one internal coordinate, the facets' tilt angle θa (0 =
//! closed, State \[0\]). [`Unit`] bundles the parameters and the
//! magnetisation and answers everything the world model needs: energy and
//! its slope, the generalised force of a body-frame field, the disks'
//! moments and torques, the stationary points of the energy and the
//! switching fields. [`dynamics`] integrates
//! I θa'' = −dU/dθa − c θa' + Q(θa, B) + Q_ext with [`crate::integrate`] and
//! reports snap-through as an event.
//!
//! docs/robot-model.md derives the forms used and explains the calibration
//! of the modulus.

pub mod calibration;
pub mod dynamics;
pub mod energy;
pub mod landscape;
pub mod magnet;
pub mod params;
mod solve;
pub mod threshold;

pub use dynamics::{Phase, PhaseTracker, Snap, UnitOde, UnitState};
pub use energy::Energy;
pub use landscape::Kind;
pub use magnet::Magnetisation;
pub use params::UnitParams;
pub use threshold::Thresholds;

/// One kirigami unit: its parameters and the magnetisation of its disks.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Unit {
    /// Geometry, material, magnets, damping and inertia.
    pub params: UnitParams,
    /// Direction of each disk's magnetisation at θa = 0.
    pub magnetisation: Magnetisation,
}

impl Unit {
    /// A unit with the default parameters and the YS arrangement.
    pub fn ys() -> Self {
        Unit {
            params: UnitParams::default(),
            magnetisation: Magnetisation::ys(),
        }
    }

    /// A unit with the default parameters and the XS arrangement.
    pub fn xs() -> Self {
        Unit {
            params: UnitParams::default(),
            magnetisation: Magnetisation::xs(),
        }
    }

    /// The energy terms at tilt `theta_a` (rad).
    pub fn energy(&self, theta_a: f64) -> Energy {
        energy::energy(&self.params, theta_a)
    }

    /// dU_total/dθa (N m/rad), analytic.
    pub fn denergy(&self, theta_a: f64) -> f64 {
        energy::denergy(&self.params, theta_a)
    }

    /// d²U_total/dθa² (N m/rad²), analytic.
    pub fn d2energy(&self, theta_a: f64) -> f64 {
        energy::d2energy(&self.params, theta_a)
    }

    /// Generalised force Q on θa (N m) from an in-plane body-frame field (T).
    pub fn magnetic_force(&self, theta_a: f64, b_body_t: [f64; 2]) -> f64 {
        magnet::generalised_force(
            &self.magnetisation,
            self.params.disk_moment(),
            theta_a,
            b_body_t,
        )
    }

    /// dQ/dθa (N m/rad) for a body-frame field (T).
    pub fn dmagnetic_force(&self, theta_a: f64, b_body_t: [f64; 2]) -> f64 {
        magnet::dforce(
            &self.magnetisation,
            self.params.disk_moment(),
            theta_a,
            b_body_t,
        )
    }

    /// Body-frame net magnetic moment (A m²).
    pub fn net_moment(&self, theta_a: f64) -> [f64; 2] {
        magnet::net_moment(&self.magnetisation, self.params.disk_moment(), theta_a)
    }

    /// [`Unit::net_moment`] from the sine and cosine of θa.
    pub fn net_moment_sc(&self, (sin, cos): (f64, f64)) -> [f64; 2] {
        magnet::net_moment_sc(&self.magnetisation, self.params.disk_moment(), sin, cos)
    }

    /// Body-frame moment of each disk (A m²).
    pub fn disk_moments(&self, theta_a: f64) -> [[f64; 2]; 4] {
        magnet::disk_moments(&self.magnetisation, self.params.disk_moment(), theta_a)
    }

    /// Body-frame torque vector on each disk (N m) from a body-frame field (T).
    pub fn disk_torques(&self, theta_a: f64, b_body_t: [f64; 3]) -> [[f64; 3]; 4] {
        magnet::disk_torques(
            &self.magnetisation,
            self.params.disk_moment(),
            theta_a,
            b_body_t,
        )
    }

    /// The unit's extension Δ = 2 Lx sin θa (m), as in the strain (1).
    pub fn extension(&self, theta_a: f64) -> f64 {
        self.extension_of_sin(theta_a.sin())
    }

    /// [`Unit::extension`] from sin θa.
    pub fn extension_of_sin(&self, sin: f64) -> f64 {
        2.0 * self.params.lx_m * sin
    }

    /// Distance between the centres of the two rows of facets along the
    /// extension (m): one facet side closed, plus the extension as the
    /// unit opens (each row moves half of it from the centre).
    pub fn row_spacing(&self, theta_a: f64) -> f64 {
        self.row_spacing_of_sin(theta_a.sin())
    }

    /// [`Unit::row_spacing`] from sin θa.
    pub fn row_spacing_of_sin(&self, sin: f64) -> f64 {
        self.params.lx_m + self.extension_of_sin(sin)
    }

    /// Axial strain (1), ε = 2 Lx sin θa / L, with L = 2 Lx the length of the
    /// closed unit across its two facets (the slits between them are
    /// neglected, as the study's rigid-facet model does), so ε = sin θa.
    pub fn strain(&self, theta_a: f64) -> f64 {
        self.extension(theta_a) / (2.0 * self.params.lx_m)
    }

    /// Side-beam deflection δ0 = Lx (sin θa + cos θa − 1) (m).
    pub fn beam_deflection(&self, theta_a: f64) -> f64 {
        self.params.lx_m * (theta_a.sin() + theta_a.cos() - 1.0)
    }

    /// Stationary points of U_total in [0, 90°] (rad, kind), ascending.
    pub fn stationary_points(&self) -> Vec<(f64, Kind)> {
        landscape::stationary_points(&self.params)
    }

    /// Whether the unit has two stable states.
    pub fn is_bistable(&self) -> bool {
        landscape::is_bistable(&self.params)
    }

    /// The zero-field energy barrier between the states (rad), if bistable.
    pub fn barrier(&self) -> Option<f64> {
        landscape::barrier(&self.params)
    }

    /// The tilt angle of State \[1\] (rad), if it is an interior minimum.
    pub fn open_angle(&self) -> Option<f64> {
        landscape::open_minimum(&self.params)
    }

    /// Effective modulus of State \[1\] over State \[0\], if bistable.
    pub fn stiffness_ratio(&self) -> Option<f64> {
        landscape::stiffness_ratio(&self.params)
    }

    /// Quasi-static switching fields along body direction `dir` (unit vector).
    pub fn switching_fields(&self, dir: [f64; 2]) -> Result<Thresholds, threshold::NoThreshold> {
        threshold::quasi_static(self, dir)
    }
}
