//! The FLIR / Directed Perception PTU driver.

use std::f64::consts::PI;
use std::time::Duration;

use sightline_head::{
    Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase, check_move, check_rates,
};

use super::reply::{Reply, first_number, parse_line};
use crate::transport::Transport;

/// Radians per arc-second.
const RAD_PER_ARCSEC: f64 = PI / (180.0 * 3600.0);

/// Timeouts and options of the FLIR driver.
#[derive(Debug, Clone, PartialEq)]
pub struct FlirConfig {
    /// How long to wait for a reply (beyond the bytes' time on the wire). The ROS driver uses
    /// 2 s on TCP and 4 s on serial (after 200 ms proved too short on slow ttys, its PR #26).
    pub reply_timeout: Duration,
    /// How long start-up may take in all, including a power-up reset (a D46 homes for
    /// several seconds; ROS flir_ptu #13 crashed when started during it).
    pub startup_timeout: Duration,
    /// "Quiet" means no byte for this long (draining banners and stale replies).
    pub quiet: Duration,
    /// How long `A` (await) and a reset may take.
    pub motion_timeout: Duration,
    /// Also read the actual speeds (`PD TD`) with every state read: θ̇ measured, at about
    /// 20 more bytes per step.
    pub measure_speed: bool,
    /// How many times a re-sync is tried before the link is declared lost.
    pub resync_attempts: u32,
}

impl Default for FlirConfig {
    fn default() -> FlirConfig {
        FlirConfig {
            reply_timeout: Duration::from_secs(2),
            startup_timeout: Duration::from_secs(40),
            quiet: Duration::from_millis(150),
            motion_timeout: Duration::from_secs(60),
            measure_speed: false,
            resync_attempts: 3,
        }
    }
}

/// One axis as the unit reports it (in its own positions).
#[derive(Debug, Clone, PartialEq)]
pub struct FlirAxisInfo {
    /// `PR`/`TR`: arc-seconds per position.
    pub resolution_arcsec: f64,
    /// `PN`/`TN`.
    pub min: i64,
    /// `PX`/`TX`.
    pub max: i64,
    /// `PL`/`TL` (positions/s).
    pub lower_speed: i64,
    /// `PU`/`TU` (positions/s).
    pub upper_speed: i64,
    /// `PA`/`TA` (positions/s²).
    pub accel: i64,
}

impl FlirAxisInfo {
    /// Radians per position.
    pub fn rad_per_position(&self) -> f64 {
        self.resolution_arcsec * RAD_PER_ARCSEC
    }

    /// The joint limits in rad and rad/s.
    pub fn joint_limits(&self) -> JointLimits {
        let r = self.rad_per_position();
        JointLimits {
            lower: self.min as f64 * r,
            upper: self.max as f64 * r,
            max_velocity: self.upper_speed as f64 * r,
        }
    }
}

/// What the unit said about itself at start-up.
#[derive(Debug, Clone, PartialEq)]
pub struct FlirUnitInfo {
    /// The `V` reply.
    pub version: String,
    /// The `VM` reply, where the firmware has it.
    pub model: Option<String>,
    /// Text received before the unit answered (a TCP banner, power-up text).
    pub banner: String,
    /// Pan (0) and tilt (1).
    pub axes: [FlirAxisInfo; 2],
}

/// Something the unit reported without being asked.
#[derive(Debug, Clone, PartialEq)]
pub enum FlirEvent {
    /// An unprompted `!P` (joint 0) or `!T` (joint 1): the axis ran into its limit and stopped.
    LimitHit {
        /// Joint index.
        joint: usize,
        /// When it was seen (s on the link's clock).
        t: f64,
    },
    /// A reset completion (`!T!T!P!P*`) that no command of ours asked for (a power-up homing).
    Reset {
        /// When it was seen (s).
        t: f64,
    },
}

/// What a reply must look like for the command sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expect {
    /// A setting command: a bare `*` (terse mode).
    Ack,
    /// A numeric query: `* <number>`.
    Number,
    /// A text query (`V`, `VM`): `* <text>`.
    Text,
}

/// Bytes and exchanges on the wire since the driver was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WireStats {
    /// Bytes written.
    pub bytes_out: u64,
    /// Bytes read.
    pub bytes_in: u64,
    /// Batches written (each one write, its replies read in order).
    pub exchanges: u64,
    /// Re-syncs performed.
    pub resyncs: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Unknown,
    Independent,
    Velocity,
}

/// A FLIR / Directed Perception pan-tilt unit over any [`Transport`].
///
/// - **Start-up** ([`FlirPtu::connect`]): drain the banner and any power-up text until quiet,
///   `ft ed ` (retried until the unit answers, so a unit still homing is waited for), drain,
///   `v `, `vm `, then one batch `pr tr pn px tn tx pu pl tu tl pa ta `, then `i ci `.
///   Resolutions and limits are always queried, never assumed.
/// - **One exchange in flight**: a batch of commands in one write, then exactly one reply per
///   command, read in order and checked against what the command must answer ([`Expect`]); the
///   echo (if any) must be the command. A reply that does not fit, or none within the deadline,
///   is an error **and** a re-sync (discard, drain until quiet, `ft ed pr `, check the three
///   replies, up to [`FlirConfig::resync_attempts`] times), so a late reply is never read as
///   the answer to a later command (ROS flir_ptu #29).
/// - `!P`/`!T` are stripped wherever they appear and kept as [`FlirEvent`]s.
/// - **Units**: radians and rad/s at the API; positions = `round(rad / (PR·π/648000))`.
/// - **Rates** ([`Head::apply_rates`]): pure velocity mode (`cv `) with signed `ps`/`ts`
///   (sent only when they change). [`Head::apply_and_read`] batches `pp tp [pd td] ps.. ts.. `
///   in one write: queries first, so their replies overlap the rest of the command on a
///   full-duplex line.
#[derive(Debug)]
pub struct FlirPtu<T> {
    link: T,
    info: HeadInfo,
    limits: Vec<JointLimits>,
    unit: FlirUnitInfo,
    config: FlirConfig,
    rx: Vec<u8>,
    events: Vec<FlirEvent>,
    mode: Mode,
    last_speed: [Option<i64>; 2],
    moving: bool,
    stats: WireStats,
    cmd_buf: String,
}

/// One command of a batch.
type Cmd = (String, Expect);

impl<T: Transport> FlirPtu<T> {
    /// Start up on `link` (the device string `device` names it in every error).
    pub fn connect(link: T, device: &str, config: FlirConfig) -> Result<FlirPtu<T>, HeadError> {
        let empty_axis = FlirAxisInfo {
            resolution_arcsec: 0.0,
            min: 0,
            max: 0,
            lower_speed: 0,
            upper_speed: 0,
            accel: 0,
        };
        let mut ptu = FlirPtu {
            link,
            info: HeadInfo::new(device, "flir"),
            limits: Vec::new(),
            unit: FlirUnitInfo {
                version: String::new(),
                model: None,
                banner: String::new(),
                axes: [empty_axis.clone(), empty_axis],
            },
            config,
            rx: Vec::new(),
            events: Vec::new(),
            mode: Mode::Unknown,
            last_speed: [None; 2],
            moving: false,
            stats: WireStats::default(),
            cmd_buf: String::new(),
        };
        ptu.start_up()?;
        Ok(ptu)
    }

    fn start_up(&mut self) -> Result<(), HeadError> {
        let deadline = self.link.now() + self.config.startup_timeout;
        let banner = self.drain_until_quiet(self.config.startup_timeout)?;
        self.unit.banner = String::from_utf8_lossy(&banner).trim().to_owned();
        // FT/ED until the unit answers both; a unit homing at power-up ignores input.
        let mut answered = false;
        while self.link.now() < deadline {
            let init = [("ft".into(), Expect::Ack), ("ed".into(), Expect::Ack)];
            match self.exchange_timed(&init, self.config.reply_timeout) {
                Ok(_) => {
                    answered = true;
                    break;
                }
                Err(e @ HeadError::Disconnected { .. }) => return Err(e),
                Err(_) => {
                    self.drain_until_quiet(self.config.reply_timeout)?;
                }
            }
        }
        if !answered {
            return Err(HeadError::Timeout {
                head: self.info.device.clone(),
                command: "ft ed (start-up; is the unit powered, on this port, at this baud?)"
                    .into(),
                timeout_ms: self.config.startup_timeout.as_millis() as u64,
            });
        }
        self.drain_until_quiet(self.config.reply_timeout)?;
        let v = self.retrying(&[("v".into(), Expect::Text)])?;
        self.unit.version = ok_text(&v[0]).unwrap_or_default();
        let vm = self.retrying(&[("vm".into(), Expect::Text)])?;
        self.unit.model = ok_text(&vm[0]);
        let names = [
            "pr", "tr", "pn", "px", "tn", "tx", "pu", "pl", "tu", "tl", "pa", "ta",
        ];
        let batch: Vec<Cmd> = names
            .iter()
            .map(|n| (n.to_string(), Expect::Number))
            .collect();
        let r = self.retrying(&batch)?;
        let mut vals = [0f64; 12];
        for (i, (reply, name)) in r.iter().zip(names).enumerate() {
            vals[i] = match reply {
                Ok(text) => first_number(text).unwrap_or(f64::NAN),
                Err(msg) => return Err(self.refused(name, msg)),
            };
        }
        for (axis, k) in [(0usize, 0usize), (1, 1)] {
            let a = FlirAxisInfo {
                resolution_arcsec: vals[k],
                min: vals[2 + 2 * k] as i64,
                max: vals[3 + 2 * k] as i64,
                upper_speed: vals[6 + 2 * k] as i64,
                lower_speed: vals[7 + 2 * k] as i64,
                accel: vals[10 + k] as i64,
            };
            let axis_name = if axis == 0 { "pan" } else { "tilt" };
            if !(a.resolution_arcsec.is_finite() && a.resolution_arcsec > 0.0) {
                return Err(self.device_error(format!(
                    "{axis_name} resolution {} arc-s/position is not a positive number",
                    vals[k]
                )));
            }
            if a.min >= a.max {
                return Err(
                    self.device_error(format!("{axis_name} limits {}..{} are empty", a.min, a.max))
                );
            }
            if a.upper_speed <= 0 || a.lower_speed > a.upper_speed {
                return Err(self.device_error(format!(
                    "{axis_name} speed bounds {}..{} positions/s are not usable",
                    a.lower_speed, a.upper_speed
                )));
            }
            self.unit.axes[axis] = a;
        }
        self.limits = self
            .unit
            .axes
            .iter()
            .map(FlirAxisInfo::joint_limits)
            .collect();
        self.info.firmware = Some(self.unit.version.clone()).filter(|s| !s.is_empty());
        self.info.model = self.unit.model.clone();
        self.retrying(&[("i".into(), Expect::Ack), ("ci".into(), Expect::Ack)])?
            .into_iter()
            .zip(["i", "ci"])
            .try_for_each(|(r, c)| r.map(|_| ()).map_err(|m| self.refused(c, &m)))?;
        self.mode = Mode::Independent;
        Ok(())
    }

    /// What the unit reported at start-up.
    pub fn unit_info(&self) -> &FlirUnitInfo {
        &self.unit
    }

    /// Unprompted events seen so far, removed from the driver.
    pub fn take_events(&mut self) -> Vec<FlirEvent> {
        std::mem::take(&mut self.events)
    }

    /// Bytes and exchanges so far.
    pub fn wire_stats(&self) -> WireStats {
        self.stats
    }

    /// The link (e.g. to advance an in-memory link's clock).
    pub fn link(&self) -> &T {
        &self.link
    }

    /// The link, mutably.
    pub fn link_mut(&mut self) -> &mut T {
        &mut self.link
    }

    /// The driver's options.
    pub fn config(&self) -> &FlirConfig {
        &self.config
    }

    fn device_error(&self, message: String) -> HeadError {
        HeadError::Device {
            head: self.info.device.clone(),
            message,
            source: None,
        }
    }

    fn refused(&self, command: &str, message: &str) -> HeadError {
        HeadError::Refused {
            head: self.info.device.clone(),
            command: command.to_owned(),
            // The unit's text may hold a bare CR inside a line (fuzz finding
            // `flir_driver/carriage_return_inside_an_error_reply`): the message stays one line.
            message: message.escape_debug().to_string(),
        }
    }

    fn now_s(&self) -> f64 {
        self.link.now().as_secs_f64()
    }

    /// Send a batch of commands and read one reply per command. Each element of the result is
    /// the unit's answer: `Ok(text after '*')` or `Err(message after '!')`. On a timeout or a
    /// reply that does not fit, re-syncs and returns the error.
    pub fn exchange(&mut self, cmds: &[Cmd]) -> Result<Vec<Result<String, String>>, HeadError> {
        self.exchange_or_resync(cmds, self.config.reply_timeout)
            .map(|(r, _)| r)
    }

    /// [`FlirPtu::exchange_timed`]; on a timeout or a reply that does not fit (anything but a
    /// lost link), re-syncs and returns the error.
    fn exchange_or_resync(
        &mut self,
        cmds: &[Cmd],
        timeout: Duration,
    ) -> Result<(Vec<Result<String, String>>, Duration), HeadError> {
        match self.exchange_timed(cmds, timeout) {
            Ok(x) => Ok(x),
            Err(e) => {
                if !matches!(e, HeadError::Disconnected { .. }) {
                    self.resync()?;
                }
                Err(e)
            }
        }
    }

    /// [`FlirPtu::exchange`], retried once after a re-sync (start-up and one-off commands).
    fn retrying(&mut self, cmds: &[Cmd]) -> Result<Vec<Result<String, String>>, HeadError> {
        match self.exchange(cmds) {
            Ok(r) => Ok(r),
            Err(e @ HeadError::Disconnected { .. }) => Err(e),
            Err(_) => self.exchange(cmds),
        }
    }

    /// Write the batch; returns the replies and the time the write started (link clock).
    fn exchange_timed(
        &mut self,
        cmds: &[Cmd],
        timeout: Duration,
    ) -> Result<(Vec<Result<String, String>>, Duration), HeadError> {
        self.cmd_buf.clear();
        for (c, _) in cmds {
            self.cmd_buf.push_str(c);
            self.cmd_buf.push(' ');
        }
        let t_write = self.link.now();
        let bytes = std::mem::take(&mut self.cmd_buf);
        let w = self.link.write_all(bytes.as_bytes());
        self.stats.bytes_out += bytes.len() as u64;
        self.stats.exchanges += 1;
        self.cmd_buf = bytes;
        w.map_err(|e| e.into_head(&self.info.device))?;
        // Deadline: the timeout plus the time the batch and its replies take on the wire
        // (about 12 bytes per reply).
        let wire = self.link.byte_time() * (self.cmd_buf.len() + 12 * cmds.len()) as u32;
        let deadline = t_write + timeout + wire;
        let mut out = Vec::with_capacity(cmds.len());
        for (cmd, expect) in cmds {
            let reply = self.read_reply(cmd, *expect, deadline)?;
            out.push(reply);
        }
        Ok((out, t_write))
    }

    /// Read lines until one holds a reply; check it answers `cmd`.
    fn read_reply(
        &mut self,
        cmd: &str,
        expect: Expect,
        deadline: Duration,
    ) -> Result<Result<String, String>, HeadError> {
        // Bounded by the deadline; the count bounds a unit spewing text forever.
        for _ in 0..256 {
            let Some(raw) = self.read_line(deadline)? else {
                return Err(HeadError::Timeout {
                    head: self.info.device.clone(),
                    command: cmd.to_owned(),
                    timeout_ms: self.config.reply_timeout.as_millis() as u64,
                });
            };
            let text = String::from_utf8_lossy(&raw).into_owned();
            let line = parse_line(&text);
            let t = self.now_s();
            if line.is_reset_completion() {
                self.events.push(FlirEvent::Reset { t });
                continue;
            }
            for m in &line.markers {
                self.events.push(FlirEvent::LimitHit {
                    joint: usize::from(*m == 'T'),
                    t,
                });
            }
            let Some(reply) = line.reply else {
                continue; // blank, marker-only or spontaneous verbose text
            };
            if !line.echo.is_empty() && !line.echo.eq_ignore_ascii_case(cmd) {
                return Err(self.device_error(format!(
                    "reply `{}` echoes another command than `{cmd}` (out of step)",
                    text.trim().escape_debug()
                )));
            }
            return match reply {
                Reply::Err(msg) => Ok(Err(msg.into_owned())),
                Reply::Ok(body) => {
                    let fits = match expect {
                        Expect::Ack => body.is_empty(),
                        Expect::Number => first_number(&body).is_some(),
                        Expect::Text => !body.is_empty(),
                    };
                    if fits {
                        Ok(Ok(body.into_owned()))
                    } else {
                        Err(self.device_error(format!(
                            "reply `{}` does not answer `{cmd}` (out of step)",
                            // A bare CR may sit inside a line (fuzz finding
                            // `flir_driver/carriage_return_inside_an_unexpected_reply`).
                            text.trim().escape_debug()
                        )))
                    }
                }
            };
        }
        Err(self.device_error(format!("no reply to `{cmd}` among 256 lines of text")))
    }

    /// One line (without its end), or `None` at the deadline.
    fn read_line(&mut self, deadline: Duration) -> Result<Option<Vec<u8>>, HeadError> {
        let mut buf = [0u8; 256];
        loop {
            if let Some(at) = self.rx.iter().position(|&b| b == b'\n') {
                let rest = self.rx.split_off(at + 1);
                let mut line = std::mem::replace(&mut self.rx, rest);
                line.pop();
                if line.last() == Some(&b'\r') {
                    line.pop();
                }
                return Ok(Some(line));
            }
            let now = self.link.now();
            if now >= deadline {
                return Ok(None);
            }
            self.receive(&mut buf, deadline - now)?;
            if self.rx.len() > 4096 {
                // A unit sending without line ends: keep the tail only.
                let cut = self.rx.len() - 1024;
                self.rx.drain(..cut);
            }
        }
    }

    /// Read what arrives within `timeout` (at most `buf.len()` bytes) and append it to the
    /// received text; returns the count (0: nothing came).
    fn receive(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, HeadError> {
        let n = self
            .link
            .read(buf, timeout)
            .map_err(|e| e.into_head(&self.info.device))?;
        self.stats.bytes_in += n as u64;
        self.rx.extend_from_slice(&buf[..n]);
        Ok(n)
    }

    /// Read and return everything until nothing arrives for [`FlirConfig::quiet`], for at most
    /// `max`.
    fn drain_until_quiet(&mut self, max: Duration) -> Result<Vec<u8>, HeadError> {
        let end = self.link.now() + max;
        let mut got = std::mem::take(&mut self.rx);
        let mut buf = [0u8; 256];
        while self.link.now() < end {
            let wait = self.config.quiet.min(end - self.link.now());
            let n = self
                .link
                .read(&mut buf, wait)
                .map_err(|e| e.into_head(&self.info.device))?;
            self.stats.bytes_in += n as u64;
            if n == 0 {
                break;
            }
            got.extend_from_slice(&buf[..n]);
        }
        // Markers in drained text are still events.
        let text = String::from_utf8_lossy(&got).into_owned();
        let t = self.now_s();
        for l in text.split('\n') {
            let line = parse_line(l);
            if line.is_reset_completion() {
                self.events.push(FlirEvent::Reset { t });
            } else {
                for m in &line.markers {
                    self.events.push(FlirEvent::LimitHit {
                        joint: usize::from(*m == 'T'),
                        t,
                    });
                }
            }
        }
        Ok(got)
    }

    /// Re-synchronise: discard, drain until quiet, `ft ed pr `, and check the three replies.
    pub fn resync(&mut self) -> Result<(), HeadError> {
        self.stats.resyncs += 1;
        let res = self.unit.axes[0].resolution_arcsec;
        for _ in 0..self.config.resync_attempts.max(1) {
            self.rx.clear();
            self.link
                .discard_input()
                .map_err(|e| e.into_head(&self.info.device))?;
            self.drain_until_quiet(self.config.reply_timeout)?;
            let check = [
                ("ft".to_string(), Expect::Ack),
                ("ed".to_string(), Expect::Ack),
                ("pr".to_string(), Expect::Number),
            ];
            match self.exchange_timed(&check, self.config.reply_timeout) {
                Ok((r, _)) => {
                    let pr = r[2].as_ref().ok().and_then(|t| first_number(t));
                    let acks = r[0].is_ok() && r[1].is_ok();
                    // Before start-up has read PR, any number will do.
                    if acks && pr.is_some_and(|p| res == 0.0 || (p - res).abs() < 1e-9) {
                        // The unit's speeds are unknown after a lost exchange: resend them.
                        self.last_speed = [None; 2];
                        return Ok(());
                    }
                }
                Err(e @ HeadError::Disconnected { .. }) => return Err(e),
                Err(_) => {}
            }
        }
        Err(HeadError::Disconnected {
            head: self.info.device.clone(),
            message: format!(
                "no coherent reply after {} re-sync attempts",
                self.config.resync_attempts.max(1)
            ),
        })
    }

    fn counts(&self, joint: usize, rad: f64) -> i64 {
        (rad / self.unit.axes[joint].rad_per_position()).round() as i64
    }

    fn rad(&self, joint: usize, counts: f64) -> f64 {
        counts * self.unit.axes[joint].rad_per_position()
    }

    /// Halt after a refused command if the unit was moving (best effort), then return `err`.
    fn refuse(&mut self, err: HeadError) -> HeadError {
        if self.moving {
            let _ = self.halt();
        }
        err
    }

    fn ensure_mode(&mut self, mode: Mode) -> Result<(), HeadError> {
        if self.mode == mode {
            return Ok(());
        }
        let cmd = if mode == Mode::Velocity { "cv" } else { "ci" };
        let r = self.exchange(&[(cmd.into(), Expect::Ack)])?;
        if let Err(m) = &r[0] {
            return Err(self.refused(cmd, m));
        }
        self.mode = mode;
        self.last_speed = [None; 2];
        Ok(())
    }

    /// Refuse `rates` ([`check_rates`], halting a moving unit) or switch to velocity mode.
    fn prepare_rates(&mut self, rates: &[f64]) -> Result<(), HeadError> {
        if let Err(e) = check_rates(&self.info.device, &self.limits, rates) {
            return Err(self.refuse(e));
        }
        self.ensure_mode(Mode::Velocity)
    }

    /// Exchange a batch that starts with [`FlirPtu::state_cmds`]; returns the replies and when
    /// the state was sampled (s, link clock): the unit samples `pp` when its delimiter arrives,
    /// 3 bytes after the write started.
    fn exchange_state(
        &mut self,
        cmds: &[Cmd],
    ) -> Result<(Vec<Result<String, String>>, f64), HeadError> {
        let (r, t_write) = self.exchange_or_resync(cmds, self.config.reply_timeout)?;
        Ok((r, (t_write + self.link.byte_time() * 3).as_secs_f64()))
    }

    /// Append the `ps`/`ts` commands for `rates` (rad/s) that differ from what the unit has.
    fn speed_cmds(&self, rates: &[f64], cmds: &mut Vec<Cmd>) -> [i64; 2] {
        let mut counts = [0i64; 2];
        for j in 0..2 {
            let c = self.counts(j, rates[j]).clamp(
                -self.unit.axes[j].upper_speed,
                self.unit.axes[j].upper_speed,
            );
            counts[j] = c;
            if self.last_speed[j] != Some(c) {
                let p = if j == 0 { 'p' } else { 't' };
                cmds.push((format!("{p}s{c}"), Expect::Ack));
            }
        }
        counts
    }

    fn state_cmds(&self, cmds: &mut Vec<Cmd>) {
        cmds.push(("pp".into(), Expect::Number));
        cmds.push(("tp".into(), Expect::Number));
        if self.config.measure_speed {
            cmds.push(("pd".into(), Expect::Number));
            cmds.push(("td".into(), Expect::Number));
        }
    }

    /// Parse the state replies (the first 2 or 4 of `r`) into `out`, stamped `t`.
    fn fill_state(
        &self,
        cmds: &[Cmd],
        r: &[Result<String, String>],
        t: f64,
        out: &mut JointState,
    ) -> Result<(), HeadError> {
        let mut v = [0f64; 4];
        let n = if self.config.measure_speed { 4 } else { 2 };
        for i in 0..n {
            match &r[i] {
                Ok(text) => v[i] = first_number(text).unwrap_or(f64::NAN),
                Err(m) => return Err(self.refused(&cmds[i].0, m)),
            }
        }
        let theta = [self.rad(0, v[0]), self.rad(1, v[1])];
        let dot = [self.rad(0, v[2]), self.rad(1, v[3])];
        out.set(&theta, self.config.measure_speed.then_some(&dot[..]), t);
        Ok(())
    }

    fn check_speed_replies(
        &mut self,
        cmds: &[Cmd],
        r: &[Result<String, String>],
        counts: [i64; 2],
    ) -> Result<(), HeadError> {
        for (c, reply) in cmds.iter().zip(r) {
            if let Err(m) = reply {
                let e = self.refused(&c.0, m);
                return Err(self.refuse(e));
            }
            if c.0.starts_with("ps") {
                self.last_speed[0] = Some(counts[0]);
            } else if c.0.starts_with("ts") {
                self.last_speed[1] = Some(counts[1]);
            }
        }
        self.moving = counts != [0, 0];
        Ok(())
    }

    /// Move to `positions` (rad), at `speed` (rad/s, both axes; `None`: the unit's current
    /// speed), in position mode; with `wait`, return once the unit reports the move done
    /// (`A`). Refused before sending anything when outside the unit's limits or speed bounds.
    pub fn goto(
        &mut self,
        positions: &[f64],
        speed: Option<f64>,
        wait: bool,
    ) -> Result<(), HeadError> {
        let a = &self.unit.axes;
        let min_speed = [0, 1].map(|j| a[j].lower_speed as f64 * a[j].rad_per_position());
        let checked = check_move(
            &self.info.device,
            &self.limits,
            &min_speed,
            positions,
            speed,
        );
        if let Err(e) = checked {
            return Err(self.refuse(e));
        }
        let mut cmds: Vec<Cmd> = Vec::new();
        if let Some(s) = speed {
            cmds.push((format!("ps{}", self.counts(0, s)), Expect::Ack));
            cmds.push((format!("ts{}", self.counts(1, s)), Expect::Ack));
        }
        self.ensure_mode(Mode::Independent)?;
        cmds.push((format!("pp{}", self.counts(0, positions[0])), Expect::Ack));
        cmds.push((format!("tp{}", self.counts(1, positions[1])), Expect::Ack));
        let r = self.exchange(&cmds)?;
        for (c, reply) in cmds.iter().zip(&r) {
            if let Err(m) = reply {
                let e = self.refused(&c.0, m);
                return Err(self.refuse(e));
            }
        }
        self.moving = true;
        if wait {
            self.await_motion()?;
        }
        Ok(())
    }

    /// `A`: wait until every pending move has finished.
    pub fn await_motion(&mut self) -> Result<(), HeadError> {
        let timeout = self.config.motion_timeout;
        let (r, _) = self.exchange_or_resync(&[("a".into(), Expect::Ack)], timeout)?;
        if let Err(m) = &r[0] {
            return Err(self.refused("a", m));
        }
        self.moving = false;
        Ok(())
    }

    /// Home: `pp0 tp0` and wait (not `R`, which recalibrates: ROS flir_ptu #30).
    pub fn home(&mut self) -> Result<(), HeadError> {
        self.goto(&[0.0, 0.0], None, true)
    }

    /// Reset (recalibrate) both axes with `r ` and wait for the `!T!T!P!P*` completion; the
    /// limits are queried again afterwards.
    pub fn reset(&mut self) -> Result<(), HeadError> {
        self.rx.clear();
        self.link
            .discard_input()
            .map_err(|e| e.into_head(&self.info.device))?;
        self.link
            .write_all(b"r ")
            .map_err(|e| e.into_head(&self.info.device))?;
        self.stats.bytes_out += 2;
        let deadline = self.link.now() + self.config.motion_timeout;
        let mut buf = [0u8; 64];
        // Wait for a `*` after the markers; the completion may come without a line end.
        loop {
            let text = String::from_utf8_lossy(&self.rx)
                .replace("!P", "")
                .replace("!T", "");
            if let Some(at) = text.find("! ") {
                if let Some(end) = text[at..].find('\n') {
                    let msg = text[at + 2..at + end].trim().to_owned();
                    self.rx.clear();
                    return Err(self.refused("r", &msg));
                }
            } else if text.contains('*') {
                self.rx.clear();
                break;
            }
            let now = self.link.now();
            if now >= deadline {
                let e = HeadError::Timeout {
                    head: self.info.device.clone(),
                    command: "r".into(),
                    timeout_ms: self.config.motion_timeout.as_millis() as u64,
                };
                self.resync()?;
                return Err(e);
            }
            self.receive(&mut buf, deadline - now)?;
        }
        self.drain_until_quiet(self.config.quiet * 2)?;
        self.events
            .retain(|e| !matches!(e, FlirEvent::Reset { .. }));
        self.moving = false;
        self.mode = Mode::Unknown;
        self.start_up()
    }
}

fn ok_text(r: &Result<String, String>) -> Option<String> {
    r.as_ref().ok().cloned().filter(|s| !s.is_empty())
}

impl<T: Transport> Head for FlirPtu<T> {
    fn info(&self) -> &HeadInfo {
        &self.info
    }

    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    fn time_base(&self) -> TimeBase {
        self.link.time_base()
    }

    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        let mut cmds = Vec::with_capacity(4);
        self.state_cmds(&mut cmds);
        let (r, t) = self.exchange_state(&cmds)?;
        self.fill_state(&cmds, &r, t, out)
    }

    fn apply_rates(&mut self, rates: &[f64], _dt: f64) -> Result<(), HeadError> {
        self.prepare_rates(rates)?;
        let mut cmds = Vec::with_capacity(2);
        let counts = self.speed_cmds(rates, &mut cmds);
        if cmds.is_empty() {
            return Ok(());
        }
        let r = self.exchange(&cmds)?;
        self.check_speed_replies(&cmds, &r, counts)
    }

    fn apply_and_read(
        &mut self,
        rates: &[f64],
        _dt: f64,
        out: &mut JointState,
    ) -> Result<(), HeadError> {
        self.prepare_rates(rates)?;
        let mut cmds = Vec::with_capacity(6);
        self.state_cmds(&mut cmds);
        let n_state = cmds.len();
        let counts = self.speed_cmds(rates, &mut cmds);
        let (r, t) = self.exchange_state(&cmds)?;
        self.check_speed_replies(&cmds[n_state..], &r[n_state..], counts)?;
        self.fill_state(&cmds, &r, t, out)
    }

    /// `PA`/`TA` (positions/s², read at start-up) in rad/s²; a figure the unit did not report
    /// (0) is an instant change (infinite).
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        Some(
            self.unit
                .axes
                .iter()
                .map(|a| {
                    if a.accel > 0 {
                        a.accel as f64 * a.rad_per_position()
                    } else {
                        f64::INFINITY
                    }
                })
                .collect(),
        )
    }

    fn halt(&mut self) -> Result<(), HeadError> {
        let r = self.exchange(&[("h".into(), Expect::Ack)])?;
        if let Err(m) = &r[0] {
            return Err(self.refused("h", m));
        }
        if self.mode == Mode::Velocity {
            self.last_speed = [Some(0); 2];
        }
        self.moving = false;
        Ok(())
    }
}
