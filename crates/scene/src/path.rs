//! Target paths: where the sphere's centre is at time t (base frame, metres).

use std::path::Path;

use nalgebra::Vector3;

use crate::error::{Result, SceneError};

/// A path as a function of time (e.g. a simulator preset), `t ↦ p(t)` in metres.
pub type PathFn = std::sync::Arc<dyn Fn(f64) -> Vector3<f64> + Send + Sync>;

/// A target trajectory in the base frame.
#[derive(Clone)]
pub enum TargetPath {
    /// A target that does not move.
    Fixed(Vector3<f64>),
    /// Samples `(t, p)` with strictly increasing t, interpolated linearly; held constant
    /// before the first and after the last sample.
    Points(Vec<(f64, Vector3<f64>)>),
    /// Any function of time (named for messages).
    Function {
        /// A name for messages (e.g. the preset's).
        name: String,
        /// The function.
        f: PathFn,
    },
}

impl std::fmt::Debug for TargetPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TargetPath::Fixed(p) => f.debug_tuple("Fixed").field(p).finish(),
            TargetPath::Points(v) => write!(f, "Points({} samples)", v.len()),
            TargetPath::Function { name, .. } => write!(f, "Function({name})"),
        }
    }
}

impl PartialEq for TargetPath {
    /// Functions compare equal only to the same function object.
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (TargetPath::Fixed(a), TargetPath::Fixed(b)) => a == b,
            (TargetPath::Points(a), TargetPath::Points(b)) => a == b,
            (TargetPath::Function { f: a, .. }, TargetPath::Function { f: b, .. }) => {
                std::sync::Arc::ptr_eq(a, b)
            }
            _ => false,
        }
    }
}

impl TargetPath {
    /// The target position at time `t` (s).
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sightline_scene::TargetPath;
    /// let p = TargetPath::Points(vec![(0.0, Vector3::zeros()), (2.0, Vector3::new(2.0, 0.0, 0.0))]);
    /// assert_eq!(p.at(1.0), Vector3::new(1.0, 0.0, 0.0));
    /// assert_eq!(p.at(-1.0), Vector3::zeros());
    /// assert_eq!(p.at(9.0), Vector3::new(2.0, 0.0, 0.0));
    /// ```
    pub fn at(&self, t: f64) -> Vector3<f64> {
        match self {
            TargetPath::Fixed(p) => *p,
            TargetPath::Function { f, .. } => f(t),
            TargetPath::Points(pts) => {
                let Some(first) = pts.first() else {
                    return Vector3::zeros();
                };
                if t <= first.0 {
                    return first.1;
                }
                let i = pts.partition_point(|(ti, _)| *ti <= t);
                if i >= pts.len() {
                    return pts[pts.len() - 1].1;
                }
                let (t0, p0) = pts[i - 1];
                let (t1, p1) = pts[i];
                let a = (t - t0) / (t1 - t0);
                p0 + (p1 - p0) * a
            }
        }
    }

    /// Reads a points CSV with a header naming the columns `t,x,y,z` (any order, extra columns
    /// ignored; `#` starts a comment line). Times must increase strictly.
    pub fn from_csv(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_csv(&text, path)
    }

    /// Parses the text of a points CSV (see [`TargetPath::from_csv`]); `path` names it in errors.
    pub fn parse_csv(text: &str, path: &Path) -> Result<Self> {
        let err = |line: usize, message: String| SceneError::Csv {
            path: path.to_path_buf(),
            line,
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (hl, header) = lines.next().ok_or_else(|| err(1, "empty file".into()))?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let col = |n: &str| {
            names
                .iter()
                .position(|h| *h == n)
                .ok_or_else(|| err(hl + 1, format!("missing column `{n}` (need t,x,y,z)")))
        };
        let idx = [col("t")?, col("x")?, col("y")?, col("z")?];
        let mut pts: Vec<(f64, Vector3<f64>)> = Vec::new();
        for (ln, l) in lines {
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            let mut v = [0.0; 4];
            for (k, &c) in idx.iter().enumerate() {
                let cell = cells
                    .get(c)
                    .ok_or_else(|| err(ln + 1, format!("missing cell `{}`", names[c])))?;
                v[k] = cell
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        err(ln + 1, format!("`{}` = {cell:?} is not a number", names[c]))
                    })?;
            }
            if let Some((tp, _)) = pts.last()
                && v[0] <= *tp
            {
                return Err(err(
                    ln + 1,
                    format!("t = {} does not increase (previous {tp})", v[0]),
                ));
            }
            pts.push((v[0], Vector3::new(v[1], v[2], v[3])));
        }
        if pts.is_empty() {
            return Err(err(hl + 1, "no data rows".into()));
        }
        Ok(TargetPath::Points(pts))
    }
}
