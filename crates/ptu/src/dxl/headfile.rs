//! The head file: which servo is which joint, its sign and zero.
//!
//! ```toml
//! # head.toml: a pan-tilt head of two X-series servos
//! [pan]
//! id = 1          # Dynamixel ID
//! sign = 1        # +1: +1 count = +2π/4096 rad; -1: reversed
//! zero = 2048     # counts at 0 rad
//! # lower = -1.5  # optional, rad: tighter than the servo's own limits
//! # upper = 1.5
//!
//! [tilt]
//! id = 2
//! sign = -1
//! zero = 2048
//! ```
//! Every key is optional (defaults: ID 1 pan, ID 2 tilt, sign +1, zero 2048); unknown keys and
//! duplicate IDs are errors naming the file and the key.

use std::path::Path;

use serde::Deserialize;

use crate::error::PtuError;

/// One joint of a Dynamixel head.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DxlJoint {
    /// Dynamixel ID (0–252).
    pub id: u8,
    /// +1 or −1: the direction of +1 count in the joint's convention.
    #[serde(default = "one")]
    pub sign: i8,
    /// Present Position (counts) at 0 rad.
    #[serde(default = "mid")]
    pub zero: i32,
    /// Lowest joint angle (rad), tightening the servo's own limits.
    #[serde(default)]
    pub lower: Option<f64>,
    /// Highest joint angle (rad).
    #[serde(default)]
    pub upper: Option<f64>,
}

fn one() -> i8 {
    1
}
fn mid() -> i32 {
    2048
}

/// A Dynamixel pan-tilt head: pan (joint 0) and tilt (joint 1).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DxlHeadFile {
    /// Joint 0.
    #[serde(default = "default_pan")]
    pub pan: DxlJoint,
    /// Joint 1.
    #[serde(default = "default_tilt")]
    pub tilt: DxlJoint,
}

fn default_pan() -> DxlJoint {
    DxlJoint::new(1)
}
fn default_tilt() -> DxlJoint {
    DxlJoint::new(2)
}

impl DxlJoint {
    /// ID `id`, sign +1, zero 2048, no extra limits.
    pub fn new(id: u8) -> DxlJoint {
        DxlJoint {
            id,
            sign: 1,
            zero: 2048,
            lower: None,
            upper: None,
        }
    }
}

impl Default for DxlHeadFile {
    fn default() -> DxlHeadFile {
        DxlHeadFile {
            pan: default_pan(),
            tilt: default_tilt(),
        }
    }
}

impl DxlHeadFile {
    /// Read and check a head file.
    pub fn load(path: impl AsRef<Path>) -> Result<DxlHeadFile, PtuError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| PtuError::HeadFile {
            path: name.clone(),
            message: format!("cannot read: {e}"),
        })?;
        DxlHeadFile::parse(&text, &name)
    }

    /// Parse and check head-file text; `name` names it in errors.
    ///
    /// ```
    /// use sightline_ptu::dxl::DxlHeadFile;
    /// let h = DxlHeadFile::parse("[tilt]\nid = 7\nsign = -1\n", "head.toml").unwrap();
    /// assert_eq!((h.pan.id, h.tilt.id, h.tilt.sign), (1, 7, -1));
    /// let e = DxlHeadFile::parse("[pan]\nid = 2\n", "head.toml").unwrap_err();
    /// assert_eq!(e.to_string(), "head.toml: pan.id and tilt.id are both 2");
    /// let e = DxlHeadFile::parse("[pan]\nidd = 3\n", "head.toml").unwrap_err();
    /// assert!(e.to_string().starts_with("head.toml: line 2: unknown field `idd`"), "{e}");
    /// ```
    pub fn parse(text: &str, name: &str) -> Result<DxlHeadFile, PtuError> {
        let err = |message: String| PtuError::HeadFile {
            path: name.to_owned(),
            message,
        };
        let head: DxlHeadFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let msg = e
                .message()
                .lines()
                .next()
                .unwrap_or("invalid TOML")
                .to_owned();
            err(match line {
                Some(l) => format!("line {l}: {msg}"),
                None => msg,
            })
        })?;
        if head.pan.id == head.tilt.id {
            return Err(err(format!("pan.id and tilt.id are both {}", head.pan.id)));
        }
        for (key, j) in [("pan", &head.pan), ("tilt", &head.tilt)] {
            if j.id > 252 {
                return Err(err(format!("{key}.id {} is not a device ID (0-252)", j.id)));
            }
            if j.sign != 1 && j.sign != -1 {
                return Err(err(format!("{key}.sign {} is not 1 or -1", j.sign)));
            }
            // The widest range of Present Position: extended position mode, ±256 turns.
            if j.zero.unsigned_abs() > 1_048_575 {
                return Err(err(format!(
                    "{key}.zero {} is outside the servo's range ±1048575 counts",
                    j.zero
                )));
            }
            for (k, v) in [("lower", j.lower), ("upper", j.upper)] {
                if let Some(v) = v
                    && !v.is_finite()
                {
                    return Err(err(format!("{key}.{k} {v} is not a finite angle")));
                }
            }
            if let (Some(lo), Some(hi)) = (j.lower, j.upper)
                && lo >= hi
            {
                return Err(err(format!(
                    "{key}.lower {lo} is not below {key}.upper {hi}"
                )));
            }
        }
        Ok(head)
    }

    /// The joints in order (pan, tilt).
    pub fn joints(&self) -> [DxlJoint; 2] {
        [self.pan, self.tilt]
    }
}
