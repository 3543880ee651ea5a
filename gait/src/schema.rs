//! The TOML shape of a gait script, as serde reads it (before units are
//! parsed). Every value a user can get wrong is kept with its span so that an
//! error can point at it. `docs/gait-scripts.md` describes the format.
//!
//! Values are read as whatever TOML type they were written in ([`Raw`]) and
//! their types checked while compiling: a type error that serde reported
//! would end the reading at the first one and hide every other problem in
//! the file. Unknown keys are found the same way, by [`unknown_keys`] on a
//! second reading of the text, rather than by serde's `deny_unknown_fields`,
//! which would stop at the first one.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use toml::Spanned;

/// A value as written, of any TOML type, with its span.
pub type Raw = Spanned<toml::Value>;

/// A whole script file.
#[derive(Debug, Deserialize)]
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

/// A TOML value reduced to what finding unknown keys needs: the keys of its
/// tables, with their spans, and what is under them.
#[derive(Debug)]
pub enum Keys {
    /// A table (or inline table): its keys in the order of the text.
    Table(Vec<(Spanned<String>, Keys)>),
    /// An array (or array of tables).
    Array(Vec<Keys>),
    /// Anything else: a string, a number, a boolean, a date.
    Leaf,
}

impl<'de> Deserialize<'de> for Keys {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct KeysVisitor;

        impl<'de> Visitor<'de> for KeysVisitor {
            type Value = Keys;

            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("any TOML value")
            }

            fn visit_bool<E: de::Error>(self, _: bool) -> Result<Keys, E> {
                Ok(Keys::Leaf)
            }

            fn visit_i64<E: de::Error>(self, _: i64) -> Result<Keys, E> {
                Ok(Keys::Leaf)
            }

            fn visit_u64<E: de::Error>(self, _: u64) -> Result<Keys, E> {
                Ok(Keys::Leaf)
            }

            fn visit_f64<E: de::Error>(self, _: f64) -> Result<Keys, E> {
                Ok(Keys::Leaf)
            }

            fn visit_str<E: de::Error>(self, _: &str) -> Result<Keys, E> {
                Ok(Keys::Leaf)
            }

            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Keys, A::Error> {
                let mut items = Vec::new();
                while let Some(item) = seq.next_element()? {
                    items.push(item);
                }
                Ok(Keys::Array(items))
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Keys, A::Error> {
                let mut entries = Vec::new();
                loop {
                    // A date is handed over as a map whose one key has no
                    // span: it is a value, not a table with keys to check.
                    let Ok(key) = map.next_key::<Spanned<String>>() else {
                        return Ok(Keys::Leaf);
                    };
                    let Some(key) = key else { break };
                    let value = map.next_value()?;
                    entries.push((key, value));
                }
                Ok(Keys::Table(entries))
            }
        }

        deserializer.deserialize_any(KeysVisitor)
    }
}

/// Every key of `root` (a whole script read as [`Keys`]) that the script's
/// format does not have, with serde's own message for it (`unknown field
/// `bogus`, expected one of ...`), in the order of the text. Only tables the
/// format has are looked into; a value of the wrong type is left to the
/// reading into [`Script`], which reports it.
pub fn unknown_keys(root: &Keys) -> Vec<(Range<usize>, String)> {
    let mut out = Vec::new();
    let Keys::Table(top) = root else {
        return out;
    };
    let step = |entries: &[(Spanned<String>, Keys)], out: &mut Vec<_>| {
        check::<Step>(entries, out);
        for (key, value) in entries {
            if let ("x" | "y" | "z", Keys::Table(axis)) = (key.get_ref().as_str(), value) {
                check::<AxisTable>(axis, out);
            }
        }
    };
    check::<Script>(top, &mut out);
    for (key, value) in top {
        match (key.get_ref().as_str(), value) {
            ("step", steps) => tables(steps).for_each(|s| step(s, &mut out)),
            ("blocks", Keys::Table(blocks)) => {
                for (_, block) in blocks {
                    let Keys::Table(block) = block else { continue };
                    check::<Block>(block, &mut out);
                    for (key, segments) in block {
                        if key.get_ref() == "segment" {
                            tables(segments).for_each(|s| step(s, &mut out));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    out.sort_by_key(|(span, _)| span.start);
    out
}

/// The tables of an array of tables (those of its items that are tables).
fn tables(keys: &Keys) -> impl Iterator<Item = &[(Spanned<String>, Keys)]> {
    let items = match keys {
        Keys::Array(items) => &items[..],
        _ => &[],
    };
    items.iter().filter_map(|i| match i {
        Keys::Table(t) => Some(&t[..]),
        _ => None,
    })
}

/// Adds to `out` each of `entries`' keys that is not a field of `T`.
fn check<'de, T: Deserialize<'de>>(
    entries: &[(Spanned<String>, Keys)],
    out: &mut Vec<(Range<usize>, String)>,
) {
    let fields = fields_of::<T>();
    for (key, _) in entries {
        if !fields.contains(&key.get_ref().as_str()) {
            let message = <de::value::Error as de::Error>::unknown_field(key.get_ref(), fields);
            out.push((key.span(), message.to_string()));
        }
    }
}

/// The field names of a struct that derives `Deserialize`, in the order
/// they are declared: the list serde itself names in "expected one of", so
/// the two cannot drift apart.
fn fields_of<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
    /// A deserializer that only notes the fields it is asked for.
    struct Probe<'a>(&'a mut &'static [&'static str]);

    impl<'de> Deserializer<'de> for Probe<'_> {
        type Error = de::value::Error;

        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(de::Error::custom("not a struct"))
        }

        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = fields;
            Err(de::Error::custom("only the fields were wanted"))
        }

        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
            bytes byte_buf option unit unit_struct newtype_struct seq tuple
            tuple_struct map enum identifier ignored_any
        }
    }

    let mut fields: &'static [&'static str] = &[];
    // The probe always ends the reading with an error, once it has the list.
    let _ = T::deserialize(Probe(&mut fields));
    fields
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_are_those_serde_names() {
        assert_eq!(fields_of::<Block>(), ["segment"]);
        assert_eq!(
            fields_of::<Script>(),
            ["name", "description", "heading", "blocks", "step"]
        );
    }
}
