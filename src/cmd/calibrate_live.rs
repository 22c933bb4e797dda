//! `sightline calibrate --live …`: chessboard pairs collected from live cameras, saved beside
//! the output, then calibrated exactly as from files. Glue only: the collection is
//! `sightline_rig::collect_pairs`, the calibration `sightline_calib`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, anyhow, bail};
use sightline_live::{PairingOptions, StereoStream};
use sightline_rig::{CollectEvent, CollectOptions, collect_pairs};

use super::calibrate::Args;
use super::live::source;
use super::one_line;

/// The options of `calibrate --live` (flattened into `sightline calibrate`'s arguments).
#[derive(clap::Args, Default)]
pub struct LiveCalibArgs {
    /// Collect the pairs from live cameras: --left and --right are then sources (http://…,
    /// v4l2:…, dir:…; an sbs: --left with `--right -`), not globs.
    #[arg(long)]
    pub live: bool,
    /// Pairs to keep (a pair is kept when the board is found in both images and has moved
    /// enough since the last kept pair).
    #[arg(long, value_name = "N", default_value_t = 15, requires = "live")]
    pub pairs: usize,
    /// The least mean corner motion since the last kept pair, px [default: 5 % of the width].
    #[arg(
        long,
        value_name = "PX",
        requires = "live",
        allow_negative_numbers = true
    )]
    pub min_motion: Option<f64>,
    /// Give up after this many seconds.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 600.0,
        requires = "live"
    )]
    pub timeout: f64,
}

/// Where the kept images go: `STEM_pairs/` beside the output file.
fn pairs_dir(out: &std::path::Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or("stereo".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}_pairs"))
}

/// Collect `--pairs` pairs from the live sources; returns the saved (left, right) files.
pub fn collect(a: &Args) -> anyhow::Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    let l = &a.live;
    if l.pairs == 0 {
        bail!("--pairs 0: need at least 1 pair");
    }
    if let Some(m) = l.min_motion
        && !(m.is_finite() && m >= 0.0)
    {
        bail!("--min-motion {m}: must be a finite number of pixels >= 0");
    }
    let left = source("left", &a.left)?;
    let right = (a.right != "-")
        .then(|| source("right", &a.right))
        .transpose()?;
    let mut stream = StereoStream::open(&left, right.as_ref(), PairingOptions::default())
        .map_err(|e| anyhow!(one_line(&e.to_string())))?;
    let dir = pairs_dir(&a.out);
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    let opts = CollectOptions {
        board: a.board,
        pairs: l.pairs,
        min_motion_px: l.min_motion,
        timeout: l.timeout,
    };
    eprintln!(
        "collecting {} pairs of a {}x{} board from {} and {} into {}; move the board between pairs",
        l.pairs,
        a.board.width,
        a.board.height,
        a.left,
        a.right,
        dir.display()
    );
    let mut last_line = String::new();
    let got = collect_pairs(&mut stream, &opts, &dir, Some(&stop), &mut |ev| {
        // Repeated notices (the same missing board frame after frame) are printed once.
        let line = ev.to_string();
        if matches!(ev, CollectEvent::Kept { .. }) || line != last_line {
            eprintln!("{line}");
        }
        last_line = line;
    })
    .map_err(|e| anyhow!(one_line(&e.to_string())))?;
    eprintln!(
        "kept {} pairs of {} looked at; calibrating from the saved files",
        got.left.len(),
        got.looked_at
    );
    Ok((got.left, got.right))
}
