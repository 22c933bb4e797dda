//! What an emulated FLIR / Directed Perception unit is: resolutions, limits, speed bounds,
//! texts. Values cite their source (see `/docs/hardware.md` and the protocol notes).

/// One axis of a unit, in the unit's own "positions".
#[derive(Debug, Clone, PartialEq)]
pub struct FlirAxisModel {
    /// `PR`/`TR`: arc-seconds per position.
    pub resolution_arcsec: f64,
    /// `PN`/`TN`: lowest position found at reset.
    pub min: i64,
    /// `PX`/`TX`: highest position found at reset.
    pub max: i64,
    /// `PU`/`TU`: upper speed bound (positions/s).
    pub upper_speed: i64,
    /// `PL`/`TL`: lower speed bound (positions/s).
    pub lower_speed: i64,
    /// `PB`/`TB`: base (start-up) speed (positions/s).
    pub base_speed: i64,
    /// `PA`/`TA`: acceleration (positions/s²).
    pub accel: i64,
    /// `PS`/`TS` at power-up (positions/s).
    pub speed: i64,
}

/// How replies are framed on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// RS-232: `[echo] * <value>\r\n`.
    Serial,
    /// The Ethernet interface (E-series, D48E, PTU-5): a banner at connect, and every reply
    /// starts with a line feed: `\n* <value>\r\n`.
    Tcp,
}

/// An emulated unit.
#[derive(Debug, Clone, PartialEq)]
pub struct FlirModel {
    /// Short name (`D46`, `E46`).
    pub name: String,
    /// The `V` reply text (after `* `).
    pub version: String,
    /// The `VM` reply text, on firmware that has the query (E-series); `None` answers
    /// `! Illegal Command Entered` as a D46 does.
    pub model_text: Option<String>,
    /// The banner the Ethernet interface sends at connect (its last line is `Initializing...`).
    pub banner: String,
    /// Pan axis.
    pub pan: FlirAxisModel,
    /// Tilt axis.
    pub tilt: FlirAxisModel,
    /// How long a reset (`R`, and power-up homing) takes (s).
    pub reset_seconds: f64,
}

impl FlirModel {
    /// A PTU-D46 as its manual (v2.14.0) describes it: 185.1428 arc-s/position on both axes,
    /// pan −3090..3090, tilt −907..604 (manual p.16), PU 2902, PL 31, PB 1000, PA 2000
    /// positions/s(²); `V` text as captured from a unit.
    pub fn d46() -> FlirModel {
        let axis = |min, max| FlirAxisModel {
            resolution_arcsec: 185.1428,
            min,
            max,
            upper_speed: 2902,
            lower_speed: 31,
            base_speed: 1000,
            accel: 2000,
            speed: 1000,
        };
        FlirModel {
            name: "D46".into(),
            version: "Pan-Tilt Controller v2.12.1d1(C14/E), (C)2003 Directed Perception, Inc., \
                      All Rights Reserved"
                .into(),
            model_text: None,
            banner: String::new(),
            pan: axis(-3090, 3090),
            tilt: axis(-907, 604),
            reset_seconds: 6.0,
        }
    }

    /// An E-series unit on Ethernet (E46-class): 46.2857 arc-s/position (an E-series reply),
    /// the D46 limits and speed bounds in positions scaled by the resolution ratio 4 (±159° pan, −46.6°..+31.1° tilt)
    /// (inferred values: the protocol is exact, these numbers are not from a manual), `VM`
    /// answered, and a TCP banner.
    pub fn e46() -> FlirModel {
        let axis = |min, max| FlirAxisModel {
            resolution_arcsec: 46.2857,
            min,
            max,
            upper_speed: 11608,
            lower_speed: 124,
            base_speed: 4000,
            accel: 8000,
            speed: 4000,
        };
        FlirModel {
            name: "E46".into(),
            version: "Pan-Tilt Controller v3.2.0, (C)2010-2013 FLIR Commercial Systems, Inc., \
                      All Rights Reserved"
                .into(),
            model_text: Some("PTU-E46-17P70T".into()),
            banner: "FLIR Motion Control Systems, Inc. PTU-E46 Ethernet Interface \
                     v3.2.0 (C)2013 FLIR Systems\r\nInitializing..."
                .into(),
            pan: axis(-12360, 12360),
            tilt: axis(-3628, 2416),
            reset_seconds: 6.0,
        }
    }

    /// A preset by name (`d46`, `e46`, case-insensitive).
    pub fn by_name(name: &str) -> Option<FlirModel> {
        match name.to_ascii_lowercase().as_str() {
            "d46" => Some(FlirModel::d46()),
            "e46" => Some(FlirModel::e46()),
            _ => None,
        }
    }
}
