//! The parameters of one kirigami unit, in SI units, with the study's values
//! as defaults.

use super::energy;

/// Young's modulus used by default (Pa).
///
/// The study prints 840 MPa, which makes every field within the coil limits
/// far too weak to switch the unit. The default is the calibration of
/// [`super::calibration`]: the geometric centre of the range of E in which
/// every field sequence the study demonstrates behaves as observed
/// (docs/robot-model.md explains the choice and its discrepancies).
/// A test recomputes the calibration and checks this value against it.
pub const DEFAULT_E_PA: f64 = 0.53e6;

/// Mass of the whole robot (kg) used for the default generalised inertia:
/// the study's 25 mm robot weighs 0.5 g (demonstration 6).
pub const ROBOT_MASS_KG: f64 = 0.5e-3;

/// Default damping ratio of the tilt-angle motion about State \[1\].
///
/// The study gives no damping; EVA foam and silicone are lossy, and the
/// unit is seen to snap open without ringing, so the default is critical
/// damping about the open state, where every snap the study shows lands
/// (see [`UnitParams::with_damping_ratio`]). The closed state, whose tilt
/// inertia the rows make seven times larger, is then underdamped (ζ ≈ 0.35);
/// critical damping there instead (2.9 times the damping) dissipates the
/// push's snap (docs/robot-model.md §4).
pub const DEFAULT_DAMPING_RATIO: f64 = 1.0;

/// Default stiffness of the end stops, as a multiple of the elastic
/// stiffness d²U/dθ² at State \[0\]: stiff enough that the largest in-plane
/// field of the rig presses the stop by a fraction of a degree.
pub const DEFAULT_CONTACT_FACTOR: f64 = 100.0;

/// Geometry, material, magnetic and dynamic parameters of one unit (SI units).
///
/// Lengths follow physics.md §2. [`Default`] gives the study's values with
/// the calibrated modulus [`DEFAULT_E_PA`]; every field can be changed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct UnitParams {
    /// Side beam length Le (m); the study lists 15 mm.
    pub le_m: f64,
    /// Facet side Lx (m); the study lists 14.6 mm.
    pub lx_m: f64,
    /// Hinge (slit) length Lc (m); the study lists 0.5 mm.
    pub lc_m: f64,
    /// Hinge width Lt (m), the bending thickness of a hinge; the study lists 0.5 mm.
    pub lt_m: f64,
    /// Unit height H (m), the sheet's extent normal to the bending plane; 6 mm.
    pub h_m: f64,
    /// Side beam width w (m), the in-plane bending depth; 4 mm.
    pub beam_width_m: f64,
    /// Young's modulus E (Pa); see [`DEFAULT_E_PA`].
    pub e_pa: f64,
    /// Poisson's ratio ν; 0.38.
    pub nu: f64,
    /// Magnetisation M of a disk (A/m); 1.10e5 A/m.
    pub m_a_per_m: f64,
    /// Volume V of a disk (m³); 0.79 cm³ as printed.
    pub v_m3: f64,
    /// Factor k in the beam end slope θe = arctan(k δ0 / Le). physics.md
    /// states k = 3 (equation 8); the beam shape (3) itself has slope
    /// 3 δ0 / (2 Le) at x = 0. The stated value is the default.
    pub theta_e_factor: f64,
    /// Viscous damping c of the tilt angle (N m s/rad).
    pub damping: f64,
    /// Inertia of the four facets spinning about their own centres (kg m²),
    /// m Lx² / 6 for a mass m in four uniform squares: the part of the tilt
    /// angle's generalised inertia that does not depend on θa (see
    /// [`UnitParams::tilt_inertia`]).
    pub inertia: f64,
    /// Mass (kg) that moves with the two rows of facets as the unit opens:
    /// the whole robot's, which is all in its facets. The rows move half the
    /// extension `2 Lx sin θa` each from the centre, so they add
    /// `mass Lx² cos² θa` to the tilt angle's inertia.
    pub mass_kg: f64,
    /// Stiffness of the end stops at θ = 0 and θ = 90° (N m/rad): the
    /// closed facets touch at 0, and the model is defined up to 90°.
    pub contact_stiffness: f64,
}

impl UnitParams {
    /// The study's geometry and magnets with modulus `e_pa`; damping,
    /// inertia and end stops derived from them as for [`Default`].
    pub fn with_modulus(e_pa: f64) -> Self {
        let p = UnitParams {
            le_m: 15e-3,
            lx_m: 14.6e-3,
            lc_m: 0.5e-3,
            lt_m: 0.5e-3,
            h_m: 6e-3,
            beam_width_m: 4e-3,
            e_pa,
            nu: 0.38,
            m_a_per_m: 1.10e5,
            v_m3: 0.79e-6,
            theta_e_factor: 3.0,
            damping: 0.0,
            inertia: 0.0,
            mass_kg: ROBOT_MASS_KG,
            contact_stiffness: 0.0,
        };
        p.with_derived_dynamics()
    }

    /// Recomputes the facets' inertia (for `mass_kg`), the end-stop
    /// stiffness ([`DEFAULT_CONTACT_FACTOR`]) and the damping
    /// ([`DEFAULT_DAMPING_RATIO`]) from the geometry, mass and modulus, as
    /// [`Default`] derives them. Call it after changing Lx, the mass, E or
    /// the hinges.
    pub fn with_derived_dynamics(mut self) -> Self {
        self.inertia = self.mass_kg * self.lx_m * self.lx_m / 6.0;
        self.contact_stiffness = DEFAULT_CONTACT_FACTOR * energy::d2energy(&self, 0.0);
        self.with_damping_ratio(DEFAULT_DAMPING_RATIO)
    }

    /// Sets the damping so that small motions about State \[1\] have damping
    /// ratio `zeta`: c = 2 ζ sqrt(I(θ1) d²U/dθ²(θ1)), I(θ1) the tilt inertia
    /// of the open unit. Where State \[1\] is no interior minimum (a unit
    /// that is not bistable, or whose open state sits on the 90° stop) the
    /// ratio is taken about θa = 0 instead, with I(0) and the curvature
    /// there: about 2.9 times the damping at the study's geometry, so the
    /// damping jumps as a parameter sweep crosses the edge of bistability.
    /// Call it after changing the stiffness, the mass or the inertia to keep
    /// the same ratio.
    pub fn with_damping_ratio(mut self, zeta: f64) -> Self {
        let at = super::landscape::open_minimum(&self).unwrap_or(0.0);
        let k = energy::d2energy(&self, at).max(0.0);
        self.damping = 2.0 * zeta * (self.tilt_inertia(at.cos()) * k).sqrt();
        self
    }

    /// The tilt angle's generalised inertia (kg m²) where cos θa = `cos`:
    /// the facets' spin and the rows' motion apart, `I + m Lx² cos² θa`
    /// (from the kinetic energy `½ I θa'² + ½ m (Δ'/2)²` of rows moving at
    /// ±Δ'/2 about the centre, Δ = 2 Lx sin θa). Seven times the facets'
    /// spin alone at State \[0\], 1.1 times at State \[1\].
    #[inline]
    pub fn tilt_inertia(&self, cos: f64) -> f64 {
        self.inertia + self.row_term() * cos * cos
    }

    /// `m Lx²` (kg m²): the rows' contribution to the tilt inertia at θa = 0.
    #[inline]
    pub fn row_term(&self) -> f64 {
        self.mass_kg * self.lx_m * self.lx_m
    }

    /// Magnetic moment of one disk, m = M V (A m²).
    pub fn disk_moment(&self) -> f64 {
        self.m_a_per_m * self.v_m3
    }

    /// Area moment of the side beam for in-plane bending, I = H w³ / 12 (m⁴).
    pub fn beam_area_moment(&self) -> f64 {
        self.h_m * self.beam_width_m.powi(3) / 12.0
    }

    /// Bending stiffness of a hinge, D = E Lt³ / (12 (1 − ν²)) (N m).
    pub fn hinge_rigidity(&self) -> f64 {
        self.e_pa * self.lt_m.powi(3) / (12.0 * (1.0 - self.nu * self.nu))
    }
}

impl Default for UnitParams {
    fn default() -> Self {
        UnitParams::with_modulus(DEFAULT_E_PA)
    }
}
