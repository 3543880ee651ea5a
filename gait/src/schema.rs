//! The TOML shape of a gait script, as serde reads it (before units are
//! parsed). Every value a user can get wrong is kept with its span so that an
//! error can point at it. `docs/gait-scripts.md` describes the format.
//!
//! Values are read as whatever TOML type they were written in ([`Raw`]) and
//! their types checked while compiling: a type error that serde reported
//! would end the reading at the first one and hide every other problem in
//! the file.

use std::collections::BTreeMap;

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use toml::Spanned;

/// A value as written, of any TOML type, with its span.
pub type Raw = Spanned<toml::Value>;

/// A whole script file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Script {
    /// Short name of the gait.
    pub name: Option<Raw>,
    /// What the gait does.
    pub description: Option<Raw>,
    /// The robot's heading at the start: angle of its body X axis from the
    /// global x axis, counter-clockwise seen from +z.
    pub heading: Option<Raw>,
    /// Named blocks of segments, referenced by steps.
    #[serde(default)]
    pub blocks: BTreeMap<String, Block>,
    /// The program, in order.
    #[serde(default)]
    pub step: Vec<Spanned<Step>>,
}

/// A named, reusable list of segments.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Block {
    /// The block's segments, in order.
    pub segment: Vec<Spanned<Step>>,
}

/// One entry of the program (or of a block): a segment, or, in the program
/// only, a reference to a block.
///
/// One flat struct rather than a flattened pair: serde's `flatten` buffers
/// values and would lose the spans that errors point at.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Plays the named block instead of an inline segment.
    pub block: Option<Raw>,
    /// Sets the robot's heading from this step on (see [`Script::heading`]).
    pub heading: Option<Raw>,
    /// Plays of the step (the block, or the segment).
    pub repeat: Option<Raw>,
    /// A name shown while the segment runs.
    pub label: Option<Raw>,
    /// Length of one play.
    pub duration: Option<Raw>,
    /// `"global"` (default) or `"body"`: the frame `x` and `y` are given in.
    pub frame: Option<Raw>,
    /// Field on x (global) or along the body X axis.
    pub x: Option<Spanned<AxisSpec>>,
    /// Field on y (global) or along the body Y axis.
    pub y: Option<Spanned<AxisSpec>>,
    /// Field on z (the same in both frames).
    pub z: Option<Spanned<AxisSpec>>,
}

/// One axis's waveform as written: a constant string or a table.
#[derive(Debug)]
pub enum AxisSpec {
    /// `x = "24 mT"`.
    Constant(String),
    /// `x = { square = "10 mT", frequency = "2 Hz" }` and the like.
    Table(Box<AxisTable>),
    /// Neither (a bare number, a boolean, an array): what to say about it,
    /// reported with the script's other problems.
    Invalid(String),
}

/// The table form of an axis's waveform. Exactly one of `constant`,
/// `square`, `sine` or `from`/`to` says what it is.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisTable {
    /// A constant field.
    pub constant: Option<Raw>,
    /// A square wave of this amplitude.
    pub square: Option<Raw>,
    /// A sine of this amplitude.
    pub sine: Option<Raw>,
    /// Start of a linear ramp.
    pub from: Option<Raw>,
    /// End of a linear ramp.
    pub to: Option<Raw>,
    /// Length of the ramp (default: the segment's duration).
    pub over: Option<Raw>,
    /// Frequency of a square wave or sine.
    pub frequency: Option<Raw>,
    /// Phase of a square wave or sine.
    pub phase: Option<Raw>,
    /// Offset added to a square wave or sine.
    pub offset: Option<Raw>,
    /// Duty cycle of a square wave, a fraction in (0, 1).
    pub duty: Option<Raw>,
}

impl<'de> Deserialize<'de> for AxisSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct AxisVisitor;

        impl<'de> Visitor<'de> for AxisVisitor {
            type Value = AxisSpec;

            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a field with its unit (\"24 mT\") or a waveform table")
            }

            fn visit_str<E: de::Error>(self, v: &str) -> Result<AxisSpec, E> {
                Ok(AxisSpec::Constant(v.to_owned()))
            }

            fn visit_i64<E: de::Error>(self, v: i64) -> Result<AxisSpec, E> {
                Ok(AxisSpec::Invalid(format!(
                    "{v} has no unit; write it as a string, e.g. \"{v} mT\""
                )))
            }

            fn visit_u64<E: de::Error>(self, v: u64) -> Result<AxisSpec, E> {
                self.visit_i64(v.min(i64::MAX as u64) as i64)
            }

            fn visit_f64<E: de::Error>(self, v: f64) -> Result<AxisSpec, E> {
                Ok(AxisSpec::Invalid(format!(
                    "{v} has no unit; write it as a string, e.g. \"{v} mT\""
                )))
            }

            fn visit_bool<E: de::Error>(self, v: bool) -> Result<AxisSpec, E> {
                Ok(AxisSpec::Invalid(format!(
                    "`{v}` is not a field; write a field with its unit (\"24 mT\") or a waveform table"
                )))
            }

            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<AxisSpec, A::Error> {
                while seq.next_element::<de::IgnoredAny>()?.is_some() {}
                Ok(AxisSpec::Invalid(
                    "an array is not a field; write a field with its unit (\"24 mT\") or a waveform table"
                        .into(),
                ))
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<AxisSpec, A::Error> {
                // Going through the map access keeps toml's own deserializer
                // underneath, so the spans of the table's values survive.
                AxisTable::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(|t| AxisSpec::Table(Box::new(t)))
            }
        }

        deserializer.deserialize_any(AxisVisitor)
    }
}
