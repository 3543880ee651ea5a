//! From the robot's body frame to the global (coil) frame.
//!
//! The heading is the angle of the body X axis from the global x axis,
//! counter-clockwise seen from +z, so `global = R(heading) * body` in the
//! plane and z is unchanged. A per-axis waveform can only be rotated into
//! per-axis waveforms when each global axis receives one waveform, or two
//! with the same timing: true for every heading that is a multiple of
//! 90 deg, and for any heading when only one in-plane body axis is driven.

use helmsman_protocol::{Shape, Waveform};

/// `cos` and `sin` of `heading_deg`, exact for multiples of 90 deg so that a
/// quarter turn does not leave a 1e-17 trace of the other axis.
pub fn cos_sin(heading_deg: f64) -> (f64, f64) {
    let h = heading_deg.rem_euclid(360.0);
    match h {
        0.0 => (1.0, 0.0),
        90.0 => (0.0, 1.0),
        180.0 => (-1.0, 0.0),
        270.0 => (0.0, -1.0),
        _ => {
            let r = h.to_radians();
            (r.cos(), r.sin())
        }
    }
}

fn is_zero(w: &Waveform) -> bool {
    w.shape == Shape::Constant && w.offset_mt == 0.0
}

fn scale(w: &Waveform, k: f64) -> Waveform {
    Waveform {
        amplitude_mt: (w.amplitude_mt as f64 * k) as f32,
        offset_mt: (w.offset_mt as f64 * k) as f32,
        ..*w
    }
}

/// `ka * a + kb * b` as one waveform, or `None` when the two have different
/// shapes or timing and so do not sum to a waveform of the protocol.
pub fn mix(a: &Waveform, ka: f64, b: &Waveform, kb: f64) -> Option<Waveform> {
    let a_on = ka != 0.0 && !is_zero(a);
    let b_on = kb != 0.0 && !is_zero(b);
    match (a_on, b_on) {
        (false, false) => Some(Waveform::ZERO),
        (true, false) => Some(scale(a, ka)),
        (false, true) => Some(scale(b, kb)),
        (true, true) => {
            let same = a.shape == b.shape
                && a.frequency_hz == b.frequency_hz
                && a.phase_deg == b.phase_deg;
            same.then_some(Waveform {
                amplitude_mt: (a.amplitude_mt as f64 * ka + b.amplitude_mt as f64 * kb) as f32,
                offset_mt: (a.offset_mt as f64 * ka + b.offset_mt as f64 * kb) as f32,
                ..*a
            })
        }
    }
}

/// Whether body axis `body` (0 = X, 1 = Y) contributes to global axis
/// `global` (0 = x, 1 = y) at this heading, for pointing errors at the text.
pub fn contributes(heading_deg: f64, body: usize, global: usize) -> bool {
    let (c, s) = cos_sin(heading_deg);
    let k = match (global, body) {
        (0, 0) | (1, 1) => c,
        (0, 1) => -s,
        _ => s,
    };
    k != 0.0
}

/// Rotates body-frame in-plane waveforms `(bx, by)` into global `(x, y)`.
/// The error names the global axis that cannot be expressed.
pub fn to_global(
    heading_deg: f64,
    bx: &Waveform,
    by: &Waveform,
) -> Result<(Waveform, Waveform), usize> {
    let (c, s) = cos_sin(heading_deg);
    let x = mix(bx, c, by, -s).ok_or(0usize)?;
    let y = mix(bx, s, by, c).ok_or(1usize)?;
    Ok((x, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_turn_clockwise_puts_body_y_on_global_x() {
        // The "L" path: after a 90 deg clockwise turn (heading -90 deg) the
        // body Y axis lies along global +x.
        let by = Waveform::square(10.0, 2.0, 0.0);
        let (x, y) = to_global(-90.0, &Waveform::ZERO, &by).unwrap();
        assert_eq!(x, by);
        assert_eq!(y, Waveform::ZERO);
        let (x, y) = to_global(90.0, &Waveform::constant(3.0), &Waveform::ZERO).unwrap();
        assert_eq!((x, y), (Waveform::ZERO, Waveform::constant(3.0)));
    }

    #[test]
    fn oblique_headings_mix_only_compatible_waveforms() {
        let (x, y) = to_global(45.0, &Waveform::constant(10.0), &Waveform::constant(10.0)).unwrap();
        assert!(x.offset_mt.abs() < 1e-5);
        assert!((y.offset_mt - 14.142136).abs() < 1e-4);
        let err = to_global(
            30.0,
            &Waveform::square(5.0, 2.0, 0.0),
            &Waveform::sine(5.0, 2.0, 0.0),
        );
        assert_eq!(err, Err(0));
    }
}
