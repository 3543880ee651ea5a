//! The three-axis rig: three coil pairs whose fields superimpose.

use helmsman_protocol::Axis;
use serde::{Deserialize, Serialize};

use super::pair::{Pair, PairError, Shape};
use super::plant::AxisPlant;
use super::vec3::{add, scale};
use super::winding::Winding;

/// How the field at a point is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FieldModel {
    /// The centre field of each pair times its current, the same at every
    /// point: what a robot at the centre of the rig sees.
    Uniform,
    /// Biot-Savart of every coil's filament at the point: the gradients and
    /// the fall-off towards the workspace's edges included.
    #[default]
    Exact,
}

impl FieldModel {
    /// The model's name as the CLI and scene files spell it.
    pub fn name(self) -> &'static str {
        match self {
            FieldModel::Uniform => "uniform",
            FieldModel::Exact => "exact",
        }
    }
}

impl core::str::FromStr for FieldModel {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "uniform" => Ok(FieldModel::Uniform),
            "exact" => Ok(FieldModel::Exact),
            _ => Err(format!(
                "unknown field model {s:?} (expected \"exact\" or \"uniform\")"
            )),
        }
    }
}

/// The study's workspace, m: 120 x 80 x 40 mm centred on the rig's centre.
pub const WORKSPACE_M: [f64; 3] = [0.120, 0.080, 0.040];

/// The copper of every default coil: 1.6 mm bare wire (about AWG 14),
/// heavy-build enamel and layer packing give a 1.75 mm pitch.
const DEFAULT_WIRE_M: f64 = 1.6e-3;
/// Turn pitch of the default windings, m.
const DEFAULT_PITCH_M: f64 = 1.75e-3;
/// Supply of each default axis driver, V (a common 48 V bench supply).
const DEFAULT_SUPPLY_V: f64 = 48.0;

/// The default rig's pairs: axis, mean radius (m) and turns per coil.
/// `docs/rig.md` gives the reasoning behind each number.
const DEFAULT_PAIRS: [(Axis, f64, u32); 3] = [
    (Axis::X, 0.165, 355),
    (Axis::Y, 0.120, 245),
    (Axis::Z, 0.210, 285),
];

/// Three coil pairs, one per axis. The default is three nested circular
/// Helmholtz pairs sharing a centre.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    axes: [Pair; 3],
    /// Centre field per ampere of each pair, T/A, cached for the uniform model.
    t_per_a: [f64; 3],
}

impl Default for Rig {
    /// The default rig of `docs/rig.md`: nested circular Helmholtz pairs
    /// sized for the 120 x 80 x 40 mm workspace and the 30/25/15 mT limits,
    /// with `R` and `L` derived from their windings.
    fn default() -> Self {
        let axes = DEFAULT_PAIRS.map(|(axis, radius_m, turns)| {
            let winding = Winding {
                turns,
                copper_diameter_m: DEFAULT_WIRE_M,
                pitch_m: DEFAULT_PITCH_M,
            };
            Pair {
                axis,
                shape: Shape::Circular { radius_m },
                spacing_m: radius_m,
                turns,
                center_m: [0.0; 3],
                r_ohm: winding.pair_resistance_ohm(radius_m),
                l_h: winding.pair_inductance_h(radius_m, radius_m),
                v_supply_v: DEFAULT_SUPPLY_V,
            }
        });
        Self::new(axes).expect("the default rig is valid")
    }
}

impl Rig {
    /// A rig from three pairs, given in the order x, y, z.
    pub fn new(axes: [Pair; 3]) -> Result<Self, PairError> {
        for (index, (pair, want)) in axes.iter().zip(Axis::ALL).enumerate() {
            if pair.axis != want {
                return Err(PairError::AxisOrder {
                    index,
                    got: pair.axis,
                    want,
                });
            }
            pair.validate()?;
        }
        let t_per_a = axes.each_ref().map(Pair::t_per_a);
        Ok(Self { axes, t_per_a })
    }

    /// The pairs, in the order x, y, z.
    pub fn axes(&self) -> &[Pair; 3] {
        &self.axes
    }

    /// The pair of one axis.
    pub fn pair(&self, axis: Axis) -> &Pair {
        &self.axes[axis.index()]
    }

    /// Field at the centre of each pair per ampere, mT/A, in the order x, y, z.
    pub fn mt_per_a(&self) -> [f64; 3] {
        self.t_per_a.map(|t| 1e3 * t)
    }

    /// Currents that make the centre field `field_mt` (x, y, z), A.
    pub fn currents_for_mt(&self, field_mt: [f64; 3]) -> [f64; 3] {
        let k = self.mt_per_a();
        [field_mt[0] / k[0], field_mt[1] / k[1], field_mt[2] / k[2]]
    }

    /// Field in tesla at `point_m` (rig frame, m) for the pair currents
    /// `currents_a` (x, y, z; the current in each turn, A).
    pub fn field_t(&self, currents_a: [f64; 3], point_m: [f64; 3], model: FieldModel) -> [f64; 3] {
        self.axes.iter().zip(self.t_per_a).zip(currents_a).fold(
            [0.0; 3],
            |acc, ((pair, t_per_a), i)| {
                let b = match model {
                    FieldModel::Uniform => scale(pair.normal(), t_per_a * i),
                    FieldModel::Exact => pair.field_t(i, point_m),
                };
                add(acc, b)
            },
        )
    }

    /// A fresh R-L plant per axis, in the order x, y, z.
    pub fn plants(&self) -> [AxisPlant; 3] {
        self.axes.each_ref().map(Pair::plant)
    }
}
