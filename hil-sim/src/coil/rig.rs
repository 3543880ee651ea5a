//! The three-axis rig: three coil pairs whose fields superimpose.

use helmsman_protocol::Axis;
use serde::{Deserialize, Serialize};

use super::pair::{Pair, PairError, Shape};
use super::plant::AxisPlant;
use super::vec3::{add, norm, scale, sub};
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

/// Supply of each default axis driver, V: a 60 V bus, the common rating of
/// 30 A PWM servo drives, leaves at least 40 % headroom over the voltage
/// that holds any axis at its field limit.
const DEFAULT_SUPPLY_V: f64 = 60.0;

/// One default pair: axis, mean radius (m) and winding. `docs/rig.md` gives
/// the reasoning behind each number.
struct Design {
    axis: Axis,
    radius_m: f64,
    winding: Winding,
}

/// The default rig, innermost pair first (y, x, z). Radii step by 60-65 mm
/// so that the windings' square sections clear each other (checked by a test).
const DEFAULT_DESIGN: [Design; 3] = [
    Design {
        axis: Axis::X,
        radius_m: 0.195,
        // 3.15 mm copper (IEC 60317 size), 15 x 15 turns.
        winding: Winding {
            turns: 225,
            copper_diameter_m: 3.15e-3,
            pitch_m: 3.35e-3,
        },
    },
    Design {
        axis: Axis::Y,
        radius_m: 0.135,
        // 2.5 mm copper, 14 x 14 turns.
        winding: Winding {
            turns: 196,
            copper_diameter_m: 2.5e-3,
            pitch_m: 2.7e-3,
        },
    },
    Design {
        axis: Axis::Z,
        radius_m: 0.260,
        // 3.15 mm copper, 14 x 14 turns.
        winding: Winding {
            turns: 196,
            copper_diameter_m: 3.15e-3,
            pitch_m: 3.35e-3,
        },
    },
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
    /// with `R` and `L` derived from their windings ([`Winding`]).
    fn default() -> Self {
        let axes = DEFAULT_DESIGN.each_ref().map(|d| {
            let r = d.radius_m;
            Pair {
                axis: d.axis,
                shape: Shape::Circular { radius_m: r },
                spacing_m: r,
                turns: d.winding.turns,
                center_m: [0.0; 3],
                r_ohm: d.winding.pair_resistance_ohm(r),
                l_h: d.winding.pair_inductance_h(r, r),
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

    /// The field per ampere of each axis at `point_m` (T/A, global frame):
    /// the field is linear in the currents, so `field_t` is
    /// `Σ_a I_a per_amp[a]`.
    pub fn per_amp(&self, point_m: [f64; 3], model: FieldModel) -> [[f64; 3]; 3] {
        // Each axis on its own: `field_t` of a unit current vector would
        // evaluate the exact field of the two idle axes too.
        let unit = |a: usize| match model {
            FieldModel::Uniform => scale(self.axes[a].normal(), self.t_per_a[a]),
            FieldModel::Exact => self.axes[a].field_t(1.0, point_m),
        };
        [unit(0), unit(1), unit(2)]
    }

    /// Worst relative deviation `|B(p) - B(c)| / |B(c)|` of one axis' exact
    /// field from its value at the rig centre `c`, over a grid of
    /// `samples`³ points filling the box of full extents `box_m` centred on
    /// `c` (`samples ≥ 2` includes the corners).
    pub fn worst_deviation(&self, axis: Axis, box_m: [f64; 3], samples: usize) -> f64 {
        let pair = self.pair(axis);
        let c = pair.center_m;
        let b0 = pair.field_t(1.0, c);
        let n0 = norm(b0);
        let samples = samples.max(2);
        let at = |k: usize, i: usize| c[k] + box_m[k] * (i as f64 / (samples - 1) as f64 - 0.5);
        let mut worst = 0.0f64;
        for i in 0..samples {
            for j in 0..samples {
                for l in 0..samples {
                    let b = pair.field_t(1.0, [at(0, i), at(1, j), at(2, l)]);
                    worst = worst.max(norm(sub(b, b0)) / n0);
                }
            }
        }
        worst
    }

    /// A fresh R-L plant per axis, in the order x, y, z.
    pub fn plants(&self) -> [AxisPlant; 3] {
        self.axes.each_ref().map(Pair::plant)
    }
}

#[cfg(test)]
mod tests;
