//! Run the digital twin in a terminal until the `sightline twin` subcommand exists (it will
//! be the same options over `TwinOptions`):
//!
//! ```console
//! $ cargo run --release -p sightline-twin --example twin -- \
//!     --ptu-tcp 127.0.0.1:4000 --http 127.0.0.1:8080 [--scene SCENE.toml] [--fps N] \
//!     [--model d46|e46] [--faults SPEC] [--for SECONDS] [--clients]
//! ```
//!
//! Prints where everything is served, then one line of counters per second. `--clients`
//! also reads both streams in this process (as a live loop would), so that the frame rate
//! reported includes serving them. Errors are one line and exit status 1.

use std::path::Path;
use std::time::{Duration, Instant};

use sightline_live::{Camera, MjpegCamera, SourceUri};
use sightline_ptu::flir::FlirModel;
use sightline_twin::{Twin, TwinError, TwinOptions, TwinScene};

fn main() {
    if let Err(e) = run() {
        eprintln!("twin: {e}");
        std::process::exit(1);
    }
}

fn value(args: &mut impl Iterator<Item = String>, flag: &str) -> Result<String, String> {
    args.next().ok_or_else(|| format!("`{flag}` needs a value"))
}

fn number(text: &str, flag: &str) -> Result<f64, String> {
    text.parse::<f64>()
        .map_err(|_| format!("`{flag}` = `{text}`: not a number"))
}

fn run() -> Result<(), String> {
    let mut opts = TwinOptions::demo().map_err(|e| e.to_string())?;
    let mut seconds: Option<f64> = None;
    let mut clients = false;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        match flag.as_str() {
            "--ptu-tcp" => opts.ptu_addr = value(&mut args, &flag)?,
            "--http" => opts.http_addr = value(&mut args, &flag)?,
            "--scene" => {
                let file = value(&mut args, &flag)?;
                opts.scene = TwinScene::from_file(Path::new(&file)).map_err(|e| e.to_string())?;
            }
            "--fps" => opts.fps = number(&value(&mut args, &flag)?, &flag)?,
            "--model" => {
                let name = value(&mut args, &flag)?;
                opts.model = FlirModel::by_name(&name)
                    .ok_or_else(|| format!("`--model` = `{name}`: expected d46 or e46"))?;
            }
            "--faults" => opts.faults = value(&mut args, &flag)?,
            "--for" => seconds = Some(number(&value(&mut args, &flag)?, &flag)?),
            "--clients" => clients = true,
            other => return Err(format!("unknown option `{other}`")),
        }
    }
    let twin = Twin::start(opts).map_err(|e: TwinError| e.to_string())?;
    println!(
        "twin: {} ({}); PTU {}; cameras {} and {}; calibration {}",
        twin.scene().name(),
        twin.model().name,
        twin.ptu_device(),
        twin.left_url(),
        twin.right_url(),
        twin.calib_url()
    );
    let readers: Vec<_> = if clients {
        [twin.left_url(), twin.right_url()]
            .into_iter()
            .map(|url| {
                // No reconnection: the readers end with the twin.
                let uri = format!("{url}#reconnect=0");
                let SourceUri::Http(spec) = SourceUri::parse(&uri).map_err(|e| e.to_string())?
                else {
                    return Err(format!("{url}: not an http URI"));
                };
                let mut cam = MjpegCamera::open(&spec).map_err(|e| e.to_string())?;
                Ok(std::thread::spawn(move || {
                    let mut n = 0u64;
                    while let Ok(Some(_)) = cam.next_frame() {
                        n += 1;
                    }
                    n
                }))
            })
            .collect::<Result<_, String>>()?
    } else {
        Vec::new()
    };
    let start = Instant::now();
    loop {
        std::thread::sleep(Duration::from_secs(1));
        let s = twin.stats();
        let u = twin.unit();
        println!(
            "t {:6.1} s  frames {:5}  fps {:5.2}  skipped {:3}  render {:6.1} ms  encode {:6.1} ms  \
             sent {}/{}  ptu {} ({} conn.) pan {:+.4} tilt {:+.4} rad{}",
            s.elapsed_s,
            s.frames,
            s.fps,
            s.skipped,
            s.render.mean_ms,
            s.encode.mean_ms,
            s.left.sent,
            s.right.sent,
            if s.ptu_connected { "connected" } else { "idle" },
            s.ptu_connections,
            u.unit_theta[0],
            u.unit_theta[1],
            if u.velocity_mode { " CV" } else { "" },
        );
        if seconds.is_some_and(|limit| start.elapsed().as_secs_f64() >= limit) {
            break;
        }
    }
    let stats = twin.stop();
    for r in readers {
        let _ = r.join();
    }
    println!(
        "stopped: {} pairs, {} deadlines skipped, {} errors; render {:.1} ms mean ({:.1} max), \
         encode {:.1} ms mean ({:.1} max) per pair",
        stats.frames,
        stats.skipped,
        stats.errors,
        stats.render.mean_ms,
        stats.render.max_ms,
        stats.encode.mean_ms,
        stats.encode.max_ms
    );
    Ok(())
}
