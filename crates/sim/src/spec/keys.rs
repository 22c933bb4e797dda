//! Top-level keys of a TOML file made of several serde structs: which keys each struct reads
//! (from serde itself, so the list cannot drift from the struct), and the first key of a file
//! that none of them reads.

use serde::de::{self, DeserializeOwned, Visitor};

/// The field names serde reads for the struct `T` (the `fields` of its `deserialize_struct`).
/// Empty for a type that is not a struct.
///
/// ```
/// #[derive(serde::Deserialize)]
/// struct Run { sample_time: f64, steps: usize }
/// assert_eq!(sightline_sim::spec::struct_fields::<Run>(), ["sample_time", "steps"]);
/// ```
pub fn struct_fields<T: DeserializeOwned>() -> &'static [&'static str] {
    let mut probe = Probe(&[]);
    // The probe answers every request with an error after noting the field list.
    let _ = T::deserialize(&mut probe);
    probe.0
}

struct Probe(&'static [&'static str]);

#[derive(Debug)]
struct Stop;

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("field probe")
    }
}

impl std::error::Error for Stop {}

impl de::Error for Stop {
    fn custom<M: std::fmt::Display>(_: M) -> Self {
        Stop
    }
}

impl<'de> de::Deserializer<'de> for &mut Probe {
    type Error = Stop;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
        Err(Stop)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Stop> {
        self.0 = fields;
        Err(Stop)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

/// The first top-level key of TOML `text` (in document order) that is not in `known`, as one
/// line in serde's words with its position: `line L, column C: unknown field `k`, expected one
/// of `a`, `b`, …`. A syntax error is left to the real deserialisation (`Ok`).
///
/// ```
/// let known = ["sample_time", "steps"];
/// assert!(sightline_sim::spec::check_top_level_keys("steps = 3\n", &known).is_ok());
/// let err = sightline_sim::spec::check_top_level_keys("steps = 3\nstep = 4\n", &known)
///     .unwrap_err();
/// assert_eq!(err,
///     "line 2, column 1: unknown field `step`, expected one of `sample_time`, `steps`");
/// ```
pub fn check_top_level_keys(text: &str, known: &[&str]) -> Result<(), String> {
    let Ok(table) = toml::de::DeTable::parse(text) else {
        return Ok(());
    };
    let unknown = table
        .get_ref()
        .iter()
        .map(|(k, _)| k)
        .filter(|k| !known.contains(&k.get_ref().as_ref()))
        .min_by_key(|k| k.span().start);
    let Some(key) = unknown else {
        return Ok(());
    };
    let start = key.span().start.min(text.len());
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    let expected = match known {
        [] => "there are no fields".to_owned(),
        [one] => format!("expected `{one}`"),
        many => format!(
            "expected one of {}",
            many.iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    Err(format!(
        "line {line}, column {column}: unknown field `{}`, {expected}",
        key.get_ref()
    ))
}
