//! OpenCV FileStorage XML: reading through `roxmltree` (with a depth bound) and writing in
//! OpenCV's own layout.

use std::fmt::Write as _;

use super::number::{number_token, parse_special_real};
use super::{FileStorage, MAX_DEPTH, MatNode, Node};
use crate::CameraError;

const FORMAT: &str = "OpenCV XML";

/// Parses OpenCV XML (`<opencv_storage>` root); `file` labels errors. A document type
/// declaration is refused (roxmltree's default, which also refuses entity bombs).
pub(super) fn parse(text: &str, file: &str) -> Result<FileStorage, CameraError> {
    let perr = |message: String| CameraError::Parse {
        file: file.into(),
        format: FORMAT,
        // roxmltree quotes the offending character as it is (a line break made a two-line
        // message: found by the `opencv_xml` fuzz target); escaped, it stays one line.
        message: sightline_io::escape_controls(&message),
    };
    let doc = roxmltree::Document::parse(text).map_err(|e| perr(e.to_string()))?;
    check_depth(&doc, file)?;
    let root = doc.root_element();
    if root.tag_name().name() != "opencv_storage" {
        return Err(perr(format!(
            "root element is <{}>, expected <opencv_storage>",
            root.tag_name().name()
        )));
    }
    let mut nodes = Vec::new();
    for child in root.children().filter(|c| c.is_element()) {
        nodes.push((
            child.tag_name().name().to_string(),
            xml_node(child).map_err(perr)?,
        ));
    }
    Ok(FileStorage {
        source: file.into(),
        nodes,
    })
}

/// Refuses elements nested deeper than [`MAX_DEPTH`] (counting `<opencv_storage>` as 1) before
/// the recursive reader sees them: one pass over the nodes in document order, where a parent
/// always comes before its children.
fn check_depth(doc: &roxmltree::Document, file: &str) -> Result<(), CameraError> {
    let mut element_depth = vec![0usize; doc.descendants().count() + 1];
    for node in doc.descendants().filter(|n| n.is_element()) {
        let d = node
            .parent_element()
            .map_or(0, |p| element_depth[p.id().get_usize()])
            + 1;
        element_depth[node.id().get_usize()] = d;
        if d > MAX_DEPTH {
            return Err(CameraError::TooDeep {
                file: file.into(),
                format: FORMAT,
                limit: MAX_DEPTH,
                line: u64::from(doc.text_pos_at(node.range().start).row),
            });
        }
    }
    Ok(())
}

/// OpenCV-style XML (`<?xml version="1.0"?>`, `<opencv_storage>`).
pub(super) fn write(fs: &FileStorage) -> String {
    let mut out = String::from("<?xml version=\"1.0\"?>\n<opencv_storage>\n");
    for (k, v) in &fs.nodes {
        xml_entry(&mut out, 0, k, v);
    }
    out.push_str("</opencv_storage>\n");
    out
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn xml_str_token(s: &str) -> String {
    // Inside XML text OpenCV quotes strings that would otherwise be split or read as numbers.
    let needs_quotes = s.is_empty()
        || s.chars().any(|c| c.is_whitespace() || c == '"')
        || s.parse::<f64>().is_ok()
        || s.starts_with('.');
    if needs_quotes {
        format!(
            "\"{}\"",
            xml_escape(&s.replace('\\', "\\\\").replace('"', "\\\""))
        )
    } else {
        xml_escape(s)
    }
}

fn xml_entry(out: &mut String, indent: usize, key: &str, v: &Node) {
    let pad = " ".repeat(indent);
    match v {
        Node::Matrix(m) => {
            let _ = writeln!(out, "{pad}<{key} type_id=\"opencv-matrix\">");
            let _ = writeln!(out, "{pad}  <rows>{}</rows>", m.rows);
            let _ = writeln!(out, "{pad}  <cols>{}</cols>", m.cols);
            let _ = writeln!(out, "{pad}  <dt>{}</dt>", m.dt);
            let _ = write!(out, "{pad}  <data>");
            for (i, x) in m.data_tokens().enumerate() {
                if i % 4 == 0 {
                    let _ = write!(out, "\n{pad}    ");
                } else {
                    out.push(' ');
                }
                out.push_str(&x);
            }
            let _ = writeln!(out, "</data></{key}>");
        }
        Node::Seq(items) => {
            if items
                .iter()
                .all(|n| matches!(n, Node::Int(_) | Node::Real(_) | Node::Str(_)))
            {
                let parts: Vec<String> = items
                    .iter()
                    .map(|n| match n {
                        Node::Str(s) => xml_str_token(s),
                        other => number_token(other).unwrap_or_default(),
                    })
                    .collect();
                let _ = writeln!(out, "{pad}<{key}>\n{pad}  {}</{key}>", parts.join(" "));
            } else {
                let _ = writeln!(out, "{pad}<{key}>");
                for it in items {
                    xml_entry(out, indent + 2, "_", it);
                }
                let _ = writeln!(out, "{pad}</{key}>");
            }
        }
        Node::Map(m) => {
            let _ = writeln!(out, "{pad}<{key}>");
            for (k, v) in m {
                xml_entry(out, indent + 2, k, v);
            }
            let _ = writeln!(out, "{pad}</{key}>");
        }
        Node::Str(s) => {
            let _ = writeln!(out, "{pad}<{key}>{}</{key}>", xml_str_token(s));
        }
        Node::Null => {
            let _ = writeln!(out, "{pad}<{key}></{key}>");
        }
        scalar => {
            let _ = writeln!(
                out,
                "{pad}<{key}>{}</{key}>",
                number_token(scalar).unwrap_or_default()
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Reading.

fn xml_node(el: roxmltree::Node) -> Result<Node, String> {
    let name = el.tag_name().name();
    if el.attribute("type_id") == Some("opencv-matrix") {
        let field = |f: &str| -> Result<String, String> {
            el.children()
                .find(|c| c.is_element() && c.tag_name().name() == f)
                .map(|c| c.text().unwrap_or("").trim().to_string())
                .ok_or_else(|| format!("<{name}>: opencv-matrix without <{f}>"))
        };
        let dim = |f: &str| -> Result<usize, String> {
            let v = field(f)?;
            v.parse()
                .map_err(|_| format!("<{name}>: <{f}> = {v:?} is not a non-negative integer"))
        };
        let (rows, cols) = (dim("rows")?, dim("cols")?);
        let dt = field("dt")?;
        let data = field("data")?
            .split_whitespace()
            .map(|t| {
                parse_xml_real(t).ok_or_else(|| format!("<{name}>: bad number {t:?} in <data>"))
            })
            .collect::<Result<Vec<f64>, String>>()?;
        return Ok(Node::Matrix(MatNode {
            rows,
            cols,
            dt,
            data,
        }));
    }
    let kids: Vec<roxmltree::Node> = el.children().filter(|c| c.is_element()).collect();
    if !kids.is_empty() {
        if kids.iter().all(|k| k.tag_name().name() == "_") {
            return kids
                .into_iter()
                .map(xml_node)
                .collect::<Result<Vec<_>, _>>()
                .map(Node::Seq);
        }
        let mut m = Vec::new();
        for k in kids {
            m.push((k.tag_name().name().to_string(), xml_node(k)?));
        }
        return Ok(Node::Map(m));
    }
    let text: String = el.children().filter_map(|c| c.text()).collect();
    let tokens = xml_tokens(&text).map_err(|e| format!("<{name}>: {e}"))?;
    Ok(match tokens.len() {
        0 => Node::Null,
        1 => tokens.into_iter().next().unwrap_or(Node::Null),
        _ => Node::Seq(tokens),
    })
}

fn parse_xml_real(t: &str) -> Option<f64> {
    parse_special_real(t).or_else(|| t.parse::<f64>().ok())
}

fn xml_tokens(text: &str) -> Result<Vec<Node>, String> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    loop {
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        let Some(&c) = chars.peek() else { break };
        if c == '"' {
            chars.next();
            let mut s = String::new();
            let mut closed = false;
            while let Some(ch) = chars.next() {
                match ch {
                    '\\' => match chars.next() {
                        Some('n') => s.push('\n'),
                        Some('t') => s.push('\t'),
                        Some(o) => s.push(o),
                        None => break,
                    },
                    '"' => {
                        closed = true;
                        break;
                    }
                    o => s.push(o),
                }
            }
            if !closed {
                return Err("unterminated string".into());
            }
            out.push(Node::Str(s));
        } else {
            let mut tok = String::new();
            while let Some(&ch) = chars.peek() {
                if ch.is_whitespace() {
                    break;
                }
                tok.push(ch);
                chars.next();
            }
            out.push(scalar_from_text(&tok));
        }
    }
    Ok(out)
}

fn scalar_from_text(t: &str) -> Node {
    if let Ok(i) = t.parse::<i64>() {
        return Node::Int(i);
    }
    if let Some(r) = parse_xml_real(t)
        && (t.chars().any(|c| c.is_ascii_digit()) || t.starts_with('.') || t.starts_with("-."))
    {
        return Node::Real(r);
    }
    Node::Str(t.to_string())
}

#[cfg(test)]
mod tests {
    #[test]
    fn fuzz_opencv_xml_error_quoting_a_line_break_is_one_line() {
        // Found by the `opencv_xml` fuzz target (fuzz/regressions/opencv_xml/): `<data/` then a
        // line break made roxmltree's message quote the line break itself. Expected: the rule
        // of every message (one line naming the file), the character escaped.
        let e = super::parse("<opencv_storage>\n<data/\n</opencv_storage>\n", "f.xml")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.xml: cannot parse OpenCV XML: expected '>' not '\\n' at 2:7"
        );
    }
}
