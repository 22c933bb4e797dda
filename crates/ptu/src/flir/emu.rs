//! The FLIR / Directed Perception PTU emulator: the ASCII command set as a pure state machine.

use std::collections::VecDeque;
use std::time::Duration;

use super::model::{FlirAxisModel, FlirModel, Framing};
use crate::emu::{Emulator, Queued, secs};
use crate::fault::{Fault, FaultSpec};
use crate::motion::{Axis, Goal, Stops};

/// Longest token kept (longer input is cut, as a unit's line buffer would).
const MAX_TOKEN: usize = 64;
/// Horizon for event look-ahead (s).
const HORIZON: f64 = 3600.0;

#[derive(Debug, Clone)]
struct AxisState {
    model: FlirAxisModel,
    motion: Axis,
    /// `PS`: target speed (signed in pure velocity mode).
    speed: i64,
    upper: i64,
    lower: i64,
    base: i64,
    user_min: i64,
    user_max: i64,
    /// Slaved mode: the target waiting for `A`.
    pending: Option<i64>,
}

impl AxisState {
    fn new(model: &FlirAxisModel) -> AxisState {
        AxisState {
            motion: Axis::new(0.0, model.accel as f64),
            speed: model.speed,
            upper: model.upper_speed,
            lower: model.lower_speed,
            base: model.base_speed,
            user_min: model.min,
            user_max: model.max,
            pending: None,
            model: model.clone(),
        }
    }

    fn stops(&self) -> Stops {
        Stops {
            lower: self.model.min as f64,
            upper: self.model.max as f64,
        }
    }

    fn position(&self) -> i64 {
        self.motion.x.round() as i64
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Limits {
    Enabled,
    Disabled,
    User,
}

#[derive(Debug, Clone, PartialEq)]
enum Block {
    /// `A`: reply when every axis has settled. `index` is the command's number, `echo` its text.
    Await { index: u64, echo: Vec<u8> },
    /// `R`/`RP`/`RT`: reply at `until` with the markers of the axes reset.
    Reset {
        index: u64,
        echo: Vec<u8>,
        until: Duration,
        pan: bool,
        tilt: bool,
    },
    /// Power-up homing: silent, input discarded, then `!T!T!P!P*`.
    Boot { until: Duration },
}

/// An emulated FLIR PTU (D46, D48E, E-series command set), bytes in, bytes out, on a clock the
/// caller passes in.
///
/// Implements: the lexer of the notes §1.8 (tokens end at space, CR or LF; case-insensitive;
/// several per write; split across writes), echo `E/EE/ED`, feedback `F/FV/FT`, control
/// `C/CI/CV`, execution `I/S/A/IQ`, limits `L/LE/LD/LU` with user limits `PNU/PXU/TNU/TXU`,
/// `PP/TP PO/TO PS/TS PD/TD PA/TA PB/TB PU/TU PL/TL PR/TR PN/PX/TN/TX`, halt `H/HP/HT`, reset
/// `R/RP/RT` (and `RD/RE`), `DS/DR/DF`, `V/VM/VS/O`; trapezoidal motion with the axis'
/// acceleration; hard stops at the factory limits with an unprompted `!P`/`!T`; the exact error
/// texts; the faults of [`crate::fault`].
///
/// ```
/// use std::time::Duration;
/// use sightline_ptu::emu::Emulator;
/// use sightline_ptu::flir::{FlirEmu, FlirModel};
/// let mut emu = FlirEmu::new(FlirModel::d46());
/// let mut out = Vec::new();
/// emu.receive(Duration::ZERO, b"pp4000 pp1000 pp ");
/// emu.poll(Duration::ZERO, &mut out);
/// assert_eq!(out, b"! Maximum allowable Pan position is 3090\r\n*\r\n* 0\r\n");
/// out.clear();
/// // 1000 positions at 1000 pos/s, 2000 pos/s² acceleration: 1.5 s; `A` answers then.
/// emu.receive(Duration::ZERO, b"a ");
/// emu.poll(Duration::from_millis(1499), &mut out);
/// assert!(out.is_empty());
/// emu.poll(Duration::from_millis(1500), &mut out);
/// assert_eq!(out, b"*\r\n");
/// ```
#[derive(Debug, Clone)]
pub struct FlirEmu {
    model: FlirModel,
    framing: Framing,
    now: Duration,
    axes: [AxisState; 2],
    echo: bool,
    verbose: bool,
    velocity_mode: bool,
    slaved: bool,
    limits: Limits,
    token: Vec<u8>,
    queue: VecDeque<Vec<u8>>,
    block: Option<Block>,
    /// Output scheduled for release, release times non-decreasing (the unit answers in order).
    out: VecDeque<(Duration, Vec<u8>)>,
    commands: u64,
    faults: Vec<Fault>,
    banner: Option<String>,
    disconnected: bool,
    /// The host that sent the pending `A`/`R` hung up: its reply goes to no one.
    orphan_block: bool,
    /// Held stopped from outside the host's line ([`FlirEmu::set_held`]).
    held: bool,
}

impl FlirEmu {
    /// A unit of `model` on a serial line, just powered up and homed, no faults.
    pub fn new(model: FlirModel) -> FlirEmu {
        FlirEmu::with(model, Framing::Serial, &FaultSpec::none())
    }

    /// A unit of `model` with `framing` and injected `faults`.
    pub fn with(model: FlirModel, framing: Framing, faults: &FaultSpec) -> FlirEmu {
        let axes = [AxisState::new(&model.pan), AxisState::new(&model.tilt)];
        let mut emu = FlirEmu {
            framing,
            now: Duration::ZERO,
            axes,
            echo: false,
            verbose: false,
            velocity_mode: false,
            slaved: false,
            limits: Limits::Enabled,
            token: Vec::new(),
            queue: VecDeque::new(),
            block: None,
            out: VecDeque::new(),
            commands: 0,
            faults: faults.faults().to_vec(),
            banner: (framing == Framing::Tcp).then(|| default_banner(&model)),
            disconnected: false,
            orphan_block: false,
            held: false,
            model,
        };
        for f in faults.faults() {
            match f {
                Fault::Verbose => emu.verbose = true,
                Fault::Echo => emu.echo = true,
                Fault::Boot { seconds } => {
                    emu.block = Some(Block::Boot {
                        until: secs(*seconds),
                    })
                }
                Fault::Banner(text) => {
                    emu.banner = Some(text.clone().unwrap_or_else(|| default_banner(&emu.model)))
                }
                _ => {}
            }
        }
        emu
    }

    /// The model emulated.
    pub fn model(&self) -> &FlirModel {
        &self.model
    }

    /// True positions (pan, tilt) in positions, unrounded: what the mechanism is doing, for
    /// tests to compare with what the driver reports.
    pub fn positions(&self) -> [f64; 2] {
        [self.axes[0].motion.x, self.axes[1].motion.x]
    }

    /// True speeds (pan, tilt) in positions/s.
    pub fn speeds(&self) -> [f64; 2] {
        [self.axes[0].motion.v, self.axes[1].motion.v]
    }

    /// Whether pure velocity mode (`CV`) is on.
    pub fn velocity_mode(&self) -> bool {
        self.velocity_mode
    }

    /// Commands received since power-up.
    pub fn commands_received(&self) -> u64 {
        self.commands
    }

    /// Move the unit's clock to `now` (its motion, limit stops and pending replies run up to
    /// then; output stays queued for the next [`Emulator::poll`]). For observers of a unit
    /// served on the wall clock (a digital twin rendering from its pose): a `now` at or before
    /// the unit's clock does nothing, so observers and the server may interleave freely.
    ///
    /// ```
    /// use std::time::Duration;
    /// use sightline_ptu::emu::Emulator;
    /// use sightline_ptu::flir::{FlirEmu, FlirModel};
    /// let mut emu = FlirEmu::new(FlirModel::d46());
    /// emu.receive(Duration::ZERO, b"cv ps1000 ");
    /// // 1000 positions/s reached after 0.5 s at 2000 positions/s²: 250 + 500 positions at 1 s.
    /// emu.advance(Duration::from_secs(1));
    /// assert!((emu.positions()[0] - 750.0).abs() < 1e-9);
    /// let mut out = Vec::new();
    /// emu.poll(Duration::from_secs(1), &mut out);
    /// assert_eq!(out, b"*\r\n*\r\n"); // the replies were kept for the host
    /// ```
    pub fn advance(&mut self, now: Duration) {
        if !self.disconnected {
            self.advance_to(now);
        }
    }

    /// Put the axes at `positions` (positions), at rest: a test fixture for "the unit is
    /// somewhere".
    pub fn place(&mut self, positions: [f64; 2]) {
        for (a, p) in self.axes.iter_mut().zip(positions) {
            a.motion.x = p;
            a.motion.v = 0.0;
            a.motion.goal = Goal::Velocity(0.0);
        }
    }

    /// Hold the unit stopped from outside the host's line (an emergency stop, a console's halt
    /// button): at once both axes halt as the host's `H` halts them (the same code: each
    /// decelerates to rest at its acceleration; in velocity mode its speed is set to 0), and
    /// while held every command is answered as usual but followed by that halt, so the axes
    /// stay at rest whatever the host sends. Nothing is written on the line. `false` releases
    /// the hold; the unit then moves on the host's next motion command.
    ///
    /// ```
    /// use std::time::Duration;
    /// use sightline_ptu::emu::Emulator;
    /// use sightline_ptu::flir::{FlirEmu, FlirModel};
    /// let s = Duration::from_secs;
    /// let mut emu = FlirEmu::new(FlirModel::d46());
    /// emu.receive(s(0), b"cv ps500 ");
    /// emu.advance(s(1));
    /// assert_eq!(emu.speeds()[0], 500.0);
    /// emu.set_held(s(1), true);
    /// emu.advance(s(2)); // 500 pos/s at 2000 pos/s²: at rest after 0.25 s
    /// assert_eq!(emu.speeds()[0], 0.0);
    /// emu.receive(s(2), b"ps400 "); // answered, not obeyed
    /// emu.advance(s(3));
    /// assert_eq!(emu.speeds()[0], 0.0);
    /// let mut out = Vec::new();
    /// emu.poll(s(3), &mut out);
    /// assert_eq!(out, b"*\r\n*\r\n*\r\n");
    /// emu.set_held(s(3), false);
    /// emu.receive(s(3), b"ps400 ");
    /// emu.advance(s(4));
    /// assert_eq!((emu.is_held(), emu.speeds()[0]), (false, 400.0));
    /// ```
    pub fn set_held(&mut self, now: Duration, held: bool) {
        self.advance(now);
        self.held = held;
        if held {
            for i in 0..2 {
                self.halt_axis(i);
            }
        }
    }

    /// Whether the unit is held stopped ([`FlirEmu::set_held`]).
    pub fn is_held(&self) -> bool {
        self.held
    }

    fn frame(&self, echo: &[u8], body: &str) -> Vec<u8> {
        let mut v = Vec::with_capacity(body.len() + echo.len() + 4);
        if self.framing == Framing::Tcp {
            v.push(b'\n');
        }
        if self.echo && !echo.is_empty() {
            v.extend_from_slice(echo);
            v.push(b' ');
        }
        v.extend_from_slice(body.as_bytes());
        v.extend_from_slice(b"\r\n");
        v
    }

    /// Queue `bytes` for output at `at` (never before what is already queued).
    fn emit_at(&mut self, at: Duration, bytes: Vec<u8>) {
        let at = self.out.back().map_or(at, |&(t, _)| t.max(at));
        self.out.push_back((at, bytes));
    }

    /// Queue the reply to command `index`, applying its faults.
    fn reply(&mut self, index: u64, bytes: Vec<u8>) {
        let mut at = self.now;
        let mut before = Vec::new();
        let mut send = true;
        for f in &self.faults {
            match f {
                Fault::Drop { at: i } if *i == index => send = false,
                Fault::Late { at: i, seconds } if *i == index => at += secs(*seconds),
                Fault::Garbage { at: i, bytes } if *i == index => before.extend_from_slice(bytes),
                Fault::Marker { at: i, axis } if *i == index => {
                    before.extend_from_slice(&[b'!', *axis as u8])
                }
                _ => {}
            }
        }
        if !before.is_empty() {
            self.emit_at(self.now, before);
        }
        if send {
            self.emit_at(at, bytes);
        }
    }

    fn settle_time(&self) -> Option<f64> {
        let mut worst: f64 = 0.0;
        for a in &self.axes {
            worst = worst.max(a.motion.time_to_settle(HORIZON)?);
        }
        Some(worst)
    }

    /// The next instant at which the unit's state changes on its own.
    fn internal_event(&self) -> Option<Duration> {
        let mut best: Option<Duration> = None;
        let mut consider = |t: Duration| best = Some(best.map_or(t, |b| b.min(t)));
        match &self.block {
            Some(Block::Await { .. }) => {
                if let Some(s) = self.settle_time() {
                    consider(self.now + secs(s).max(Duration::from_nanos(1)));
                }
            }
            Some(Block::Reset { until, .. }) | Some(Block::Boot { until }) => consider(*until),
            None => {}
        }
        for a in &self.axes {
            if let Some(t) = a.motion.time_to_stop_hit(a.stops(), HORIZON) {
                consider(self.now + secs(t).max(Duration::from_nanos(1)));
            }
        }
        best
    }

    /// Move the unit's clock to `t`, stepping through its own events on the way.
    fn advance_to(&mut self, t: Duration) {
        if t <= self.now {
            return;
        }
        // Bounded: events are strictly increasing; a unit has a handful per second at most.
        for _ in 0..10_000 {
            match self.internal_event() {
                Some(te) if te <= t => self.step_to(te),
                _ => break,
            }
        }
        self.step_to(t);
    }

    fn step_to(&mut self, t: Duration) {
        if t > self.now {
            let dt = (t - self.now).as_secs_f64();
            self.now = t;
            for i in 0..2 {
                let stops = self.axes[i].stops();
                if self.axes[i].motion.advance(dt, Some(stops)).is_some() {
                    let marker = if i == 0 { b"!P" } else { b"!T" };
                    self.emit_at(t, marker.to_vec());
                    if self.velocity_mode {
                        self.axes[i].speed = 0;
                    }
                }
            }
        }
        self.check_block();
    }

    fn check_block(&mut self) {
        let done = match &self.block {
            None => return,
            Some(Block::Await { .. }) => self.axes.iter().all(|a| a.motion.settled()),
            Some(Block::Reset { until, .. }) | Some(Block::Boot { until }) => self.now >= *until,
        };
        if !done {
            return;
        }
        // When the host that asked hung up, the motion or reset still happens; the reply is lost.
        let orphan = std::mem::take(&mut self.orphan_block);
        match self.block.take() {
            Some(Block::Await { index, echo }) if !orphan => {
                let r = self.frame(&echo, "*");
                self.reply(index, r);
            }
            Some(Block::Await { .. }) => {}
            Some(Block::Reset {
                index,
                echo,
                pan,
                tilt,
                ..
            }) => {
                let mut body = String::new();
                if tilt {
                    body.push_str("!T!T");
                }
                if pan {
                    body.push_str("!P!P");
                }
                body.push('*');
                for (i, reset) in [pan, tilt].into_iter().enumerate() {
                    if reset {
                        let a = &mut self.axes[i];
                        a.motion = Axis::new(0.0, a.motion.accel);
                    }
                }
                if !orphan {
                    let r = self.frame(&echo, &body);
                    self.reply(index, r);
                }
            }
            Some(Block::Boot { .. }) => {
                let r = self.frame(b"", "!T!T!P!P*");
                self.emit_at(self.now, r);
            }
            None => {}
        }
        self.run_queue();
    }

    fn run_queue(&mut self) {
        while self.block.is_none() {
            let Some(token) = self.queue.pop_front() else {
                break;
            };
            self.execute(token);
            if self.disconnected {
                return;
            }
        }
    }

    fn execute(&mut self, token: Vec<u8>) {
        self.commands += 1;
        let index = self.commands;
        if self
            .faults
            .iter()
            .any(|f| matches!(f, Fault::Disconnect { at } if *at == index))
        {
            self.disconnected = true;
            self.queue.clear();
            self.out.clear();
            return;
        }
        let upper = String::from_utf8_lossy(&token).to_ascii_uppercase();
        let split = upper
            .find(|c: char| !c.is_ascii_alphabetic())
            .unwrap_or(upper.len());
        let (name, arg) = upper.split_at(split);
        if name.is_empty() {
            let r = self.frame(&token, "! Illegal Command Entered");
            self.reply(index, r);
            return;
        }
        let arg = if arg.is_empty() {
            None
        } else {
            match arg.parse::<i64>() {
                Ok(n) => Some(n),
                Err(_) => {
                    let r = self.frame(&token, "! Illegal argument");
                    self.reply(index, r);
                    return;
                }
            }
        };
        // `None`: the reply is deferred (A, R).
        if let Some(body) = self.command(name, arg, index, &token) {
            let r = self.frame(&token, &body);
            self.reply(index, r);
        }
        if self.held {
            for i in 0..2 {
                self.halt_axis(i);
            }
        }
    }

    /// Execute one command; `Some(reply body)`, or `None` when the reply is deferred.
    fn command(&mut self, name: &str, arg: Option<i64>, index: u64, echo: &[u8]) -> Option<String> {
        const ILLEGAL: &str = "! Illegal Command Entered";
        let ok = || Some("*".to_string());
        let value = |terse: String, verbose: String, v: bool| {
            Some(format!("* {}", if v { verbose } else { terse }))
        };
        let v = self.verbose;
        // Axis commands: P* / T*.
        if let Some((axis, rest)) = name
            .strip_prefix('P')
            .map(|r| (0usize, r))
            .or_else(|| name.strip_prefix('T').map(|r| (1usize, r)))
        {
            let word = if axis == 0 { "Pan" } else { "Tilt" };
            let lower = if axis == 0 { "pan" } else { "tilt" };
            let a = &self.axes[axis];
            match (rest, arg) {
                ("P" | "O", None) => {
                    let p = a.position();
                    return value(p.to_string(), format!("Current {lower} position is {p}"), v);
                }
                ("P", Some(n)) => return self.set_position(axis, n, echo),
                ("O", Some(n)) => {
                    let target = a.position().saturating_add(n);
                    return self.set_position(axis, target, echo);
                }
                ("R", None) => {
                    let r = a.model.resolution_arcsec;
                    return value(
                        r.to_string(),
                        format!("{r} seconds arc per {word} position"),
                        v,
                    );
                }
                ("N", None) => {
                    let n = a.model.min;
                    return value(n.to_string(), format!("Minimum {word} position is {n}"), v);
                }
                ("X", None) => {
                    let n = a.model.max;
                    return value(n.to_string(), format!("Maximum {word} position is {n}"), v);
                }
                ("NU", None) => {
                    let n = a.user_min;
                    return value(
                        n.to_string(),
                        format!("Minimum user {word} position is {n}"),
                        v,
                    );
                }
                ("XU", None) => {
                    let n = a.user_max;
                    return value(
                        n.to_string(),
                        format!("Maximum user {word} position is {n}"),
                        v,
                    );
                }
                ("NU", Some(n)) => {
                    self.axes[axis].user_min = n.max(self.axes[axis].model.min);
                    return ok();
                }
                ("XU", Some(n)) => {
                    self.axes[axis].user_max = n.min(self.axes[axis].model.max);
                    return ok();
                }
                ("S", None) => {
                    let s = a.speed;
                    return value(
                        s.to_string(),
                        format!("Target {word} speed is {s} positions/sec"),
                        v,
                    );
                }
                ("S", Some(n)) => return self.set_speed(axis, n),
                ("D", None) => {
                    let s = a.motion.v.round() as i64;
                    return value(
                        s.to_string(),
                        format!("Current {word} speed is {s} positions/sec"),
                        v,
                    );
                }
                ("D", Some(n)) => {
                    let target = a.speed.saturating_add(n);
                    return self.set_speed(axis, target);
                }
                ("A", None) => {
                    let s = a.motion.accel as i64;
                    return value(
                        s.to_string(),
                        format!("{word} acceleration is {s} positions/sec^2"),
                        v,
                    );
                }
                ("A", Some(n)) => {
                    if n <= 0 {
                        return Some("! Illegal argument".into());
                    }
                    self.axes[axis].motion.accel = n as f64;
                    return ok();
                }
                ("B", None) => {
                    let s = a.base;
                    return value(
                        s.to_string(),
                        format!("{word} base speed is {s} positions/sec"),
                        v,
                    );
                }
                ("B", Some(n)) => {
                    if n < a.lower || n > a.upper {
                        return Some(format!(
                            "! {word} base speed must be within {} and {} pos/sec",
                            a.lower, a.upper
                        ));
                    }
                    self.axes[axis].base = n;
                    return ok();
                }
                ("U", None) => {
                    let s = a.upper;
                    return value(
                        s.to_string(),
                        format!("Maximum {word} speed is {s} positions/sec"),
                        v,
                    );
                }
                ("U", Some(n)) => {
                    if n <= a.lower {
                        return Some("! Illegal argument".into());
                    }
                    self.axes[axis].upper = n;
                    return ok();
                }
                ("L", None) => {
                    let s = a.lower;
                    return value(
                        s.to_string(),
                        format!("Minimum {word} speed is {s} positions/sec"),
                        v,
                    );
                }
                ("L", Some(n)) => {
                    if n < 0 || n >= a.upper {
                        return Some("! Illegal argument".into());
                    }
                    self.axes[axis].lower = n;
                    return ok();
                }
                _ => {}
            }
        }
        match (name, arg) {
            ("H", None) => {
                for i in 0..2 {
                    self.halt_axis(i);
                }
                ok()
            }
            ("HP", None) => {
                self.halt_axis(0);
                ok()
            }
            ("HT", None) => {
                self.halt_axis(1);
                ok()
            }
            ("C", None) => {
                let (t, verb) = if self.velocity_mode {
                    ("pure velocity", "Pure Velocity speed control mode")
                } else {
                    ("independent", "Independent speed control mode")
                };
                value(t.into(), verb.into(), v)
            }
            ("CI", None) | ("CV", None) => {
                self.velocity_mode = name == "CV";
                for a in &mut self.axes {
                    a.motion.goal = Goal::Velocity(0.0);
                    if !self.velocity_mode {
                        a.speed = a.speed.abs().clamp(a.lower.max(1), a.upper);
                    } else {
                        a.speed = 0;
                    }
                }
                ok()
            }
            ("I", None) => {
                self.slaved = false;
                ok()
            }
            ("S", None) => {
                self.slaved = true;
                ok()
            }
            ("IQ", None) => {
                let (t, verb) = if self.slaved {
                    ("S", "Slaved execution mode")
                } else {
                    ("I", "Immediate execution mode")
                };
                value(t.into(), verb.into(), v)
            }
            ("A", None) => {
                for i in 0..2 {
                    if let Some(p) = self.axes[i].pending.take() {
                        let speed = self.axes[i].speed.unsigned_abs().max(1) as f64;
                        self.axes[i].motion.goal = Goal::Position {
                            target: p as f64,
                            speed,
                        };
                    }
                }
                self.block = Some(Block::Await {
                    index,
                    echo: echo.to_vec(),
                });
                self.check_block();
                None
            }
            ("E", None) => {
                let t = if self.echo {
                    "Echoing ON"
                } else {
                    "Echoing OFF"
                };
                value(t.into(), t.into(), v)
            }
            ("EE", None) | ("ED", None) => {
                self.echo = name == "EE";
                ok()
            }
            ("F", None) => {
                let t = if self.verbose {
                    "ASCII verbose mode"
                } else {
                    "ASCII terse mode"
                };
                value(t.into(), t.into(), v)
            }
            ("FV", None) | ("FT", None) => {
                self.verbose = name == "FV";
                ok()
            }
            ("L", None) => {
                let (t, verb) = match self.limits {
                    Limits::Enabled => ("E", "Limits enabled"),
                    Limits::Disabled => ("D", "Limits disabled"),
                    Limits::User => ("U", "User limits enabled"),
                };
                value(t.into(), verb.into(), v)
            }
            ("LE", None) => {
                self.limits = Limits::Enabled;
                ok()
            }
            ("LD", None) => {
                self.limits = Limits::Disabled;
                ok()
            }
            ("LU", None) => {
                self.limits = Limits::User;
                ok()
            }
            ("R" | "RP" | "RT", None) => {
                let (pan, tilt) = match name {
                    "RP" => (true, false),
                    "RT" => (false, true),
                    _ => (true, true),
                };
                for (i, reset) in [pan, tilt].into_iter().enumerate() {
                    if reset {
                        self.axes[i].motion.goal = Goal::Velocity(0.0);
                        self.axes[i].pending = None;
                    }
                }
                let share = if pan && tilt { 1.0 } else { 0.5 };
                self.block = Some(Block::Reset {
                    index,
                    echo: echo.to_vec(),
                    until: self.now + secs(self.model.reset_seconds * share),
                    pan,
                    tilt,
                });
                None
            }
            ("RD" | "RE" | "DS" | "DR" | "DF", None) => ok(),
            ("V", None) => Some(format!("* {}", self.model.version)),
            ("VM", None) => match &self.model.model_text {
                Some(m) => Some(format!("* {m}")),
                None => Some(ILLEGAL.into()),
            },
            ("VS", None) => match &self.model.model_text {
                Some(_) => Some("* 0000001".into()),
                None => Some(ILLEGAL.into()),
            },
            ("O", None) => value("30.0,86,86,86".into(), "Input 30 VDC @ 86 degF".into(), v),
            _ => Some(ILLEGAL.into()),
        }
    }

    fn bounds(&self, axis: usize) -> Option<(i64, i64)> {
        let a = &self.axes[axis];
        match self.limits {
            Limits::Enabled => Some((a.model.min, a.model.max)),
            Limits::User => Some((a.user_min, a.user_max)),
            Limits::Disabled => None,
        }
    }

    fn set_position(&mut self, axis: usize, n: i64, _echo: &[u8]) -> Option<String> {
        let word = if axis == 0 { "Pan" } else { "Tilt" };
        if let Some((lo, hi)) = self.bounds(axis) {
            if n > hi {
                return Some(format!("! Maximum allowable {word} position is {hi}"));
            }
            if n < lo {
                return Some(format!("! Minimum allowable {word} position is {lo}"));
            }
        }
        let a = &mut self.axes[axis];
        if self.slaved {
            a.pending = Some(n);
        } else {
            let speed = a.speed.unsigned_abs().max(1) as f64;
            a.motion.goal = Goal::Position {
                target: n as f64,
                speed,
            };
        }
        Some("*".into())
    }

    fn set_speed(&mut self, axis: usize, n: i64) -> Option<String> {
        let word = if axis == 0 { "Pan" } else { "Tilt" };
        let a = &mut self.axes[axis];
        if n.unsigned_abs() > a.upper.unsigned_abs() {
            return Some(format!("! {word} speed cannot exceed {} pos/sec", a.upper));
        }
        if self.velocity_mode {
            // Signed: the sign is the direction. Zero stops the axis (accepted here; whether a
            // real D46 accepts `PS0` in CV is an open point of the notes).
            a.speed = n;
            a.motion.goal = Goal::Velocity(n as f64);
        } else {
            if n < a.lower {
                return Some(format!(
                    "! Motor speed cannot be less than {} pos/sec",
                    a.lower
                ));
            }
            a.speed = n;
            if let Goal::Position { target, .. } = a.motion.goal {
                a.motion.goal = Goal::Position {
                    target,
                    speed: n as f64,
                };
            }
        }
        Some("*".into())
    }

    fn halt_axis(&mut self, axis: usize) {
        let a = &mut self.axes[axis];
        a.motion.goal = Goal::Velocity(0.0);
        a.pending = None;
        if self.velocity_mode {
            a.speed = 0;
        }
    }
}

/// The model's banner, or its version line followed by `Initializing...`.
fn default_banner(model: &FlirModel) -> String {
    if model.banner.is_empty() {
        format!("{}\r\nInitializing...", model.version)
    } else {
        model.banner.clone()
    }
}

crate::emu::queued_by_fields!(FlirEmu);

impl Emulator for FlirEmu {
    fn receive(&mut self, now: Duration, bytes: &[u8]) {
        if !self.wake(now) {
            return;
        }
        if matches!(self.block, Some(Block::Boot { .. })) {
            return; // homing at power-up: input is lost
        }
        for &b in bytes {
            if matches!(b, b' ' | b'\r' | b'\n') {
                if !self.token.is_empty() {
                    let t = std::mem::take(&mut self.token);
                    self.queue.push_back(t);
                }
            } else if self.token.len() < MAX_TOKEN {
                self.token.push(b);
            }
        }
        self.run_queue();
    }

    fn poll(&mut self, now: Duration, out: &mut Vec<u8>) {
        self.poll_queued(now, out);
    }

    fn next_event(&self) -> Option<Duration> {
        if self.disconnected {
            return None;
        }
        let out = self.out.front().map(|&(t, _)| t).filter(|&t| t > self.now);
        match (out, self.internal_event()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    fn connected(&mut self, now: Duration) {
        self.advance_to(now);
        if let Some(banner) = self.banner.clone() {
            let mut v = Vec::new();
            v.extend_from_slice(banner.as_bytes());
            v.extend_from_slice(b"\r\n");
            self.emit_at(self.now, v);
        }
    }

    fn disconnected(&self) -> bool {
        self.disconnected
    }

    /// The mechanism keeps its pose, speeds and modes (echo, feedback, velocity mode, limits);
    /// queued output and a half-received command are dropped, the reply to a pending `A`/`R`
    /// will not be sent, and a link cut by `disconnect@N` can be opened again. Commands
    /// already received still execute, and fault indices keep counting from power-up.
    fn hang_up(&mut self, now: Duration) {
        if !self.disconnected {
            self.advance_to(now);
        }
        self.out.clear();
        self.token.clear();
        if matches!(self.block, Some(Block::Await { .. } | Block::Reset { .. })) {
            self.orphan_block = true;
        }
        self.disconnected = false;
    }
}
