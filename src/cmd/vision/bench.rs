//! `sightline bench segment`: in-process segmentation throughput on one image.
use std::path::PathBuf;
use std::time::Instant;

use anyhow::bail;
use sightline_vision::SelectPolicy;

use super::{RangeArgs, read_rgb_image};

#[derive(clap::Subcommand, Debug)]
pub enum BenchCommand {
    /// Segmentation throughput on one image (threshold+moments, and + connected components).
    Segment(BenchSegmentArgs),
}

#[derive(clap::Args, Debug)]
pub struct BenchSegmentArgs {
    /// Image to segment.
    pub image: PathBuf,
    #[command(flatten)]
    pub range: RangeArgs,
    /// Timed iterations per measurement (after 3 warm-up runs).
    #[arg(long, default_value_t = 200, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub iterations: u32,
    /// Upscale the image to WxH by nearest neighbour first (the benchmark frame of
    /// `docs/vision.md` is the baboon at 1024x768).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub resize: Option<(u32, u32)>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{s:?}: expected WxH with positive integers, e.g. 1024x768");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad());
    }
    // A benchmark frame, not a poster: bound the allocation (3 bytes a pixel, plus the mask).
    if w > 16384 || h > 16384 || u64::from(w) * u64::from(h) > 64 << 20 {
        return Err(format!("{s:?}: at most 16384 per side and 64 Mpx in total"));
    }
    Ok((w, h))
}

#[derive(serde::Serialize)]
struct Timing {
    ns_per_frame: f64,
    mpx_per_s: f64,
}

fn time_it(
    iterations: u32,
    pixels: f64,
    mut f: impl FnMut() -> anyhow::Result<()>,
) -> anyhow::Result<Timing> {
    for _ in 0..3 {
        f()?;
    }
    let mut ns = Vec::with_capacity(iterations as usize);
    for _ in 0..iterations {
        let t = Instant::now();
        f()?;
        ns.push(t.elapsed().as_nanos() as f64);
    }
    ns.sort_by(f64::total_cmp);
    let median = ns[ns.len() / 2].max(1.0); // never a zero divisor
    Ok(Timing {
        ns_per_frame: median.round(),
        mpx_per_s: (pixels / median * 1e3 * 10.0).round() / 10.0,
    })
}

/// `sightline bench segment IMAGE --range … [--iterations N] [--resize WxH] [--json]`.
pub fn bench(a: BenchCommand) -> anyhow::Result<()> {
    let BenchCommand::Segment(a) = a;
    if a.iterations == 0 {
        bail!("--iterations must be at least 1");
    }
    let spec = a.range.spec()?;
    let img = read_rgb_image(&a.image)?;
    let (rgb, w, h) = match a.resize {
        Some((w, h)) => (sightline_vision::bench_frame(&img, w, h), w, h),
        None => (img.as_raw().clone(), img.width(), img.height()),
    };
    let t = Instant::now();
    let mut seg = a.range.segmenter()?;
    let lut_ms = t.elapsed().as_secs_f64() * 1e3;
    let px = w as f64 * h as f64;
    let count = seg.moments_rgb(&rgb, w, h)?.count;
    let tm = time_it(a.iterations, px, || {
        std::hint::black_box(seg.moments_rgb(std::hint::black_box(&rgb), w, h)?);
        Ok(())
    })?;
    let tc = time_it(a.iterations, px, || {
        let d = seg.detect_rgb(std::hint::black_box(&rgb), w, h, &SelectPolicy::Largest)?;
        std::hint::black_box(d.selected);
        Ok(())
    })?;
    if a.json {
        let v = serde_json::json!({
            "image": a.image.display().to_string(),
            "width": w,
            "height": h,
            "ranges": spec.ranges.iter().map(|r| r.to_string()).collect::<Vec<_>>(),
            "iterations": a.iterations,
            "count": count,
            "lut_build_ms": (lut_ms * 10.0).round() / 10.0,
            "threshold+moments": tm,
            "threshold+moments+components": tc,
        });
        outln!("{v}");
    } else {
        outln!(
            "frame {w}x{h}, {count} px in range, {} iterations (median), table built in {lut_ms:.1} ms",
            a.iterations
        );
        outln!(
            "threshold+moments             {:>10.0} ns/frame {:>8.1} Mpx/s",
            tm.ns_per_frame,
            tm.mpx_per_s
        );
        outln!(
            "threshold+moments+components  {:>10.0} ns/frame {:>8.1} Mpx/s",
            tc.ns_per_frame,
            tc.mpx_per_s
        );
    }
    Ok(())
}
