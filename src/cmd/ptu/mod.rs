//! `sightline ptu`: drive a real or emulated pan-tilt unit from the command line. Glue only:
//! the operations are `sightline_ptu::open` calls, the output formats `sightline_ptu::report`.

mod args;

pub use args::Args;
use args::PtuCommand;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Result, anyhow};
use sightline_head::{JointState, TimeBase};
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::open::{self, OpenOptions, PtuHead};
use sightline_ptu::report::{CommandReport, CsvStream, Sample};

/// `e` as one line that starts with the device string.
pub(crate) fn named(device: &str, e: impl std::fmt::Display) -> anyhow::Error {
    let m = super::one_line(&e.to_string());
    if m.starts_with(device) {
        anyhow!(m)
    } else {
        anyhow!("{device}: {m}")
    }
}

/// Open the device, run the command, print its result. Any failure after the device is open
/// halts the unit before it is reported.
pub fn run(a: Args) -> Result<()> {
    let dev = a.device.as_str();
    let faults = FaultSpec::parse(a.faults.as_deref().unwrap_or("")).map_err(|e| named(dev, e))?;
    let rate = match a.command {
        PtuCommand::Jog { rate, .. } | PtuCommand::Watch { rate, .. } => Some(rate),
        _ => None,
    };
    // Every command that waits on the unit handles Ctrl-C: it halts the unit before exiting.
    let waits = rate.is_some()
        || matches!(
            a.command,
            PtuCommand::Goto { wait: true, .. } | PtuCommand::Home
        );
    if let Some(hz) = rate.filter(|hz| !(hz.is_finite() && *hz > 0.0)) {
        return Err(anyhow!(
            "{dev}: --rate {hz} Hz is not a positive sample rate"
        ));
    }
    let opts = OpenOptions {
        protocol: a.protocol.map(Into::into),
        baud: a.baud,
        head_file: a.head.clone(),
        faults,
        model: a.model.clone(),
        ..OpenOptions::default()
    };
    let mut head = open::open(dev, &opts).map_err(|e| named(dev, e))?;
    let stop = Arc::new(AtomicBool::new(false));
    if waits {
        let s = stop.clone();
        ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
            .map_err(|e| named(dev, format!("cannot install the Ctrl-C handler: {e}")))?;
    }
    execute(&mut *head, &a, &stop).map_err(|e| {
        // The unit halted if it was moving; a halt that fails too has nothing to add.
        let _ = head.halt();
        named(dev, e)
    })
}

fn execute(head: &mut dyn PtuHead, a: &Args, stop: &AtomicBool) -> Result<()> {
    let name = match a.command {
        PtuCommand::Info => {
            let info = head.unit_info()?;
            return print(a.json, &info, info.to_string());
        }
        PtuCommand::Goto { .. } => "goto",
        PtuCommand::Jog { .. } => "jog",
        PtuCommand::Halt => "halt",
        PtuCommand::Home => "home",
        PtuCommand::Watch { .. } => "watch",
    };
    let mut r = CommandReport::new(&a.device, name);
    match a.command {
        PtuCommand::Info => unreachable!("handled above"),
        PtuCommand::Goto {
            pan,
            tilt,
            speed,
            wait,
        } => {
            if wait {
                started(head, "moving; Ctrl-C halts");
                wait_for(head, &[pan, tilt], speed, stop)?;
            } else {
                head.goto(&[pan, tilt], speed, false)?;
            }
            r.target_rad = Some([pan, tilt]);
            r.speed_rad_s = speed;
            r.waited = Some(wait);
        }
        PtuCommand::Jog {
            pan_rate,
            tilt_rate,
            seconds,
            rate,
        } => {
            r.rates_rad_s = Some([pan_rate, tilt_rate]);
            r.rate_hz = Some(rate);
            r.seconds = Some(seconds);
            let rates = [pan_rate, tilt_rate];
            started(head, "jogging; Ctrl-C halts");
            let mut samples = Vec::new();
            let mut keep = |s: &JointState| samples.push(Sample::from(s));
            open::jog_with(head, &rates, seconds, 1.0 / rate, stop, &mut keep)?;
            r.samples = samples;
            r.interrupted = stop.load(Ordering::SeqCst);
            if r.interrupted {
                // Halted by the jog; report the state once the unit has come to rest.
                open::halt_and_settle(head, &mut JointState::default())?;
            }
        }
        PtuCommand::Halt => head.halt()?,
        PtuCommand::Home => {
            started(head, "homing; Ctrl-C halts");
            wait_for(head, &[0.0, 0.0], None, stop)?;
        }
        PtuCommand::Watch { rate, seconds } => {
            r.rate_hz = Some(rate);
            r.seconds = Some(seconds);
            return watch(head, a.json, (rate, seconds), r, stop);
        }
    }
    let mut s = JointState::default();
    head.read_state(&mut s)?;
    r.state = Some(Sample::from(&s));
    print(a.json, &r, r.to_string())
}

/// A waited move that Ctrl-C interrupts: the unit halted and at rest, then an error (one line,
/// non-zero exit) saying where it stopped.
fn wait_for(
    head: &mut dyn PtuHead,
    target: &[f64],
    speed: Option<f64>,
    stop: &AtomicBool,
) -> Result<()> {
    match open::goto_until(head, target, speed, stop)? {
        open::MoveEnd::Reached => Ok(()),
        open::MoveEnd::Halted => {
            let mut s = JointState::default();
            head.read_state(&mut s)?;
            Err(anyhow!(
                "interrupted (Ctrl-C) before the target: the unit halted at pan {:.6} rad, \
                 tilt {:.6} rad",
                s.theta[0],
                s.theta[1]
            ))
        }
    }
}

/// Stream the CSV (text) or collect the samples into one JSON object.
fn watch(
    head: &mut dyn PtuHead,
    json: bool,
    (hz, seconds): (f64, f64),
    mut r: CommandReport,
    stop: &AtomicBool,
) -> Result<()> {
    started(head, "watching; Ctrl-C stops and halts");
    let mut csv = (!json).then(|| CsvStream::new(std::io::stdout().lock()));
    let mut samples = Vec::new();
    open::watch_with(head, hz, seconds, stop, &mut |s| match csv.as_mut() {
        Some(csv) => csv.push(s),
        None => samples.push(Sample::from(s)),
    })?;
    if stop.load(Ordering::SeqCst) {
        // Ctrl-C: whatever the unit was doing (a goto without --wait) stops too.
        open::halt_and_settle(head, &mut JointState::default())?;
    }
    if let Some(csv) = csv {
        csv.finish()
            .map_err(|e| anyhow!("cannot write the CSV to stdout: {e}"))?;
    }
    if json {
        r.interrupted = stop.load(Ordering::SeqCst);
        r.state = samples.last().copied();
        r.samples = samples;
        println!("{}", serde_json::to_string(&r)?);
    }
    Ok(())
}

/// On the wall clock, say on stderr that a run has begun and Ctrl-C is handled (a script may
/// wait for this line before it sends SIGINT).
fn started(head: &dyn PtuHead, what: &str) {
    if head.time_base() != TimeBase::Simulated {
        eprintln!("{}: {what}", head.info().device);
    }
}

fn print(json: bool, value: &impl serde::Serialize, text: String) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(value)?);
    } else {
        println!("{text}");
    }
    Ok(())
}
