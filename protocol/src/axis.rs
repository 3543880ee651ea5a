//! The three coil axes and per-axis values.

use serde::{Deserialize, Serialize};

/// One coil axis of the rig. On the wire: `0` = x, `1` = y, `2` = z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Axis {
    /// The x coil pair.
    X,
    /// The y coil pair.
    Y,
    /// The z coil pair (out of the robot's plane).
    Z,
}

impl Axis {
    /// All axes in wire order, for iterating alongside `[T; 3]` values.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    /// The index of this axis in a `[T; 3]` array.
    pub const fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// This axis's value of a per-axis array (`values[self.index()]`,
    /// without an index that could be out of bounds).
    pub const fn of<T>(self, values: &[T; 3]) -> &T {
        match self {
            Axis::X => &values[0],
            Axis::Y => &values[1],
            Axis::Z => &values[2],
        }
    }

    /// The lower-case letter naming this axis (`"x"`, `"y"`, `"z"`).
    pub const fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

impl core::fmt::Display for Axis {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::format;

    #[test]
    fn axes_are_named_by_their_letter() {
        let names = Axis::ALL.map(Axis::name);
        assert_eq!(names, ["x", "y", "z"]);
        for axis in Axis::ALL {
            assert_eq!(format!("{axis}"), axis.name());
        }
    }
}
