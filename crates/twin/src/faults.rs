//! The twin's fault spec: timed faults of the rig (cameras and the PTU's link), plus the FLIR
//! emulator's own faults.
//!
//! ## Grammar
//! ```text
//! spec  := "" | item ("," item)*
//! item  := rig-fault "@" SECONDS "s"        a rig fault at that time since the twin started
//!        | unit-fault                       the FLIR emulator's grammar (sightline_ptu::fault)
//! ```
//!
//! | rig fault | effect (the same as the [`crate::TwinHandle`] hook) |
//! |---|---|
//! | `cameras-down@Ts` | both streams stop: clients dropped, new connections refused |
//! | `cameras-up@Ts` | the camera server listens again on the same address |
//! | `cameras-drop@Ts` | clients dropped once; they may reconnect at once |
//! | `ptu-drop@Ts` | the PTU's TCP connection is closed; the unit keeps its state |
//! | `ptu-down@Ts` | the connection is closed and new ones are refused |
//! | `ptu-up@Ts` | the PTU listens again |
//!
//! The unit's faults (`banner`, `boot=S`, `drop@N`, `late@N=S`, `garbage@N`, `marker@N`,
//! `disconnect@N`, …) count commands since power-up (the twin's start), across reconnects.
//!
//! ```
//! use std::time::Duration;
//! use sightline_twin::{RigFault, TwinFaults};
//! let f = TwinFaults::parse("ptu-drop@2.5s, late@25=1, cameras-down@4s").unwrap();
//! assert_eq!(f.timed()[0].at, Duration::from_millis(2500));
//! assert_eq!(f.timed()[1].fault, RigFault::CamerasDown);
//! assert_eq!(f.unit().faults().len(), 1);
//! // A rig fault needs its time with the unit `s`:
//! assert!(TwinFaults::parse("cameras-down@4").is_err());
//! ```

use std::time::Duration;

use sightline_ptu::PtuError;
use sightline_ptu::fault::FaultSpec;

use crate::error::TwinError;

/// A fault of the rig around the unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigFault {
    /// Both camera streams stop: clients dropped, new connections refused.
    CamerasDown,
    /// The camera server listens again.
    CamerasUp,
    /// Camera clients are dropped once (they may reconnect).
    CamerasDrop,
    /// The PTU connection is closed.
    PtuDrop,
    /// The PTU connection is closed and new ones are refused.
    PtuDown,
    /// The PTU listens again.
    PtuUp,
}

impl RigFault {
    /// Every rig fault and its name in a spec.
    pub const NAMES: [(&'static str, RigFault); 6] = [
        ("cameras-down", RigFault::CamerasDown),
        ("cameras-up", RigFault::CamerasUp),
        ("cameras-drop", RigFault::CamerasDrop),
        ("ptu-drop", RigFault::PtuDrop),
        ("ptu-down", RigFault::PtuDown),
        ("ptu-up", RigFault::PtuUp),
    ];

    /// The name in a spec.
    pub fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(_, f)| *f == self)
            .map_or("?", |(n, _)| n)
    }
}

/// A rig fault at a time since the twin started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimedFault {
    /// When (since the twin started).
    pub at: Duration,
    /// What.
    pub fault: RigFault,
}

/// A parsed twin fault spec (grammar in the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwinFaults {
    timed: Vec<TimedFault>,
    unit: FaultSpec,
}

impl TwinFaults {
    /// No faults.
    pub fn none() -> TwinFaults {
        TwinFaults::default()
    }

    /// Parse a spec. Rig faults are sorted by time (stable for equal times); errors name the
    /// item and what is wrong.
    pub fn parse(spec: &str) -> Result<TwinFaults, TwinError> {
        let mut timed = Vec::new();
        let mut unit_items = Vec::new();
        for raw in spec.split(',') {
            let item = raw.trim();
            if item.is_empty() {
                continue;
            }
            let name = item.split(['@', '=']).next().unwrap_or("").trim();
            let Some(&(_, fault)) = RigFault::NAMES.iter().find(|(n, _)| *n == name) else {
                unit_items.push(item);
                continue;
            };
            let bad = |reason: String| TwinError::FaultSpec {
                item: item.to_owned(),
                reason,
            };
            let Some((_, when)) = item.split_once('@') else {
                return Err(bad(format!("`{name}` needs `@SECONDSs`, e.g. `{name}@5s`")));
            };
            let when = when.trim();
            let secs = when
                .strip_suffix('s')
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|s| s.is_finite() && *s >= 0.0 && *s < 1.0e9)
                .ok_or_else(|| {
                    bad(format!(
                        "`{when}` is not a time in seconds since the start (e.g. `{name}@5s`)"
                    ))
                })?;
            timed.push(TimedFault {
                at: Duration::from_secs_f64(secs),
                fault,
            });
        }
        timed.sort_by_key(|f| f.at);
        let unit = FaultSpec::parse(&unit_items.join(", ")).map_err(|e| match e {
            PtuError::FaultSpec { item, reason } => TwinError::FaultSpec { item, reason },
            other => TwinError::FaultSpec {
                item: spec.to_owned(),
                reason: other.to_string(),
            },
        })?;
        if let Some(f) = unit.foreign_to("flir") {
            return Err(TwinError::FaultSpec {
                item: format!("{f:?}"),
                reason: "a Dynamixel fault; the twin's unit is a FLIR PTU".into(),
            });
        }
        Ok(TwinFaults { timed, unit })
    }

    /// The rig faults, by time.
    pub fn timed(&self) -> &[TimedFault] {
        &self.timed
    }

    /// The unit's faults (the FLIR emulator's spec).
    pub fn unit(&self) -> &FaultSpec {
        &self.unit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rig_and_unit_items_are_split_and_errors_name_the_item() {
        // Expected: the grammar of the module docs.
        let f = TwinFaults::parse(" cameras-up@3s , banner, cameras-down@1.5s, drop@19 ").unwrap();
        assert_eq!(
            f.timed(),
            &[
                TimedFault {
                    at: Duration::from_millis(1500),
                    fault: RigFault::CamerasDown
                },
                TimedFault {
                    at: Duration::from_secs(3),
                    fault: RigFault::CamerasUp
                }
            ]
        );
        assert_eq!(f.unit().faults().len(), 2);
        let e = TwinFaults::parse("ptu-drop").unwrap_err().to_string();
        assert_eq!(
            e,
            "fault spec item `ptu-drop`: `ptu-drop` needs `@SECONDSs`, e.g. `ptu-drop@5s`"
        );
        let e = TwinFaults::parse("ptu-up@-1s").unwrap_err().to_string();
        assert!(
            e.starts_with("fault spec item `ptu-up@-1s`: `-1s` is not a time"),
            "{e}"
        );
        let e = TwinFaults::parse("teleport@3").unwrap_err().to_string();
        assert!(
            e.starts_with("fault spec item `teleport@3`: unknown fault"),
            "{e}"
        );
        let e = TwinFaults::parse("bad-crc@3").unwrap_err().to_string();
        assert!(e.contains("Dynamixel"), "{e}");
        assert_eq!(TwinFaults::parse("").unwrap(), TwinFaults::none());
        for (name, fault) in RigFault::NAMES {
            assert_eq!(fault.name(), name);
        }
    }
}
