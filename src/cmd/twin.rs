//! `sightline twin`: the digital twin (docs/twin.md): an emulated FLIR PTU over TCP and the two
//! MJPEG cameras rendered from its pose, until Ctrl-C or `--for`. Glue over
//! `sightline_twin::TwinOptions`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use sightline_ptu::flir::FlirModel;
use sightline_twin::{
    DEFAULT_FPS, DEFAULT_HTTP_ADDR, DEFAULT_PTU_ADDR, Twin, TwinError, TwinHandle, TwinOptions,
    TwinScene, TwinStats,
};

/// `sightline twin` options.
#[derive(Args, Debug)]
pub struct TwinArgs {
    /// Where the emulated FLIR PTU listens (TCP, FLIR ASCII protocol; port 0 = any free port).
    #[arg(long, value_name = "ADDR", default_value = DEFAULT_PTU_ADDR)]
    pub ptu_tcp: String,
    /// Where the cameras are served: /left.mjpg, /right.mjpg, /sbs.mjpg (both side by side) and
    /// /calib.yml (HTTP).
    #[arg(long, value_name = "ADDR", default_value = DEFAULT_HTTP_ADDR)]
    pub http: String,
    /// The world rendered: a `track --scene` file or a bare scene table (default: the
    /// embedded demo scene).
    #[arg(long, value_name = "SCENE.toml")]
    pub scene: Option<PathBuf>,
    /// Frames per second of both cameras, in (0, 120].
    #[arg(long, value_name = "N", default_value_t = DEFAULT_FPS)]
    pub fps: f64,
    /// The emulated unit: d46 or e46.
    #[arg(long, value_name = "MODEL", default_value = "d46")]
    pub model: String,
    /// Faults: timed rig faults (`cameras-down@5s`, `ptu-drop@3s`, …) and the unit's own
    /// (`late@25=1`, …), comma-separated; see docs/twin.md.
    #[arg(long, value_name = "SPEC", default_value = "")]
    pub faults: String,
    /// Also serve the live console (docs/console.md) on ADDR: the unit's state and both
    /// images; its halt holds the emulated unit stopped, resume releases it.
    #[arg(long, value_name = "ADDR")]
    pub serve: Option<String>,
    /// Stop after SECONDS (default: run until Ctrl-C).
    #[arg(long = "for", value_name = "SECONDS")]
    pub for_s: Option<f64>,
    /// Allow addresses other than loopback (the twin is then reachable from other machines).
    #[arg(long)]
    pub allow_remote: bool,
}

/// Run the twin until Ctrl-C or `--for`; prints where it serves, then a summary.
pub fn run(a: TwinArgs) -> Result<()> {
    let limit = match a.for_s {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 && s <= 1e9 => Some(Duration::from_secs_f64(s)),
        Some(s) => bail!("`--for` = {s}: must be a number of seconds > 0"),
    };
    let opts = options(&a)?;
    let twin = Twin::start(opts).map_err(|e| explain(e, a.allow_remote))?;
    let console = match &a.serve {
        Some(addr) => Some(
            twin.serve_console(addr, a.allow_remote)
                .map_err(|e| explain(e, a.allow_remote))?,
        ),
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    announce(&twin, console.as_ref().map(|c| c.url()));
    let started = Instant::now();
    while !stop.load(Ordering::SeqCst) && limit.is_none_or(|l| started.elapsed() < l) {
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(console);
    let stats = twin.stop();
    summary(&stats);
    Ok(())
}

/// The library's options from the command line.
fn options(a: &TwinArgs) -> Result<TwinOptions> {
    let scene = match &a.scene {
        Some(file) => TwinScene::from_file(file)?,
        None => TwinScene::demo()?,
    };
    let mut o = TwinOptions::new(scene);
    o.ptu_addr = a.ptu_tcp.clone();
    o.http_addr = a.http.clone();
    o.allow_non_loopback = a.allow_remote;
    o.fps = a.fps;
    o.model = FlirModel::by_name(&a.model)
        .with_context(|| format!("`--model` = `{}`: expected d46 or e46", a.model))?;
    o.faults = a.faults.clone();
    Ok(o)
}

/// The library's error, with the command-line spelling of what it names.
fn explain(e: TwinError, allow_remote: bool) -> anyhow::Error {
    match e {
        TwinError::Address { .. } if !allow_remote => {
            anyhow::anyhow!("{e} (on the command line: --allow-remote)")
        }
        TwinError::Option { field, .. } => {
            let flag = match field {
                "fps" => "--fps",
                "faults" => "--faults",
                _ => return e.into(),
            };
            anyhow::anyhow!("{flag}: {e}")
        }
        e => e.into(),
    }
}

/// Where everything is served, on stdout (one line each; a script may wait for them).
fn announce(twin: &TwinHandle, console: Option<String>) {
    println!(
        "twin: {}; {}; {} fps",
        twin.scene().name(),
        twin.model().name,
        twin.fps()
    );
    println!("ptu: {}", twin.ptu_device());
    println!("left: {}", twin.left_url());
    println!("right: {}", twin.right_url());
    if let Some(url) = console {
        println!("console: {url}");
    }
    // Last: a script may read up to this line.
    println!("calib: {}", twin.calib_url());
    eprintln!("twin: serving; Ctrl-C stops");
}

fn summary(s: &TwinStats) {
    println!(
        "stopped after {:.1} s: {} pairs served ({:.2} pairs/s at the end), {} deadlines \
         skipped, {} errors; render {:.1} ms, encode {:.1} ms per pair (mean); {} PTU \
         connections",
        s.elapsed_s,
        s.frames,
        s.fps,
        s.skipped,
        s.errors,
        s.render.mean_ms,
        s.encode.mean_ms,
        s.ptu_connections
    );
    if let Some(e) = &s.last_error {
        eprintln!("twin: last frame error: {e}");
    }
}
