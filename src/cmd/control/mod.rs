//! `sightline paper | simulate | sweep`: run scenarios, write traces, metrics, figures, report.
//!
//! Glue only: the closed loop is `sightline-sim`, every output is built by `sightline-report`.
//! All files of a command are rendered in memory first and written atomically at the end, so a
//! failing run never leaves half-written output. `run` holds `paper` and `simulate`, `sweep`
//! the gain sweep, `timing` its latency and misalignment axes.

use super::{commit_outputs, one_line};
use std::path::{Path, PathBuf};

use anyhow::bail;
use sightline_io::OutputSet;
use sightline_report::Staged;
use sightline_sim::{PlantKind, Scenario};

/// Writes terminal output; a closed pipe (`sightline paper … | head`) is not an error, the
/// files are already written.
fn emit(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}

/// `println!` through [`emit`].
macro_rules! emitln {
    ($($arg:tt)*) => {
        emit(&format!("{}\n", format_args!($($arg)*)))
    };
}

mod run;
mod sweep;
mod timing;

pub use run::{paper, simulate};
pub use sweep::sweep;

/// `sightline paper`: the paper's experiment (DISMC and PID).
#[derive(clap::Args)]
pub struct PaperArgs {
    /// Output directory (created if missing; existing files of the same name are replaced).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Plant model: `physical` (joints integrated, A = f(θ)) or `paper-literal` (Euler model 9).
    #[arg(long, default_value = "physical", value_name = "PLANT", value_parser = parse_plant)]
    pub plant: PlantKind,
}

/// `sightline simulate`: any scenario file.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Scenario TOML (relative paths inside resolve against its folder).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Override the scenario's plant (`physical` or `paper-literal`).
    #[arg(long, value_name = "PLANT", value_parser = parse_plant)]
    pub plant: Option<PlantKind>,
}

/// `sightline sweep`: a grid over G (and T) against Theorem 1's bounds.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Output directory (created if missing): `sweep.csv`, `sweep.svg`, `sweep.png`.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Base scenario: its chain, plant, disturbance, reference and steps are kept; each grid point
    /// runs a DISMC with that G and T (K = (T−1)G). Default: the regulation problem behind
    /// Theorem 1 (`SweepGrid::paper_default()`: the paper's PTU, θ0 and 45 steps, no
    /// disturbance, a constant reference 7.1° away).
    #[arg(long, value_name = "SCENARIO.toml")]
    pub scenario: Option<PathBuf>,
    /// Smallest G.
    #[arg(long, default_value_t = -3.0, allow_hyphen_values = true)]
    pub g_min: f64,
    /// Largest G.
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub g_max: f64,
    /// Number of G values (evenly spaced, inclusive).
    #[arg(long, default_value_t = 71)]
    pub g_steps: usize,
    /// Sample times T in seconds, comma-separated (default: 0.22,0.4,…,1.8 without
    /// `--scenario`, else the scenario's).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "T,...",
        allow_hyphen_values = true
    )]
    pub t_values: Vec<f64>,
    /// A point converged if it did not diverge and the RMS of ‖e‖ over the last third of the
    /// run is at most TOLERANCE·‖e_0‖ [default: sightline-sim's `SweepGrid::paper_default()`].
    #[arg(long, allow_hyphen_values = true)]
    pub tolerance: Option<f64>,
    /// Do not show a progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Add a latency axis: the stable region of DISMC over (G, τ) from the latency analysis
    /// (`sightline_control::latency`, no simulation) for τ in `LO..HI`, seconds (`0..0.1`,
    /// `0ms..100ms`) or samples with a `T` suffix (`0..0.9T`); at one sample time (the single
    /// `--t-values`, else the scenario's, else the paper's 0.22 s). Writes `latency.csv|svg|png`
    /// and a section of `report.html`.
    #[arg(long, value_name = "LO..HI", allow_hyphen_values = true)]
    pub latency: Option<String>,
    /// Add a pose/image misalignment axis: the stable region over (G, δ) for δ in `LO..HI`
    /// (units as `--latency`; δ > 0: the pose that turns the image's direction into A_d is
    /// older than the image), with the image `--image-latency` old and a fresh output. Writes
    /// `misalignment.csv|svg|png` and a section of `report.html`.
    #[arg(long, value_name = "LO..HI", allow_hyphen_values = true)]
    pub misalignment: Option<String>,
    /// The image latency of the `--misalignment` axis (seconds, or samples with a `T` suffix);
    /// δ can go down to minus this value (a pose from the command's onset).
    #[arg(long, value_name = "TAU", default_value = "0.5T")]
    pub image_latency: String,
    /// Rows of the `--latency` / `--misalignment` grid (evenly spaced, inclusive; 2..=1001).
    #[arg(long, default_value_t = 61, value_name = "N")]
    pub timing_steps: usize,
}

/// `--plant`: the error names the value (one line, as clap prints it).
fn parse_plant(s: &str) -> Result<PlantKind, String> {
    s.parse::<PlantKind>().map_err(|e| format!("{s:?}: {e}"))
}

/// Fails early (before any work) when `--out` exists and is not a directory.
fn check_out(out: &Path) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        bail!("--out {}: exists and is not a directory", out.display());
    }
    Ok(())
}

/// Loads a scenario; the error is one line that names the file (and the key, from sim).
fn load_scenario(path: &Path) -> anyhow::Result<Scenario> {
    let scenario = Scenario::from_file(path).map_err(|e| {
        let msg = one_line(&e.to_string());
        let shown = path.display().to_string();
        if msg.contains(&shown) {
            anyhow::anyhow!(msg)
        } else {
            anyhow::anyhow!("{shown}: {msg}")
        }
    })?;
    // Once per command (a sweep runs the chain at every grid point).
    for w in scenario.warnings() {
        eprintln!("warning: {w}");
    }
    Ok(scenario)
}

fn commit(staged: &Staged, mut set: OutputSet, out: &Path) -> anyhow::Result<()> {
    staged.stage_into(&mut set, out)?;
    let written = commit_outputs(set, format_args!("writing outputs to {}", out.display()))?;
    emitln!("wrote {} files to {}", written.len(), out.display());
    Ok(())
}
