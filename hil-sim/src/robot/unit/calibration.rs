//! Calibration of the modulus E against the study's field sequences.
//!
//! Every term of U_total is proportional to E, so every switching field is
//! too: B(E) = B(E_ref) E / E_ref. The study's sequences ask two things of E:
//!
//! - **hold**: 10 mT (the field that rotates the robot) must switch neither
//!   state, even applied as a step to an undamped unit, the worst case. This
//!   bounds E from below: E ≥ E_ref · hold / min(step forward, step back).
//! - **switch**: 24 mT must switch both ways even when applied slowly (the
//!   study switches forward with +24 mT and back with −24 mT in the "L" path
//!   and the stent, and the 0 → ±30 mT ramps are slower still). This bounds
//!   E from above: E ≤ E_ref · switch / max(quasi-static forward, back).
//!
//! The calibrated E is the geometric centre of that interval, the value with
//! the same relative margin to both bounds. The study's other wording,
//! "forward near +24 mT", would need the forward threshold itself at 24 mT;
//! the model's back threshold is then about 1.5 times larger, beyond −24 mT
//! and beyond the y coil's 25 mT, so no E gives both (docs/robot-model.md).

use super::threshold::{quasi_static, step, NoThreshold};
use super::Unit;

/// Field that must not switch the unit (T): the study rotates it with 10 mT.
pub const HOLD_FIELD_T: f64 = 0.010;

/// Field that must switch the unit both ways (T).
pub const SWITCH_FIELD_T: f64 = 0.024;

/// The result of [`calibrate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// Smallest E at which the hold field switches nothing (Pa).
    pub e_min_pa: f64,
    /// Largest E at which the switch field switches both ways (Pa).
    pub e_max_pa: f64,
    /// The chosen E, √(e_min e_max) (Pa). Meaningful only if `feasible`.
    pub e_pa: f64,
    /// Whether an E satisfies both requirements (e_min ≤ e_max).
    pub feasible: bool,
    /// Quasi-static forward and back fields at the chosen E (T).
    pub quasi_static_t: [f64; 2],
    /// Undamped step forward and back fields at the chosen E (T).
    pub step_t: [f64; 2],
}

/// Calibrates E for `unit` (all its other parameters as given) so that
/// `hold_t` switches nothing and `switch_t` switches both ways along `dir`.
pub fn calibrate(
    unit: &Unit,
    dir: [f64; 2],
    hold_t: f64,
    switch_t: f64,
) -> Result<Calibration, NoThreshold> {
    let e_ref = unit.params.e_pa;
    let qs = quasi_static(unit, dir)?;
    let st = step(unit, dir)?;
    let e_min = e_ref * hold_t / st.forward_t.min(st.back_t);
    let e_max = e_ref * switch_t / qs.forward_t.max(qs.back_t);
    let e = (e_min * e_max).sqrt();
    let s = e / e_ref;
    Ok(Calibration {
        e_min_pa: e_min,
        e_max_pa: e_max,
        e_pa: e,
        feasible: e_min <= e_max,
        quasi_static_t: [qs.forward_t * s, qs.back_t * s],
        step_t: [st.forward_t * s, st.back_t * s],
    })
}

/// [`calibrate`] for the study's YS unit along body +Y with the study's
/// hold and switch fields.
pub fn study() -> Result<Calibration, NoThreshold> {
    calibrate(&Unit::ys(), [0.0, 1.0], HOLD_FIELD_T, SWITCH_FIELD_T)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::unit::params::{UnitParams, DEFAULT_E_PA};

    #[test]
    fn default_modulus_is_the_calibration() {
        let c = study().unwrap();
        assert!(c.feasible, "{c:?}");
        assert!((c.e_pa - DEFAULT_E_PA).abs() < 0.01 * DEFAULT_E_PA, "{c:?}");
        assert!(c.e_min_pa < DEFAULT_E_PA && DEFAULT_E_PA < c.e_max_pa);
    }

    #[test]
    fn calibration_does_not_depend_on_the_reference_modulus() {
        let mut u = Unit::ys();
        u.params = UnitParams::with_modulus(840e6);
        let a = calibrate(&u, [0.0, 1.0], HOLD_FIELD_T, SWITCH_FIELD_T).unwrap();
        let b = study().unwrap();
        assert!((a.e_pa - b.e_pa).abs() < 1e-9 * b.e_pa);
    }

    #[test]
    fn printed_modulus_needs_tesla_fields() {
        // 840 MPa as printed: the switching fields are three orders of
        // magnitude beyond the coils' 30 mT.
        let mut u = Unit::ys();
        u.params = UnitParams::with_modulus(840e6);
        let t = quasi_static(&u, [0.0, 1.0]).unwrap();
        assert!(t.forward_t > 1.0 && t.back_t > 1.0, "{t:?}");
    }

    #[test]
    fn forward_at_24_mt_and_back_within_the_coils_are_incompatible() {
        // The model cannot put the forward threshold at 24 mT (the study's
        // wording) and switch back with -24 mT: report, do not bend.
        let u = Unit::ys();
        let t = quasi_static(&u, [0.0, 1.0]).unwrap();
        let e_fwd_24 = u.params.e_pa * SWITCH_FIELD_T / t.forward_t;
        let back_then = t.back_t * e_fwd_24 / u.params.e_pa;
        // Beyond the y coil's 25 mT, so beyond the study's -24 mT too.
        assert!(back_then > 0.025, "{back_then}");
    }
}
