//! One axis of the rig: a pair of identical coaxial coils in series.

use helmsman_protocol::Axis;
use serde::{Deserialize, Serialize};

use super::plant::AxisPlant;
use super::vec3::{add, dot, norm, scale, sub};
use super::{circular, segment};

/// Shape of each coil of a pair. Dimensions are of the filament that
/// stands for the winding (its mean turn).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum Shape {
    /// A circular coil.
    Circular {
        /// Mean radius of the winding, m.
        radius_m: f64,
    },
    /// A rectangular coil. The width runs along [`Pair::width_dir`], the
    /// height along [`Pair::height_dir`].
    Rectangular {
        /// Side along the width direction, m.
        width_m: f64,
        /// Side along the height direction, m.
        height_m: f64,
    },
}

/// Why a pair (or a rig) cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PairError {
    /// A length, resistance, inductance or voltage is not finite and positive.
    #[error("axis {axis}: {what} must be finite and positive, got {value}")]
    NotPositive {
        /// The axis of the pair.
        axis: Axis,
        /// The quantity.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A pair has no turns.
    #[error("axis {0}: a coil needs at least one turn")]
    NoTurns(Axis),
    /// The rig's pairs are not given in the order x, y, z.
    #[error("pair {index} is for axis {got}, expected {want}")]
    AxisOrder {
        /// Position in the list.
        index: usize,
        /// The axis found there.
        got: Axis,
        /// The axis expected there.
        want: Axis,
    },
}

/// A coil pair driving one axis: two identical coils at
/// `center_m ± spacing_m / 2 · normal`, in series, same current sense, so
/// that positive current makes a field along `+normal` between them.
///
/// Each coil is modelled as `turns` coincident filaments at its mean turn;
/// the current of the pair is the current in each turn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    /// The axis this pair drives; its normal is that axis' unit vector.
    pub axis: Axis,
    /// Shape and size of each coil.
    #[serde(flatten)]
    pub shape: Shape,
    /// Distance between the two coils' planes, m.
    pub spacing_m: f64,
    /// Turns per coil.
    pub turns: u32,
    /// Midpoint between the coils, m, in the rig frame.
    pub center_m: [f64; 3],
    /// Resistance of the two coils in series, ohm.
    pub r_ohm: f64,
    /// Inductance of the two coils in series (self and mutual), H.
    pub l_h: f64,
    /// Supply voltage of the axis' driver: it can apply `±v_supply_v`.
    pub v_supply_v: f64,
}

impl Pair {
    /// Checks that every dimension and electrical value is usable.
    pub fn validate(&self) -> Result<(), PairError> {
        let axis = self.axis;
        let positive = |what, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(PairError::NotPositive { axis, what, value })
            }
        };
        match self.shape {
            Shape::Circular { radius_m } => positive("radius", radius_m)?,
            Shape::Rectangular { width_m, height_m } => {
                positive("width", width_m)?;
                positive("height", height_m)?;
            }
        }
        positive("spacing", self.spacing_m)?;
        positive("resistance", self.r_ohm)?;
        positive("inductance", self.l_h)?;
        positive("supply voltage", self.v_supply_v)?;
        if self.center_m.iter().any(|c| !c.is_finite()) {
            return Err(PairError::NotPositive {
                axis,
                what: "centre coordinate (finite)",
                value: f64::NAN,
            });
        }
        if self.turns == 0 {
            return Err(PairError::NoTurns(axis));
        }
        Ok(())
    }

    /// Unit vector of the pair's axis.
    pub fn normal(&self) -> [f64; 3] {
        unit(self.axis.index())
    }

    /// Direction of a rectangular coil's width: the lower-numbered of the
    /// two other axes (x-pair: y, y-pair: x, z-pair: x).
    pub fn width_dir(&self) -> [f64; 3] {
        unit(if self.axis == Axis::X { 1 } else { 0 })
    }

    /// Direction of a rectangular coil's height: the higher-numbered of the
    /// two other axes (x-pair: z, y-pair: z, z-pair: y).
    pub fn height_dir(&self) -> [f64; 3] {
        unit(if self.axis == Axis::Z { 1 } else { 2 })
    }

    /// Centres of the two coils.
    pub fn coil_centers_m(&self) -> [[f64; 3]; 2] {
        let h = scale(self.normal(), 0.5 * self.spacing_m);
        [add(self.center_m, h), sub(self.center_m, h)]
    }

    /// Exact field in tesla of this pair at `point_m` (rig frame, m) for
    /// `current_a` in each turn.
    pub fn field_t(&self, current_a: f64, point_m: [f64; 3]) -> [f64; 3] {
        let ampere_turns = current_a * f64::from(self.turns);
        let n = self.normal();
        self.coil_centers_m().iter().fold([0.0; 3], |acc, &c| {
            let d = sub(point_m, c);
            let b = match self.shape {
                Shape::Circular { radius_m } => {
                    let z = dot(d, n);
                    let radial = sub(d, scale(n, z));
                    let r = norm(radial);
                    let (br, bz) = circular::field_rz(radius_m, ampere_turns, r, z);
                    let b_axial = scale(n, bz);
                    if r == 0.0 {
                        b_axial
                    } else {
                        add(b_axial, scale(radial, br / r))
                    }
                }
                Shape::Rectangular { width_m, height_m } => {
                    let corners = self.rectangle_corners(c, width_m, height_m);
                    segment::polygon_field(&corners, ampere_turns, point_m)
                }
            };
            add(acc, b)
        })
    }

    /// Corners of one rectangular coil centred at `c`, ordered so that the
    /// current circulates counter-clockwise about the normal.
    pub(crate) fn rectangle_corners(
        &self,
        c: [f64; 3],
        width_m: f64,
        height_m: f64,
    ) -> [[f64; 3]; 4] {
        let u = scale(self.width_dir(), 0.5 * width_m);
        let v = scale(self.height_dir(), 0.5 * height_m);
        let at = |su: f64, sv: f64| add(c, add(scale(u, su), scale(v, sv)));
        // (u, v, normal) is right-handed for the x and z pairs, left-handed
        // for the y pair (x, z, y): there the corners run the other way.
        let right_handed = self.axis != Axis::Y;
        if right_handed {
            [at(1.0, 1.0), at(-1.0, 1.0), at(-1.0, -1.0), at(1.0, -1.0)]
        } else {
            [at(1.0, 1.0), at(1.0, -1.0), at(-1.0, -1.0), at(-1.0, 1.0)]
        }
    }

    /// Field along the normal at the pair's centre per ampere, T/A.
    pub fn t_per_a(&self) -> f64 {
        dot(self.field_t(1.0, self.center_m), self.normal())
    }

    /// Field at the centre per ampere, mT/A.
    pub fn mt_per_a(&self) -> f64 {
        1e3 * self.t_per_a()
    }

    /// Electrical time constant `L / R`, s.
    pub fn tau_s(&self) -> f64 {
        self.l_h / self.r_ohm
    }

    /// Current for a centre field of `mt` millitesla, A.
    pub fn current_for_mt(&self, mt: f64) -> f64 {
        mt / self.mt_per_a()
    }

    /// A fresh R-L plant for this pair's electrical values, at zero current.
    pub fn plant(&self) -> AxisPlant {
        AxisPlant::new(self.r_ohm, self.l_h, self.v_supply_v)
    }
}

fn unit(i: usize) -> [f64; 3] {
    let mut u = [0.0; 3];
    u[i] = 1.0;
    u
}
