//! OpenCV `FileStorage` files: YAML (`%YAML:1.0` / `%YAML 1.2`, `!!opencv-matrix`) and XML
//! (`<opencv_storage>`, `type_id="opencv-matrix"`), read and write.
//!
//! The model is an ordered map of named [`Node`]s. Reading YAML goes through `serde-saphyr` after
//! one documented pre-processing step: OpenCV 3/4 start their files with the non-standard
//! directive `%YAML:1.0` (a colon instead of a space) which strict YAML parsers reject, so a first
//! line of the form `%YAML:x.y` is removed before parsing (`%YAML 1.2`, as OpenCV 5 writes, is
//! valid YAML and kept). The `!!opencv-matrix` tag is not needed to recognise a matrix: a mapping
//! with exactly the keys `rows`, `cols`, `dt`, `data` is one. XML is read with `roxmltree`.
//!
//! The writers are hand-written in OpenCV's own layout (`%YAML:1.0` + `---`, three-space
//! indentation, numbers as C's `%.16e`, integer-valued reals as `1.`), so `cv2.FileStorage`
//! (checked with OpenCV 5.1.0) reads them back bit-exactly; [`FileStorage::write`] is atomic
//! (temporary file in the same directory + rename).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::DMatrix;
use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

use crate::CameraError;

/// A matrix node (`!!opencv-matrix` / `type_id="opencv-matrix"`): row-major data as `f64`.
#[derive(Debug, Clone, PartialEq)]
pub struct MatNode {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// OpenCV element type code: `u` (8U), `c` (8S), `w` (16U), `s` (16S), `i` (32S), `f` (32F),
    /// `d` (64F), optionally with a channel count prefix (e.g. `3d`). Written as given.
    pub dt: String,
    /// `rows × cols × channels` values, row-major.
    pub data: Vec<f64>,
}

/// One value in a [`FileStorage`].
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// An integer.
    Int(i64),
    /// A real number.
    Real(f64),
    /// A string.
    Str(String),
    /// A matrix.
    Matrix(MatNode),
    /// A sequence.
    Seq(Vec<Node>),
    /// A nested mapping, in file order.
    Map(Vec<(String, Node)>),
    /// An empty value (`~`, `null` or an empty XML element).
    Null,
}

impl Node {
    /// A short name of the node's type, for error messages.
    pub fn type_name(&self) -> String {
        match self {
            Node::Int(v) => format!("integer {v}"),
            Node::Real(v) => format!("real {v}"),
            Node::Str(s) => format!("string {s:?}"),
            Node::Matrix(m) => format!("{}x{} matrix", m.rows, m.cols),
            Node::Seq(s) => format!("sequence of {}", s.len()),
            Node::Map(_) => "mapping".to_string(),
            Node::Null => "empty value".to_string(),
        }
    }

    /// The value as a real (integers convert).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Node::Int(v) => Some(*v as f64),
            Node::Real(v) => Some(*v),
            _ => None,
        }
    }

    /// The value as an integer (reals with an integral value convert).
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Node::Int(v) => Some(*v),
            Node::Real(v) if v.fract() == 0.0 && v.abs() < 9.0e15 => Some(*v as i64),
            _ => None,
        }
    }

    /// Looks `key` up in a mapping node.
    pub fn get(&self, key: &str) -> Option<&Node> {
        match self {
            Node::Map(m) => m.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
}

/// An OpenCV `FileStorage` document: an ordered map of top-level nodes.
///
/// `source` names the file (or `<string>`) and labels every error.
///
/// ```
/// use sightline_camera::FileStorage;
/// use nalgebra::DMatrix;
/// let mut fs = FileStorage::new();
/// fs.set_int("image_width", 640);
/// fs.set_matrix("T", &DMatrix::from_row_slice(3, 1, &[-0.0832, 0.0009, 0.0004]));
/// let yaml = fs.to_yaml_string();
/// assert!(yaml.starts_with("%YAML:1.0\n---\n"));
/// let back = FileStorage::from_yaml_str(&yaml).unwrap();
/// assert_eq!(back.matrix("T").unwrap(), fs.matrix("T").unwrap()); // bit-exact round trip
/// let xml = FileStorage::from_xml_str(&fs.to_xml_string()).unwrap();
/// assert_eq!(xml.int("image_width").unwrap(), 640);
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FileStorage {
    /// Where it came from (a path, or `<string>`); used in error messages.
    pub source: String,
    /// The top-level nodes in file order.
    pub nodes: Vec<(String, Node)>,
}

impl FileStorage {
    /// An empty document (source `<new>`).
    pub fn new() -> Self {
        FileStorage {
            source: "<new>".to_string(),
            nodes: Vec::new(),
        }
    }

    /// Reads a file. Like OpenCV's `FileStorage`, the content decides when it is unambiguous:
    /// text starting with `<?xml` or `<opencv_storage` is XML and text starting with `%YAML` is
    /// YAML, whatever the extension. Otherwise the extension: `.xml` → XML, anything else
    /// (`.yml`, `.yaml`, ...) → YAML (case-insensitive).
    pub fn read(path: &Path) -> Result<Self, CameraError> {
        let text = std::fs::read_to_string(path).map_err(|e| CameraError::io(path, e))?;
        let name = path.display().to_string();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let head = text.trim_start_matches('\u{feff}').trim_start();
        let xml = head.starts_with("<?xml") || head.starts_with("<opencv_storage");
        let yaml = head.starts_with("%YAML");
        let mut fs = match ext.as_deref() {
            _ if xml => Self::from_xml_str(&text),
            _ if yaml => Self::from_yaml_str(&text),
            Some("xml") => Self::from_xml_str(&text),
            _ if head.starts_with('<') => Self::from_xml_str(&text),
            _ => Self::from_yaml_str(&text),
        }
        .map_err(|e| relabel(e, &name))?;
        fs.source = name;
        Ok(fs)
    }

    /// Parses OpenCV YAML (see the module docs for the `%YAML:1.0` pre-processing).
    pub fn from_yaml_str(text: &str) -> Result<Self, CameraError> {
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
                source: "<string>".into(),
                nodes: Vec::new(),
            });
        }
        let raw: Raw = serde_saphyr::from_str(body).map_err(|e| CameraError::Parse {
            file: "<string>".into(),
            format: "OpenCV YAML",
            message: first_line(&e.to_string()),
        })?;
        let nodes = match raw.into_node() {
            Node::Map(m) => m,
            Node::Null => Vec::new(),
            other => {
                return Err(CameraError::Parse {
                    file: "<string>".into(),
                    format: "OpenCV YAML",
                    message: format!("top level must be a mapping, got {}", other.type_name()),
                });
            }
        };
        Ok(FileStorage {
            source: "<string>".into(),
            nodes,
        })
    }

    /// Parses OpenCV XML (`<opencv_storage>` root).
    pub fn from_xml_str(text: &str) -> Result<Self, CameraError> {
        let perr = |message: String| CameraError::Parse {
            file: "<string>".into(),
            format: "OpenCV XML",
            message,
        };
        let doc = roxmltree::Document::parse(text).map_err(|e| perr(e.to_string()))?;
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
            source: "<string>".into(),
            nodes,
        })
    }

    /// The node under a top-level key.
    pub fn get(&self, key: &str) -> Option<&Node> {
        self.nodes.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// True if the key is present.
    pub fn contains(&self, key: &str) -> bool {
        self.get(key).is_some()
    }

    fn require(&self, key: &str) -> Result<&Node, CameraError> {
        self.get(key).ok_or_else(|| CameraError::MissingKey {
            file: self.source.clone(),
            key: key.to_string(),
        })
    }

    fn wrong_type(&self, key: &str, expected: &str, got: &Node) -> CameraError {
        CameraError::WrongType {
            file: self.source.clone(),
            key: key.to_string(),
            expected: expected.to_string(),
            got: got.type_name(),
        }
    }

    /// A matrix node as a `DMatrix<f64>` (multi-channel data is returned as `rows × (cols·ch)`).
    /// Errors: missing key, not a matrix, data length ≠ rows × cols × channels.
    pub fn matrix(&self, key: &str) -> Result<DMatrix<f64>, CameraError> {
        match self.require(key)? {
            Node::Matrix(m) => {
                let ch = channels(&m.dt);
                let cols = m.cols.saturating_mul(ch);
                let want = m.rows.saturating_mul(cols);
                if m.data.len() != want {
                    return Err(CameraError::invalid(
                        &self.source,
                        key,
                        format!(
                            "matrix data has {} values, expected rows*cols = {}*{} = {}",
                            m.data.len(),
                            m.rows,
                            cols,
                            want
                        ),
                    ));
                }
                Ok(DMatrix::from_row_slice(m.rows, cols, &m.data))
            }
            other => Err(self.wrong_type(key, "an opencv-matrix", other)),
        }
    }

    /// A matrix that must have the given shape (`rows × cols`).
    pub fn matrix_shaped(
        &self,
        key: &str,
        rows: usize,
        cols: usize,
    ) -> Result<DMatrix<f64>, CameraError> {
        let m = self.matrix(key)?;
        if m.nrows() != rows || m.ncols() != cols {
            return Err(CameraError::WrongShape {
                file: self.source.clone(),
                key: key.to_string(),
                expected: format!("{rows}x{cols}"),
                rows: m.nrows(),
                cols: m.ncols(),
            });
        }
        if let Some(v) = m.iter().find(|v| !v.is_finite()) {
            return Err(CameraError::invalid(
                &self.source,
                key,
                format!("non-finite entry {v}"),
            ));
        }
        Ok(m)
    }

    /// A vector: a matrix with one row or one column (returned flat), or a sequence of numbers.
    pub fn vector(&self, key: &str) -> Result<Vec<f64>, CameraError> {
        match self.require(key)? {
            Node::Seq(s) => s
                .iter()
                .map(|n| {
                    n.as_f64()
                        .ok_or_else(|| self.wrong_type(key, "a sequence of numbers", n))
                })
                .collect(),
            Node::Matrix(_) => {
                let m = self.matrix(key)?;
                if m.nrows() != 1 && m.ncols() != 1 && !m.is_empty() {
                    return Err(CameraError::WrongShape {
                        file: self.source.clone(),
                        key: key.to_string(),
                        expected: "1xN or Nx1".to_string(),
                        rows: m.nrows(),
                        cols: m.ncols(),
                    });
                }
                Ok(m.iter().copied().collect())
            }
            other => Err(self.wrong_type(key, "a vector (1xN matrix or sequence)", other)),
        }
    }

    /// An integer value.
    pub fn int(&self, key: &str) -> Result<i64, CameraError> {
        let n = self.require(key)?;
        n.as_i64()
            .ok_or_else(|| self.wrong_type(key, "an integer", n))
    }

    /// A real value (integers convert).
    pub fn real(&self, key: &str) -> Result<f64, CameraError> {
        let n = self.require(key)?;
        n.as_f64()
            .ok_or_else(|| self.wrong_type(key, "a number", n))
    }

    /// A string value.
    pub fn string(&self, key: &str) -> Result<&str, CameraError> {
        match self.require(key)? {
            Node::Str(s) => Ok(s),
            other => Err(self.wrong_type(key, "a string", other)),
        }
    }

    /// Inserts or replaces a node (replacing keeps the original position).
    pub fn set(&mut self, key: &str, node: Node) {
        if let Some(slot) = self.nodes.iter_mut().find(|(k, _)| k == key) {
            slot.1 = node;
        } else {
            self.nodes.push((key.to_string(), node));
        }
    }

    /// Sets a `dt: d` matrix.
    pub fn set_matrix(&mut self, key: &str, m: &DMatrix<f64>) {
        let data = (0..m.nrows())
            .flat_map(|r| (0..m.ncols()).map(move |c| (r, c)))
            .map(|rc| m[rc])
            .collect();
        self.set(
            key,
            Node::Matrix(MatNode {
                rows: m.nrows(),
                cols: m.ncols(),
                dt: "d".into(),
                data,
            }),
        );
    }

    /// Sets an integer.
    pub fn set_int(&mut self, key: &str, v: i64) {
        self.set(key, Node::Int(v));
    }

    /// Sets a real.
    pub fn set_real(&mut self, key: &str, v: f64) {
        self.set(key, Node::Real(v));
    }

    /// Sets a string.
    pub fn set_string(&mut self, key: &str, v: &str) {
        self.set(key, Node::Str(v.to_string()));
    }

    /// OpenCV-style YAML (`%YAML:1.0`, `---`, `!!opencv-matrix`).
    pub fn to_yaml_string(&self) -> String {
        let mut out = String::from("%YAML:1.0\n---\n");
        for (k, v) in &self.nodes {
            yaml_entry(&mut out, 0, k, v);
        }
        out
    }

    /// OpenCV-style XML (`<?xml version="1.0"?>`, `<opencv_storage>`).
    pub fn to_xml_string(&self) -> String {
        let mut out = String::from("<?xml version=\"1.0\"?>\n<opencv_storage>\n");
        for (k, v) in &self.nodes {
            xml_entry(&mut out, 0, k, v);
        }
        out.push_str("</opencv_storage>\n");
        out
    }

    /// Writes the file atomically (temp file next to it, then rename). Format by extension:
    /// `.xml` → XML, `.yml`/`.yaml` → YAML; any other extension is an error.
    pub fn write(&self, path: &Path) -> Result<(), CameraError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let text = match ext.as_deref() {
            Some("yml") | Some("yaml") => self.to_yaml_string(),
            Some("xml") => self.to_xml_string(),
            _ => {
                return Err(CameraError::UnknownFormat {
                    file: path.display().to_string(),
                });
            }
        };
        write_atomic(path, text.as_bytes())
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so that
/// a reader never sees a half-written file and an existing file is only replaced when complete.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CameraError> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let fname = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    // Unique per process and call, so concurrent writers never share a temporary file.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{fname}.tmp{}-{n}", std::process::id()));
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(CameraError::io(path, e));
    }
    Ok(())
}

fn relabel(e: CameraError, name: &str) -> CameraError {
    match e {
        CameraError::Parse {
            format, message, ..
        } => CameraError::Parse {
            file: name.to_string(),
            format,
            message,
        },
        other => other,
    }
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or("").trim().to_string()
}

/// Channel count of a `dt` code such as `d`, `3d`, `2f`.
fn channels(dt: &str) -> usize {
    let digits: String = dt.chars().take_while(|c| c.is_ascii_digit()).collect();
    digits.parse::<usize>().ok().filter(|c| *c > 0).unwrap_or(1)
}

/// C's `%.16e` in OpenCV's `icvDoubleToString` flavour: integral values as `"1."`, non-finite
/// values as `.Nan`, `.Inf`, `-.Inf`.
pub(crate) fn fmt_real(v: f64) -> String {
    if v.is_nan() {
        return ".Nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 {
            ".Inf".into()
        } else {
            "-.Inf".into()
        };
    }
    if v.fract() == 0.0 && v.abs() < 2.147_483_647e9 {
        return format!("{}.", v as i64);
    }
    let s = format!("{v:.16e}");
    // Rust prints `1.2345e-3`; C prints `1.2345e-03`.
    match s.split_once('e') {
        Some((mant, exp)) => {
            let (sign, digits) = match exp.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exp),
            };
            format!("{mant}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

fn yaml_scalar_string(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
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
            let int_type = m.dt.trim_start_matches(|c: char| c.is_ascii_digit());
            let is_int = matches!(int_type, "u" | "c" | "w" | "s" | "i");
            yaml_flow_numbers(
                out,
                indent + 3,
                m.data.iter().map(|x| {
                    if is_int {
                        format!("{}", *x as i64)
                    } else {
                        fmt_real(*x)
                    }
                }),
            );
        }
        Node::Seq(items) => {
            if items
                .iter()
                .all(|n| matches!(n, Node::Int(_) | Node::Real(_)))
                && !items.is_empty()
            {
                let _ = write!(out, "{pad}{key}: ");
                yaml_flow_numbers(
                    out,
                    indent,
                    items.iter().map(|n| match n {
                        Node::Int(i) => i.to_string(),
                        Node::Real(r) => fmt_real(*r),
                        _ => unreachable!(),
                    }),
                );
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
        Node::Int(i) => i.to_string(),
        Node::Real(r) => fmt_real(*r),
        Node::Str(s) => yaml_scalar_string(s),
        _ => String::new(),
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
            let int_type = m.dt.trim_start_matches(|c: char| c.is_ascii_digit());
            let is_int = matches!(int_type, "u" | "c" | "w" | "s" | "i");
            for (i, x) in m.data.iter().enumerate() {
                if i % 4 == 0 {
                    let _ = write!(out, "\n{pad}    ");
                } else {
                    out.push(' ');
                }
                out.push_str(&if is_int {
                    format!("{}", *x as i64)
                } else {
                    fmt_real(*x)
                });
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
                        other => yaml_scalar(other),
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
            let _ = writeln!(out, "{pad}<{key}>{}</{key}>", yaml_scalar(scalar));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Reading: YAML via serde-saphyr into a raw tree, then matrices recognised by their keys.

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
                let mut v = Vec::new();
                while let Some((k, x)) = a.next_entry::<KeyString, Raw>()? {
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
        d.deserialize_any(V)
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
    let (Some(Raw::Int(rows)), Some(Raw::Int(cols)), Some(Raw::Str(dt)), Some(data)) =
        (get("rows"), get("cols"), get("dt"), get("data"))
    else {
        return None;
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
        dt: dt.clone(),
        data,
    })
}

fn parse_special_real(s: &str) -> Option<f64> {
    match s {
        ".nan" | ".NaN" | ".Nan" | ".NAN" => Some(f64::NAN),
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" => Some(f64::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

// ---------------------------------------------------------------------------------------------
// Reading XML.

fn xml_node(el: roxmltree::Node) -> Result<Node, String> {
    let name = el.tag_name().name();
    if el.attribute("type_id") == Some("opencv-matrix") {
        let field = |f: &str| -> Result<String, String> {
            el.children()
                .find(|c| c.is_element() && c.tag_name().name() == f)
                .map(|c| c.text().unwrap_or("").trim().to_string())
                .ok_or_else(|| format!("<{name}>: opencv-matrix without <{f}>"))
        };
        let rows: usize = field("rows")?
            .parse()
            .map_err(|_| format!("<{name}>: bad <rows>"))?;
        let cols: usize = field("cols")?
            .parse()
            .map_err(|_| format!("<{name}>: bad <cols>"))?;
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
    use super::*;

    // Expected strings: C printf("%.16e") as OpenCV's icvDoubleToString does.
    #[test]
    fn real_formatting_matches_c() {
        assert_eq!(fmt_real(1.0), "1.");
        assert_eq!(fmt_real(0.0), "0.");
        assert_eq!(fmt_real(-3.0), "-3.");
        assert_eq!(fmt_real(534.803_268_450_513_1), "5.3480326845051309e+02");
        assert_eq!(fmt_real(-2.2902516598725528e-06), "-2.2902516598725528e-06");
        assert_eq!(fmt_real(f64::NAN), ".Nan");
        assert_eq!(fmt_real(f64::NEG_INFINITY), "-.Inf");
    }
}
