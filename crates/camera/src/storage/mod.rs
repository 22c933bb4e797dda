//! OpenCV `FileStorage` files: YAML (`%YAML:1.0` / `%YAML 1.2`, `!!opencv-matrix`) and XML
//! (`<opencv_storage>`, `type_id="opencv-matrix"`), read and write.
//!
//! The model (this module) is an ordered map of named [`Node`]s; [`yaml`] and [`xml`] read and
//! write it, [`number`] holds OpenCV's number spellings both use. Reading YAML goes through
//! `serde-saphyr` after one documented pre-processing step: OpenCV 3/4 start their files with the
//! non-standard directive `%YAML:1.0` (a colon instead of a space) which strict YAML parsers
//! reject, so a first line of the form `%YAML:x.y` is removed before parsing (`%YAML 1.2`, as
//! OpenCV 5 writes, is valid YAML and kept). The `!!opencv-matrix` tag is not needed to recognise
//! a matrix: a mapping with exactly the keys `rows`, `cols`, `dt`, `data` is one. XML is read with
//! `roxmltree`.
//!
//! Both readers refuse a document nested deeper than [`MAX_DEPTH`] and a matrix whose `dt` is not
//! an OpenCV element type, naming the file (and the key); they never panic.
//!
//! The writers are hand-written in OpenCV's own layout (`%YAML:1.0` + `---`, three-space
//! indentation, numbers as C's `%.16e`, integer-valued reals as `1.`), so `cv2.FileStorage`
//! (checked with OpenCV 5.1.0) reads them back bit-exactly; [`FileStorage::write`] is atomic
//! (temporary file in the same directory + rename).

mod number;
mod xml;
mod yaml;

pub(crate) use number::fmt_real;

use std::path::Path;

use nalgebra::DMatrix;

use crate::CameraError;

/// The deepest nesting of maps, sequences (and XML elements, `<opencv_storage>` counting as 1) a
/// FileStorage document may have: 64, serde-saphyr's default YAML budget, applied to XML too.
/// OpenCV's calibration files nest 2 deep; deeper documents are refused with
/// [`CameraError::TooDeep`] before anything recursive runs.
pub const MAX_DEPTH: usize = 64;

/// A matrix node (`!!opencv-matrix` / `type_id="opencv-matrix"`): row-major data as `f64`.
#[derive(Debug, Clone, PartialEq)]
pub struct MatNode {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// OpenCV element type code, optionally after a channel count (e.g. `3d`); see
    /// [`MatNode::element_type`]. The readers refuse an unknown one; written as given.
    pub dt: String,
    /// `rows × cols × channels` values, row-major.
    pub data: Vec<f64>,
}

/// OpenCV's element type symbols (`persistence.cpp`, `symbols`): OpenCV 4's `ucwsifdh` and
/// OpenCV 5's additions `H` (16BF), `b` (Bool), `U` (64U), `I` (64S), `n` (32U).
const ELEMENT_SYMBOLS: &str = "ucwsifdhHbUIn";

/// The integer ones among them (written without a decimal point).
const INTEGER_SYMBOLS: &str = "ucwsibUIn";

/// OpenCV's largest channel count (`CV_CN_MAX`).
const MAX_CHANNELS: usize = 512;

impl MatNode {
    /// The channel count and element symbol of `dt`, as OpenCV's `decodeSimpleFormat` reads a
    /// matrix type: an optional count `1..=512`, then one of `u c w s i f d h H b U I n`
    /// (8U, 8S, 16U, 16S, 32S, 32F, 64F, 16F; OpenCV 5: 16BF, Bool, 64U, 64S, 32U). `None` for
    /// anything else (an unknown symbol, a compound format such as `iif`, a count of 0).
    ///
    /// ```
    /// use sightline_camera::MatNode;
    /// let m = |dt: &str| MatNode { rows: 0, cols: 0, dt: dt.into(), data: vec![] };
    /// assert_eq!(m("d").element_type(), Some((1, 'd')));
    /// assert_eq!(m("3f").element_type(), Some((3, 'f')));
    /// assert_eq!(m("q").element_type(), None);
    /// assert_eq!(m("2iif").element_type(), None);
    /// ```
    pub fn element_type(&self) -> Option<(usize, char)> {
        let digits = self.dt.bytes().take_while(u8::is_ascii_digit).count();
        let (count, symbol) = self.dt.split_at(digits);
        let channels = if count.is_empty() {
            1
        } else {
            count.parse::<usize>().ok()?
        };
        let mut chars = symbol.chars();
        let c = chars.next()?;
        let ok = chars.next().is_none()
            && ELEMENT_SYMBOLS.contains(c)
            && (1..=MAX_CHANNELS).contains(&channels);
        ok.then_some((channels, c))
    }

    /// The channel count of `dt` (1 when `dt` is not a known type; the readers refuse those).
    pub fn channels(&self) -> usize {
        self.element_type().map_or(1, |(c, _)| c)
    }

    /// The data as OpenCV writes it: integers for integer element types, C's `%.16e` otherwise.
    pub(crate) fn data_tokens(&self) -> impl Iterator<Item = String> + '_ {
        let integer = self
            .element_type()
            .is_some_and(|(_, c)| INTEGER_SYMBOLS.contains(c));
        self.data.iter().map(move |x| {
            if integer {
                format!("{}", *x as i64)
            } else {
                number::fmt_real(*x)
            }
        })
    }
}

/// Refuses a matrix with an unknown `dt` anywhere in `nodes`; `path` is the key path so far.
fn check_element_types(
    nodes: &[(String, Node)],
    path: &str,
    file: &str,
) -> Result<(), CameraError> {
    for (key, node) in nodes {
        let here = if path.is_empty() {
            key.clone()
        } else {
            format!("{path}.{key}")
        };
        check_node(node, &here, file)?;
    }
    Ok(())
}

fn check_node(node: &Node, path: &str, file: &str) -> Result<(), CameraError> {
    match node {
        Node::Matrix(m) if m.element_type().is_none() => Err(CameraError::invalid(
            file,
            path,
            format!(
                "unknown matrix element type dt = {:?} (OpenCV's are u, c, w, s, i, f, d, h, H, b, U, I, n, optionally after a channel count, e.g. 3d)",
                m.dt
            ),
        )),
        Node::Map(m) => check_element_types(m, path, file),
        Node::Seq(s) => s
            .iter()
            .enumerate()
            .try_for_each(|(i, n)| check_node(n, &format!("{path}[{i}]"), file)),
        _ => Ok(()),
    }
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
    /// (`.yml`, `.yaml`, ...) → YAML (case-insensitive). Errors name the file.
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
        let as_xml = match ext.as_deref() {
            _ if xml => true,
            _ if yaml => false,
            Some("xml") => true,
            _ => head.starts_with('<'),
        };
        Self::parse_named(&text, &name, as_xml)
    }

    /// Parses OpenCV YAML (see the module docs for the `%YAML:1.0` pre-processing). Errors say
    /// `<string>`; [`FileStorage::parse_named`] takes a name.
    pub fn from_yaml_str(text: &str) -> Result<Self, CameraError> {
        Self::parse_named(text, "<string>", false)
    }

    /// Parses OpenCV XML (`<opencv_storage>` root). Errors say `<string>`.
    pub fn from_xml_str(text: &str) -> Result<Self, CameraError> {
        Self::parse_named(text, "<string>", true)
    }

    /// Parses XML (`xml = true`) or YAML text; `file` labels the result and every error. Checks
    /// what OpenCV checks when it reads: a nesting depth of at most [`MAX_DEPTH`] and a known
    /// element type `dt` in every matrix ([`MatNode::element_type`]). Never panics.
    ///
    /// ```
    /// use sightline_camera::{CameraError, FileStorage};
    /// let bad = "%YAML:1.0\nK: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: q\n   data: [ 1. ]\n";
    /// let e = FileStorage::parse_named(bad, "cam.yml", false).unwrap_err();
    /// assert!(matches!(e, CameraError::InvalidValue { .. }));
    /// assert!(e.to_string().starts_with("cam.yml: `K`: unknown matrix element type dt = \"q\""));
    /// ```
    pub fn parse_named(text: &str, file: &str, xml: bool) -> Result<Self, CameraError> {
        let fs = if xml {
            xml::parse(text, file)?
        } else {
            yaml::parse(text, file)?
        };
        check_element_types(&fs.nodes, "", file)?;
        Ok(fs)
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
                let ch = m.channels();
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
        yaml::write(self)
    }

    /// OpenCV-style XML (`<?xml version="1.0"?>`, `<opencv_storage>`).
    pub fn to_xml_string(&self) -> String {
        xml::write(self)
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
        Ok(sightline_io::write_atomic(path, text.as_bytes())?)
    }
}
