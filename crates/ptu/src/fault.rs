//! Fault injection for the emulators, from a spec string.
//!
//! ## Grammar
//! ```text
//! spec   := "" | item ("," item)*
//! item   := name [ "@" N ] [ "=" value ]
//! N      := 1-based index of the command (FLIR: a token such as `pp100`) or instruction packet
//!           (Dynamixel) counted from power-up; the fault applies to that one
//! ```
//! Whitespace around items is ignored. Faults (value in brackets when it has one):
//!
//! | item | protocol | effect |
//! |---|---|---|
//! | `banner[=TEXT]` | FLIR | send a banner at connect (default: the model's TCP banner) |
//! | `boot=S` | FLIR | power-up homing: silent for S seconds, input discarded, then `!T!T!P!P*` |
//! | `verbose`, `echo` | FLIR | start with verbose feedback / echo on (a unit left so) |
//! | `marker@N[=P\|T]` | FLIR | an unprompted `!P` (default) or `!T` just before reply N |
//! | `drop@N` | both | no reply to command N (it is still executed) |
//! | `late@N=S` | both | the reply to command N comes S seconds late |
//! | `garbage@N[=HEX]` | both | bytes (default `A5 5A 00 FF`) just before reply N |
//! | `disconnect@N` | both | the unit cuts the connection when command N arrives |
//! | `bad-crc@N` | Dynamixel | the status packet answering N has a wrong CRC |
//! | `no-status@N` | Dynamixel | same as `drop@N` |
//! | `alert@N[=BITS]` | Dynamixel | from instruction N on, Hardware Error Status = BITS (default `0x04`, overheating), the alert bit set in every status, torque off |
//!
//! ```
//! use sightline_ptu::fault::{Fault, FaultSpec};
//! let spec = FaultSpec::parse("banner, drop@3, late@5=1.5, marker@2=T").unwrap();
//! assert_eq!(spec.faults()[1], Fault::Drop { at: 3 });
//! assert_eq!(spec.faults()[2], Fault::Late { at: 5, seconds: 1.5 });
//! assert!(FaultSpec::parse("late@5").is_err()); // a late reply needs its delay
//! assert_eq!(FaultSpec::parse("").unwrap().faults(), &[]);
//! ```

use crate::error::PtuError;

/// One injected fault.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// A banner at connect (`None`: the model's default).
    Banner(Option<String>),
    /// Power-up homing lasting `seconds`.
    Boot {
        /// Silent time (s).
        seconds: f64,
    },
    /// Start in verbose feedback mode.
    Verbose,
    /// Start with echo on.
    Echo,
    /// An unprompted limit marker (`'P'` or `'T'`) before reply `at`.
    Marker {
        /// Command index (1-based).
        at: u64,
        /// `'P'` or `'T'`.
        axis: char,
    },
    /// No reply to command `at`.
    Drop {
        /// Command index (1-based).
        at: u64,
    },
    /// The reply to command `at` is `seconds` late.
    Late {
        /// Command index (1-based).
        at: u64,
        /// Extra delay (s).
        seconds: f64,
    },
    /// Garbage bytes before reply `at`.
    Garbage {
        /// Command index (1-based).
        at: u64,
        /// The bytes.
        bytes: Vec<u8>,
    },
    /// The connection is cut when command `at` arrives.
    Disconnect {
        /// Command index (1-based).
        at: u64,
    },
    /// A wrong CRC in the status answering `at` (Dynamixel).
    BadCrc {
        /// Instruction index (1-based).
        at: u64,
    },
    /// From instruction `at` on, a hardware error (Dynamixel).
    Alert {
        /// Instruction index (1-based).
        at: u64,
        /// Hardware Error Status bits.
        bits: u8,
    },
}

/// A parsed fault spec: the faults in the order given.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaultSpec {
    faults: Vec<Fault>,
    source: String,
}

impl FaultSpec {
    /// No faults.
    pub fn none() -> FaultSpec {
        FaultSpec::default()
    }

    /// Parse a spec (grammar in the [module docs](self)). Errors name the item and what is wrong.
    pub fn parse(spec: &str) -> Result<FaultSpec, PtuError> {
        let mut faults = Vec::new();
        for raw in spec.split(',') {
            let item = raw.trim();
            if item.is_empty() {
                continue;
            }
            faults.push(parse_item(item).map_err(|reason| PtuError::FaultSpec {
                item: item.to_owned(),
                reason,
            })?);
        }
        Ok(FaultSpec {
            faults,
            source: spec.trim().to_owned(),
        })
    }

    /// The faults, in the order given.
    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    /// The spec as written.
    pub fn as_str(&self) -> &str {
        &self.source
    }

    /// Whether the spec has faults only a Dynamixel bus can have; used to refuse a misdirected
    /// spec. Returns the first fault that does not apply to `protocol` (`"flir"`, `"dynamixel"`).
    pub fn foreign_to(&self, protocol: &str) -> Option<&Fault> {
        self.faults.iter().find(|f| match protocol {
            "flir" => matches!(f, Fault::BadCrc { .. } | Fault::Alert { .. }),
            _ => matches!(
                f,
                Fault::Banner(_)
                    | Fault::Boot { .. }
                    | Fault::Verbose
                    | Fault::Echo
                    | Fault::Marker { .. }
            ),
        })
    }
}

fn parse_item(item: &str) -> Result<Fault, String> {
    let (head, value) = match item.split_once('=') {
        Some((h, v)) => (h.trim(), Some(v.trim())),
        None => (item, None),
    };
    let (name, at) = match head.split_once('@') {
        Some((n, a)) => {
            let at: u64 = a
                .trim()
                .parse()
                .map_err(|_| format!("`{}` is not a command index (1, 2, ...)", a.trim()))?;
            if at == 0 {
                return Err("command indices start at 1".into());
            }
            (n.trim(), Some(at))
        }
        None => (head.trim(), None),
    };
    let need_at = || at.ok_or_else(|| format!("`{name}` needs `@N`, the command it applies to"));
    let need_secs = || -> Result<f64, String> {
        let v = value.ok_or_else(|| format!("`{name}` needs `=SECONDS`"))?;
        match v.parse::<f64>() {
            Ok(s) if s.is_finite() && s >= 0.0 => Ok(s),
            _ => Err(format!("`{v}` is not a duration in seconds")),
        }
    };
    let no_value = |f: Fault| match value {
        Some(v) => Err(format!("`{name}` takes no value, got `{v}`")),
        None => Ok(f),
    };
    match name {
        "banner" => Ok(Fault::Banner(value.map(str::to_owned))),
        "boot" => Ok(Fault::Boot {
            seconds: need_secs()?,
        }),
        "verbose" => no_value(Fault::Verbose),
        "echo" => no_value(Fault::Echo),
        "marker" => {
            let axis = match value.map(str::to_ascii_uppercase).as_deref() {
                None | Some("P") => 'P',
                Some("T") => 'T',
                Some(v) => return Err(format!("marker axis `{v}` is not P or T")),
            };
            Ok(Fault::Marker {
                at: need_at()?,
                axis,
            })
        }
        "drop" | "no-status" => no_value(Fault::Drop { at: need_at()? }),
        "late" => Ok(Fault::Late {
            at: need_at()?,
            seconds: need_secs()?,
        }),
        "garbage" => {
            let bytes = match value {
                None => vec![0xA5, 0x5A, 0x00, 0xFF],
                Some(hex) => parse_hex(hex)?,
            };
            Ok(Fault::Garbage {
                at: need_at()?,
                bytes,
            })
        }
        "disconnect" => no_value(Fault::Disconnect { at: need_at()? }),
        "bad-crc" => no_value(Fault::BadCrc { at: need_at()? }),
        "alert" => {
            let bits = match value {
                None => 0x04,
                Some(v) => {
                    let digits = v.trim_start_matches("0x").trim_start_matches("0X");
                    u8::from_str_radix(digits, 16)
                        .ok()
                        .filter(|&b| b != 0)
                        .ok_or_else(|| format!("`{v}` is not a non-zero hex byte"))?
                }
            };
            Ok(Fault::Alert {
                at: need_at()?,
                bits,
            })
        }
        other => Err(format!(
            "unknown fault `{other}` (expected banner, boot, verbose, echo, marker, drop, late, \
             garbage, disconnect, bad-crc, no-status, alert)"
        )),
    }
}

fn parse_hex(hex: &str) -> Result<Vec<u8>, String> {
    let digits: String = hex.chars().filter(|c| !c.is_whitespace()).collect();
    if digits.is_empty() || !digits.len().is_multiple_of(2) {
        return Err(format!("`{hex}` is not an even number of hex digits"));
    }
    (0..digits.len())
        .step_by(2)
        .map(|i| {
            u8::from_str_radix(&digits[i..i + 2], 16)
                .map_err(|_| format!("`{hex}` is not hex bytes"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_parses_and_errors_name_the_item() {
        // Expected values: the grammar in the module docs.
        let s = FaultSpec::parse(
            "banner=Hello, boot=2, verbose, echo, marker@4, drop@1, late@2=0.5, garbage@3=0d0a, \
             disconnect@9, bad-crc@5, no-status@6, alert@7=0x20",
        )
        .unwrap();
        assert_eq!(s.faults().len(), 12);
        assert_eq!(s.faults()[0], Fault::Banner(Some("Hello".into())));
        assert_eq!(
            s.faults()[7],
            Fault::Garbage {
                at: 3,
                bytes: vec![0x0d, 0x0a]
            }
        );
        assert_eq!(s.faults()[10], Fault::Drop { at: 6 });
        assert_eq!(s.faults()[11], Fault::Alert { at: 7, bits: 0x20 });
        let e = FaultSpec::parse("drop@0").unwrap_err().to_string();
        assert_eq!(e, "fault spec item `drop@0`: command indices start at 1");
        let e = FaultSpec::parse("teleport@3").unwrap_err().to_string();
        assert!(e.starts_with("fault spec item `teleport@3`: unknown fault `teleport`"));
        assert!(FaultSpec::parse("garbage@1=abc").is_err());
        assert!(FaultSpec::parse("late@1=-1").is_err());
        assert!(FaultSpec::parse("drop").is_err());
        assert_eq!(
            FaultSpec::parse("bad-crc@1").unwrap().foreign_to("flir"),
            Some(&Fault::BadCrc { at: 1 })
        );
    }
}
