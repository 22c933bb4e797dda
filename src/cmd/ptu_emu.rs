//! `sightline ptu-emu`: serve an emulated unit on loopback TCP or a pseudo-terminal, for our own
//! `ptu` command, the ROS flir_ptu driver, ViSP or DynamixelSDK. Glue only: the servers and
//! the emulators are `sightline_ptu::server`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Result, anyhow};
use clap::ValueEnum;
use sightline_ptu::PtuError;
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::Framing;
use sightline_ptu::open::Protocol;
use sightline_ptu::server::{
    EmulatorSpec, PtyServer, ServeOptions, ServeStats, ServerControl, SharedUnit, TcpServer,
};

use super::ptu::named;

/// The protocol of a serial device or an emulator.
#[derive(Clone, Copy, ValueEnum)]
pub enum ProtocolArg {
    /// FLIR / Directed Perception ASCII (D46, D48E, E-series, PTU-5).
    Flir,
    /// Dynamixel Protocol 2.0 (two X-series servos).
    Dynamixel,
}

impl From<ProtocolArg> for Protocol {
    fn from(p: ProtocolArg) -> Protocol {
        match p {
            ProtocolArg::Flir => Protocol::Flir,
            ProtocolArg::Dynamixel => Protocol::Dynamixel,
        }
    }
}

/// `sightline ptu-emu --protocol P (--tcp ADDR | --pty LINK) [...]`.
#[derive(clap::Args)]
pub struct Args {
    /// Protocol to emulate.
    #[arg(long, value_enum)]
    protocol: ProtocolArg,
    /// Listen on this TCP address (e.g. 127.0.0.1:4000; port 0 picks a free one). One
    /// connection at a time; the unit keeps its state between connections, and each host gets
    /// its banner on connect.
    #[arg(
        long,
        value_name = "ADDR",
        required_unless_present = "pty",
        conflicts_with = "pty"
    )]
    tcp: Option<String>,
    /// Make a pseudo-terminal reachable at this symlink path (like socat's `link=`); an old
    /// symlink there is replaced, any other file is never touched. The unit keeps its state
    /// while hosts open and close the device.
    #[arg(long, value_name = "LINK")]
    pty: Option<PathBuf>,
    /// Model: d46 (default), e46 (flir); xm430-w350 (default), xm430-w210 (dynamixel).
    #[arg(long)]
    model: Option<String>,
    /// Faults to inject, e.g. `banner,boot=3,drop@19` (docs/hardware.md).
    #[arg(long, value_name = "SPEC", default_value = "")]
    faults: String,
    /// Dynamixel head file: the servo IDs to emulate [default: 1 and 2].
    #[arg(long, value_name = "HEAD.toml")]
    head: Option<PathBuf>,
    /// Stop after this many seconds [default: until Ctrl-C].
    #[arg(long = "for", value_name = "SECONDS")]
    seconds: Option<f64>,
    /// Pace the unit's output at this baud rate, 0 = unpaced [default: 0 on TCP; on a pty 9600
    /// (flir) or 57600 (dynamixel)].
    #[arg(long, value_name = "N")]
    baud: Option<u32>,
    /// Allow a TCP address that is not loopback (serving the emulator beyond this machine).
    #[arg(long)]
    allow_remote: bool,
}

/// Check everything, bind, print where it listens (one line on stdout), serve until Ctrl-C or
/// `--for`, then print what was served (stderr).
pub fn run(a: Args) -> Result<()> {
    let protocol: Protocol = a.protocol.into();
    let (at, endpoint) = match (&a.tcp, &a.pty) {
        (Some(addr), _) => (At::Tcp(addr), addr.clone()),
        (None, Some(link)) => (At::Pty(link), link.display().to_string()),
        (None, None) => return Err(anyhow!("ptu-emu: give --tcp ADDR or --pty LINK")),
    };
    if let Some(s) = a.seconds.filter(|s| !(s.is_finite() && *s >= 0.0)) {
        return Err(anyhow!("{endpoint}: --for {s} s is not a duration"));
    }
    let faults = FaultSpec::parse(&a.faults).map_err(|e| named(&endpoint, e))?;
    let framing = match at {
        At::Tcp(_) => Framing::Tcp,
        At::Pty(_) => Framing::Serial,
    };
    let spec = EmulatorSpec::new(
        protocol,
        a.model.as_deref(),
        faults,
        a.head.as_deref(),
        framing,
    )
    .map_err(|e| named(&endpoint, e))?;
    let baud = a.baud.unwrap_or(match (&at, protocol) {
        (At::Tcp(_), _) => 0,
        (At::Pty(_), Protocol::Flir) => 9600,
        (At::Pty(_), Protocol::Dynamixel) => 57_600,
    });
    let opts = ServeOptions {
        baud,
        ..ServeOptions::default()
    };
    let stop = stop_flag(&endpoint, a.seconds)?;
    let pacing = match baud {
        0 => "unpaced".to_owned(),
        b => format!("{b} baud"),
    };
    let stats = match at {
        At::Tcp(addr) => {
            let server = TcpServer::bind(addr, a.allow_remote).map_err(|e| match e {
                PtuError::Server { message, .. } if message.contains("not a loopback") => {
                    anyhow!("{addr}: {message} (--allow-remote)")
                }
                e => named(addr, e),
            })?;
            announce(format!(
                "ptu-emu: {} listening on tcp://{} ({pacing}; Ctrl-C stops)",
                spec.describe(),
                server.local_addr()
            ))?;
            // One unit for the whole session: its state survives reconnects, as a real one's.
            let unit = SharedUnit::new(spec.make());
            let control = Arc::new(ServerControl::default());
            let c = control.clone();
            std::thread::spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(20));
                }
                c.stop();
            });
            server.run_persistent(&unit, &control, &opts)
        }
        At::Pty(link) => {
            let server = PtyServer::create(link).map_err(|e| named(&endpoint, e))?;
            announce(format!(
                "ptu-emu: {} on {} -> {} ({pacing}; Ctrl-C stops)",
                spec.describe(),
                link.display(),
                server.device_path().display()
            ))?;
            server.run(spec.make(), &stop, &opts)
        }
    }
    .map_err(|e| named(&endpoint, e))?;
    report(&endpoint, &stats);
    Ok(())
}

/// Where the unit is served.
enum At<'a> {
    Tcp(&'a str),
    Pty(&'a Path),
}

/// Set on Ctrl-C, and after `seconds` if given.
fn stop_flag(endpoint: &str, seconds: Option<f64>) -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
        .map_err(|e| named(endpoint, format!("cannot install the Ctrl-C handler: {e}")))?;
    if let Some(secs) = seconds {
        let s = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(secs.min(1.0e9)));
            s.store(true, Ordering::SeqCst);
        });
    }
    Ok(stop)
}

/// The one line saying where the unit is, flushed (a script may wait for it).
fn announce(line: String) -> Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}")?;
    out.flush()?;
    Ok(())
}

fn report(endpoint: &str, s: &ServeStats) {
    eprintln!(
        "ptu-emu: {endpoint}: served {} connection(s), {} bytes in, {} bytes out",
        s.connections, s.bytes_in, s.bytes_out
    );
}
