//! OpenCV FileStorage YAML: reading through `serde-saphyr` (after removing OpenCV's `%YAML:1.0`
//! directive) and writing in OpenCV's own layout.

use std::fmt::Write as _;

use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

use super::number::{number_token, parse_special_real};
use super::{FileStorage, MAX_DEPTH, MatNode, Node};
use crate::CameraError;

const FORMAT: &str = "OpenCV YAML";

/// Parses OpenCV YAML text; `file` labels errors.
pub(super) fn parse(text: &str, file: &str) -> Result<FileStorage, CameraError> {
    let perr = |message: String| CameraError::Parse {
        file: file.into(),
        format: FORMAT,
        message,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let body: &str = match text.split_once('\n') {
        Some((first, rest)) if first.trim_end().starts_with("%YAML:") => rest,
        None if text.trim_end().starts_with("%YAML:") => "",
        _ => text,
    };
    // Keep line numbers in parser messages aligned with the file: blank line for the directive.
    let owned;
    let body = if body.len() != text.len() {
        owned = format!("\n{body}");
        owned.as_str()
    } else {
        body
    };
    if body.trim().is_empty() || body.trim() == "---" {
        return Ok(FileStorage {
            source: file.into(),
            nodes: Vec::new(),
        });
    }
    // Nesting bounded at MAX_DEPTH: block nesting by the depth budget, flow nesting (`[[[…`)
    // by the parser's own limit, which it reports as "recursion limit exceeded".
    let mut options = serde_saphyr::Options::default();
    let mut budget = serde_saphyr::Budget::default();
    budget.max_depth = MAX_DEPTH;
    budget.flow_nesting_limit = MAX_DEPTH;
    options.budget = Some(budget);
    // OpenCV's reader has no booleans: `dt: n` is the element type `n`, not YAML 1.1's `false`
    // (fuzz finding `opencv_yaml/dt_n_read_as_false`). Only YAML 1.2's true/false are booleans.
    options.strict_booleans = true;
    let raw: Raw = serde_saphyr::from_str_with_options(body, options).map_err(|e| {
        let too_deep = matches!(
            &e,
            serde_saphyr::Error::Budget {
                breach: serde_saphyr::budget::BudgetBreach::Depth { .. },
                ..
            }
        ) || e.to_string().contains("recursion limit exceeded");
        if too_deep {
            CameraError::TooDeep {
                file: file.into(),
                format: FORMAT,
                limit: MAX_DEPTH,
                line: e.location().map_or(0, |l| l.line()),
            }
        } else {
            perr(first_line(&e.to_string()))
        }
    })?;
    let nodes = match raw.into_node() {
        Node::Map(m) => m,
        Node::Null => Vec::new(),
        other => {
            return Err(perr(format!(
                "top level must be a mapping, got {}",
                other.type_name()
            )));
        }
    };
    Ok(FileStorage {
        source: file.into(),
        nodes,
    })
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or("").trim().to_string()
}

/// OpenCV-style YAML (`%YAML:1.0`, `---`, `!!opencv-matrix`).
pub(super) fn write(fs: &FileStorage) -> String {
    let mut out = String::from("%YAML:1.0\n---\n");
    for (k, v) in &fs.nodes {
        yaml_entry(&mut out, 0, k, v);
    }
    out
}

fn yaml_scalar_string(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            // Outside YAML 1.2's printable set (§5.1), or a line break of YAML 1.1 (NEL, LS,
            // PS), or the BOM: written as an escape (§5.7), which the reader turns back into
            // the same character (fuzz finding `opencv_yaml/control_character_in_a_string`).
            c if needs_escape(c) => {
                let n = u32::from(c);
                let _ = if n <= 0xFF {
                    write!(out, "\\x{n:02X}")
                } else {
                    write!(out, "\\u{n:04X}")
                };
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Whether `c` must be escaped inside a double-quoted YAML scalar.
fn needs_escape(c: char) -> bool {
    c.is_control()
        || matches!(
            c,
            '\u{2028}' | '\u{2029}' | '\u{FEFF}' | '\u{FFFE}' | '\u{FFFF}'
        )
}

fn yaml_flow_numbers(out: &mut String, indent: usize, values: impl Iterator<Item = String>) {
    // OpenCV wraps flow sequences at ~70 columns with a continuation indent.
    out.push_str("[ ");
    let mut col = indent + 9;
    let mut first = true;
    for v in values {
        if !first {
            out.push(',');
            col += 2;
            if col + v.len() > 72 {
                out.push('\n');
                out.push_str(&" ".repeat(indent + 4));
                col = indent + 4;
            } else {
                out.push(' ');
            }
        }
        first = false;
        col += v.len();
        out.push_str(&v);
    }
    out.push_str(" ]\n");
}

fn yaml_entry(out: &mut String, indent: usize, key: &str, v: &Node) {
    let pad = " ".repeat(indent);
    let key = if key
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        && !key.is_empty()
    {
        key.to_string()
    } else {
        yaml_scalar_string(key)
    };
    match v {
        Node::Matrix(m) => {
            let _ = writeln!(out, "{pad}{key}: !!opencv-matrix");
            let _ = writeln!(out, "{pad}   rows: {}", m.rows);
            let _ = writeln!(out, "{pad}   cols: {}", m.cols);
            let _ = writeln!(out, "{pad}   dt: {}", m.dt);
            let _ = write!(out, "{pad}   data: ");
            yaml_flow_numbers(out, indent + 3, m.data_tokens());
        }
        Node::Seq(items) => {
            if items
                .iter()
                .all(|n| matches!(n, Node::Int(_) | Node::Real(_)))
                && !items.is_empty()
            {
                let _ = write!(out, "{pad}{key}: ");
                yaml_flow_numbers(out, indent, items.iter().filter_map(number_token));
            } else if items.is_empty() {
                let _ = writeln!(out, "{pad}{key}: []");
            } else {
                let _ = writeln!(out, "{pad}{key}:");
                for it in items {
                    yaml_seq_item(out, indent + 3, it);
                }
            }
        }
        Node::Map(m) => {
            if m.is_empty() {
                let _ = writeln!(out, "{pad}{key}: {{}}");
            } else {
                let _ = writeln!(out, "{pad}{key}:");
                for (k, v) in m {
                    yaml_entry(out, indent + 3, k, v);
                }
            }
        }
        scalar => {
            let _ = writeln!(out, "{pad}{key}: {}", yaml_scalar(scalar));
        }
    }
}

fn yaml_scalar(n: &Node) -> String {
    match n {
        Node::Str(s) => yaml_scalar_string(s),
        other => number_token(other).unwrap_or_default(),
    }
}

fn yaml_seq_item(out: &mut String, indent: usize, v: &Node) {
    let pad = " ".repeat(indent);
    match v {
        Node::Map(m) if !m.is_empty() => {
            // "- " then the first key on the same line, the rest aligned under it.
            let mut first = String::new();
            yaml_entry(&mut first, indent + 2, &m[0].0, &m[0].1);
            let _ = write!(out, "{pad}- {}", &first[indent + 2..]);
            for (k, v) in &m[1..] {
                yaml_entry(out, indent + 2, k, v);
            }
        }
        Node::Matrix(_) => {
            let mut tmp = String::new();
            yaml_entry(&mut tmp, indent + 2, "x", v);
            // "x: !!opencv-matrix" -> "- !!opencv-matrix"
            let rest = &tmp[indent + 2 + 3..];
            let _ = write!(out, "{pad}- {rest}");
        }
        Node::Seq(items) => {
            let _ = write!(out, "{pad}- ");
            if items
                .iter()
                .all(|n| matches!(n, Node::Int(_) | Node::Real(_) | Node::Str(_)))
            {
                let parts: Vec<String> = items.iter().map(yaml_scalar).collect();
                let _ = writeln!(out, "[ {} ]", parts.join(", "));
            } else {
                out.push('\n');
                for it in items {
                    yaml_seq_item(out, indent + 3, it);
                }
            }
        }
        Node::Map(_) => {
            let _ = writeln!(out, "{pad}- {{}}");
        }
        Node::Null => {
            let _ = writeln!(out, "{pad}- ~");
        }
        scalar => {
            let _ = writeln!(out, "{pad}- {}", yaml_scalar(scalar));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Reading: serde-saphyr into a raw tree, then matrices recognised by their keys.

enum Raw {
    Null,
    Bool(bool),
    Int(i64),
    Real(f64),
    Str(String),
    Seq(Vec<Raw>),
    Map(Vec<(String, Raw)>),
}

impl<'de> Deserialize<'de> for Raw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Raw, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Raw;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an OpenCV FileStorage value")
            }
            fn visit_unit<E>(self) -> Result<Raw, E> {
                Ok(Raw::Null)
            }
            fn visit_none<E>(self) -> Result<Raw, E> {
                Ok(Raw::Null)
            }
            fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Raw, D::Error> {
                Raw::deserialize(d)
            }
            fn visit_bool<E>(self, b: bool) -> Result<Raw, E> {
                Ok(Raw::Bool(b))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Raw, E> {
                Ok(Raw::Int(v))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Raw, E> {
                Ok(i64::try_from(v)
                    .map(Raw::Int)
                    .unwrap_or(Raw::Real(v as f64)))
            }
            fn visit_i128<E>(self, v: i128) -> Result<Raw, E> {
                Ok(i64::try_from(v)
                    .map(Raw::Int)
                    .unwrap_or(Raw::Real(v as f64)))
            }
            fn visit_u128<E>(self, v: u128) -> Result<Raw, E> {
                Ok(i64::try_from(v)
                    .map(Raw::Int)
                    .unwrap_or(Raw::Real(v as f64)))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Raw, E> {
                Ok(Raw::Real(v))
            }
            fn visit_str<E>(self, v: &str) -> Result<Raw, E> {
                Ok(Raw::Str(v.to_string()))
            }
            fn visit_string<E>(self, v: String) -> Result<Raw, E> {
                Ok(Raw::Str(v))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Raw, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element()? {
                    v.push(x);
                }
                Ok(Raw::Seq(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Raw, A::Error> {
                let mut v: Vec<(String, Raw)> = Vec::new();
                while let Some((k, x)) = a.next_entry::<KeyString, Raw>()? {
                    // Two keys of one text (`! a` and `!( a`: tags are dropped) are one key
                    // twice; kept, the writer wrote a file that does not parse (fuzz finding
                    // `opencv_yaml/duplicate_key_behind_tags`).
                    if v.iter().any(|(seen, _)| *seen == k.0) {
                        return Err(serde::de::Error::custom(format_args!(
                            "duplicate key `{}`",
                            k.0.escape_debug()
                        )));
                    }
                    v.push((k.0, x));
                }
                Ok(Raw::Map(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// A mapping key of any scalar type, kept as its text.
struct KeyString(String);

impl<'de> Deserialize<'de> for KeyString {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<KeyString, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = KeyString;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a scalar mapping key")
            }
            fn visit_str<E>(self, v: &str) -> Result<KeyString, E> {
                Ok(KeyString(v.to_string()))
            }
            fn visit_i64<E>(self, v: i64) -> Result<KeyString, E> {
                Ok(KeyString(v.to_string()))
            }
            fn visit_u64<E>(self, v: u64) -> Result<KeyString, E> {
                Ok(KeyString(v.to_string()))
            }
            fn visit_f64<E>(self, v: f64) -> Result<KeyString, E> {
                Ok(KeyString(v.to_string()))
            }
            fn visit_bool<E>(self, v: bool) -> Result<KeyString, E> {
                Ok(KeyString(v.to_string()))
            }
        }
        // As a string: a key keeps its text (`-0` and `-.0` are two keys, not the numbers 0
        // and -0 that print as `0` and `-0` and then collide: fuzz finding
        // `opencv_yaml/numeric_keys_kept_as_text`).
        d.deserialize_string(V)
    }
}

impl Raw {
    fn into_node(self) -> Node {
        match self {
            Raw::Null => Node::Null,
            Raw::Bool(b) => Node::Int(b as i64),
            Raw::Int(i) => Node::Int(i),
            Raw::Real(r) => Node::Real(r),
            Raw::Str(s) => Node::Str(s),
            Raw::Seq(s) => Node::Seq(s.into_iter().map(Raw::into_node).collect()),
            Raw::Map(m) => {
                if let Some(mat) = raw_matrix(&m) {
                    return Node::Matrix(mat);
                }
                Node::Map(m.into_iter().map(|(k, v)| (k, v.into_node())).collect())
            }
        }
    }
}

fn raw_matrix(m: &[(String, Raw)]) -> Option<MatNode> {
    if m.len() != 4 {
        return None;
    }
    let get = |k: &str| m.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let (Some(Raw::Int(rows)), Some(Raw::Int(cols)), Some(dt), Some(data)) =
        (get("rows"), get("cols"), get("dt"), get("data"))
    else {
        return None;
    };
    // A `dt` that YAML read as a number or as empty is still the matrix's type text (and then
    // refused as an unknown type, naming the key).
    let dt = match dt {
        Raw::Str(s) => s.clone(),
        Raw::Int(i) => i.to_string(),
        Raw::Bool(b) => b.to_string(),
        Raw::Null => String::new(),
        _ => return None,
    };
    if *rows < 0 || *cols < 0 {
        return None;
    }
    let data = match data {
        Raw::Seq(s) => s
            .iter()
            .map(|v| match v {
                Raw::Int(i) => Some(*i as f64),
                Raw::Real(r) => Some(*r),
                Raw::Str(s) => parse_special_real(s),
                _ => None,
            })
            .collect::<Option<Vec<f64>>>()?,
        Raw::Null => Vec::new(),
        _ => return None,
    };
    Some(MatNode {
        rows: *rows as usize,
        cols: *cols as usize,
        dt,
        data,
    })
}
