//! Clipping to a symmetric bound on the tick's path.

/// `x` clipped to `±limit` (`limit` >= 0); NaN stays NaN, as with `clamp`,
/// which also checks its bounds' order on every call.
pub(crate) fn clip(x: f32, limit: f32) -> f32 {
    if x > limit {
        limit
    } else if x < -limit {
        -limit
    } else {
        x
    }
}
