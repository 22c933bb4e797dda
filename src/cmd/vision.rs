//! `sightline hsv` and `sightline bench segment` (owner: vision).
//!
//! Glue only: read the image, run `sightline_vision::Segmenter`, print JSON or text, write the
//! optional PNGs atomically (temp file + rename, so a failure never leaves a half-written file).
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use sightline_vision::{
    Blob, ColorSpec, HueScale, LearnParams, MaskMoments, Morphology, SampleRegion, Segmenter,
    SegmenterOptions, SelectPolicy, convert_to_hsv, learn_range,
};

/// `println!` that treats a closed stdout (`sightline … | head`) as the end of the output
/// instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// Colour-range options shared by `hsv` and `bench segment`.
#[derive(clap::Args, Debug, Clone)]
pub struct RangeArgs {
    /// Inclusive HSV box `H,S,V:H,S,V` (OpenCV 8-bit units: H in [0,180), S and V in [0,255]);
    /// repeat for a union; low H > high H wraps through 0 (reds). Required (for `hsv`, unless
    /// `--learn` is given).
    #[arg(long = "range", value_name = "H,S,V:H,S,V", allow_hyphen_values = true)]
    pub ranges: Vec<String>,
    /// Use OpenCV's `_FULL` hue scale (H in [0,256)) for the ranges and `--hsv-out`.
    #[arg(long)]
    pub full_hue: bool,
    /// Radius of a square morphological opening applied to the mask (0 = none).
    #[arg(
        long,
        default_value_t = 0,
        value_name = "R",
        allow_hyphen_values = true
    )]
    pub open: u32,
    /// Radius of a square morphological closing applied after the opening (0 = none).
    #[arg(
        long,
        default_value_t = 0,
        value_name = "R",
        allow_hyphen_values = true
    )]
    pub close: u32,
}

impl RangeArgs {
    /// The colour specification (errors name the offending `--range`).
    pub fn spec(&self) -> anyhow::Result<ColorSpec> {
        if self.ranges.is_empty() {
            bail!("--range H,S,V:H,S,V is required");
        }
        ColorSpec::parse(&self.ranges, self.full_hue).context("--range")
    }

    /// A segmenter for these options.
    pub fn segmenter(&self) -> anyhow::Result<Segmenter> {
        let options = SegmenterOptions {
            morphology: Morphology {
                open: self.open,
                close: self.close,
            },
            min_area: 0,
        };
        Ok(Segmenter::with_options(self.spec()?, options)?)
    }
}

#[derive(clap::Args, Debug)]
pub struct HsvArgs {
    /// Image to segment (PNG or JPEG; any bit depth, converted to 8-bit RGB).
    pub image: PathBuf,
    #[command(flatten)]
    pub range: RangeArgs,
    /// Blob selection: `largest`, `ball` (area x circularity^3) or `nearest:X,Y`.
    #[arg(long, default_value = "largest", value_parser = parse_policy)]
    pub select: SelectPolicy,
    /// Write the mask (0/255, 8-bit grey PNG).
    #[arg(long, value_name = "M.png")]
    pub mask_out: Option<PathBuf>,
    /// Write the H, S, V planes as the three channels of an 8-bit PNG.
    #[arg(long, value_name = "H.png")]
    pub hsv_out: Option<PathBuf>,
    /// Write the image with non-mask pixels dimmed, the selected blob's box and centroid drawn.
    #[arg(long, value_name = "O.png")]
    pub overlay: Option<PathBuf>,
    /// Learn a range from the rectangle X,Y,W,H of the image (5th/95th percentiles per
    /// channel, margins H 5, S 30, V 30; hue around its circular mean) and add it to the
    /// `--range`s; the learned range is reported on stderr.
    #[arg(long, value_name = "X,Y,W,H", value_parser = parse_rect, allow_hyphen_values = true)]
    pub learn: Option<[u32; 4]>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_rect(s: &str) -> Result<[u32; 4], String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|t| t.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?}: expected X,Y,W,H (non-negative integers)"))?;
    match v[..] {
        [x, y, w, h] if w > 0 && h > 0 => Ok([x, y, w, h]),
        _ => Err(format!("{s:?}: expected X,Y,W,H with W, H >= 1")),
    }
}

fn parse_policy(s: &str) -> Result<SelectPolicy, String> {
    s.parse()
        .map_err(|e: sightline_vision::VisionError| e.to_string())
}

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

/// Reads an image file as 8-bit RGB; errors name the file. Zero-size images are rejected.
pub fn read_rgb_image(path: &Path) -> anyhow::Result<image::RgbImage> {
    // The project's loader: a truncated PNG or JPEG is an error naming the file (the `image`
    // crate alone decodes a cut JPEG with grey filler), and the pixel budget is checked from
    // the header before decoding.
    let img = sightline_vision::image_io::load_rgb(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    if img.width() == 0 || img.height() == 0 {
        bail!(
            "image {} has zero size ({}x{})",
            path.display(),
            img.width(),
            img.height()
        );
    }
    Ok(img)
}

fn encode_png(
    w: u32,
    h: u32,
    data: &[u8],
    color: image::ExtendedColorType,
) -> anyhow::Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(data, w, h, color)
        .context("encoding PNG")?;
    Ok(out)
}

#[derive(serde::Serialize)]
struct BlobJson {
    area: u32,
    centroid: [f64; 2],
    bbox: [u32; 4],
    circularity: f64,
}

#[derive(serde::Serialize)]
struct HsvJson {
    count: u64,
    m00: f64,
    m10: f64,
    m01: f64,
    centroid: Option<[f64; 2]>,
    blob: Option<BlobJson>,
}

fn hsv_json(m: &MaskMoments, blob: Option<&Blob>) -> HsvJson {
    HsvJson {
        count: m.count,
        m00: m.m00,
        m10: m.m10,
        m01: m.m01,
        centroid: m.centroid(),
        blob: blob.map(|b| BlobJson {
            area: b.area,
            centroid: b.centroid,
            bbox: b.bbox,
            circularity: b.circularity,
        }),
    }
}

/// The overlay: pixels outside the mask dimmed to 1/4, the selected blob's box in green and a
/// cross at its centroid.
fn overlay(img: &image::RgbImage, mask: &[u8], blob: Option<&Blob>) -> Vec<u8> {
    let (w, h) = img.dimensions();
    let mut out = img.as_raw().clone();
    for (p, &m) in out.chunks_exact_mut(3).zip(mask) {
        if m == 0 {
            for c in p.iter_mut() {
                *c /= 4;
            }
        }
    }
    if let Some(b) = blob {
        let mut put = |x: i64, y: i64| {
            if x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
                let k = (y as usize * w as usize + x as usize) * 3;
                out[k..k + 3].copy_from_slice(&[0, 255, 0]);
            }
        };
        let [bx, by, bw, bh] = b.bbox.map(|v| v as i64);
        for x in bx - 1..=bx + bw {
            put(x, by - 1);
            put(x, by + bh);
        }
        for y in by - 1..=by + bh {
            put(bx - 1, y);
            put(bx + bw, y);
        }
        let (cx, cy) = (b.centroid[0].round() as i64, b.centroid[1].round() as i64);
        for d in -4..=4 {
            put(cx + d, cy);
            put(cx, cy + d);
        }
    }
    out
}

pub fn hsv(mut a: HsvArgs) -> anyhow::Result<()> {
    if a.learn.is_none() {
        a.range.spec()?; // report a bad or missing --range before reading the image
    }
    // Every output path is checked before the work; the outputs are committed as one set.
    let mut set = sightline_io::OutputSet::new();
    for (flag, p) in [
        ("--mask-out", &a.mask_out),
        ("--hsv-out", &a.hsv_out),
        ("--overlay", &a.overlay),
    ] {
        if let Some(p) = p {
            set.plan(p).map_err(|e| anyhow::anyhow!("{flag} {e}"))?;
        }
    }
    let img = read_rgb_image(&a.image)?;
    let (w, h) = img.dimensions();
    if let Some(rect) = a.learn {
        let params = LearnParams {
            scale: HueScale::from_full(a.range.full_hue),
            ..LearnParams::default()
        };
        let learned = learn_range(img.as_raw(), w, h, SampleRegion::Rect(rect), &params)
            .with_context(|| format!("--learn on {}", a.image.display()))?;
        eprintln!("learned range {learned} from {rect:?}");
        a.range.ranges.push(learned.to_string());
    }
    let mut seg = a.range.segmenter()?;
    let d = seg
        .detect_rgb(img.as_raw(), w, h, &a.select)
        .with_context(|| format!("segmenting {}", a.image.display()))?;
    let (moments, selected, nblobs) = (d.moments, d.selected, d.blobs.len());
    // Render every output in memory first, then write: a failure writes nothing half-done.
    let mut outputs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    if let Some(p) = &a.mask_out {
        outputs.push((
            p.clone(),
            encode_png(w, h, seg.mask(), image::ExtendedColorType::L8)?,
        ));
    }
    if let Some(p) = &a.hsv_out {
        let mut hsv = vec![0u8; img.as_raw().len()];
        let scale = HueScale::from_full(a.range.full_hue);
        convert_to_hsv(img.as_raw(), &mut hsv, Default::default(), scale)?;
        outputs.push((
            p.clone(),
            encode_png(w, h, &hsv, image::ExtendedColorType::Rgb8)?,
        ));
    }
    if let Some(p) = &a.overlay {
        let o = overlay(&img, seg.mask(), selected.as_ref());
        outputs.push((
            p.clone(),
            encode_png(w, h, &o, image::ExtendedColorType::Rgb8)?,
        ));
    }
    for (p, bytes) in &outputs {
        set.put_path(p, bytes)
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    if !set.is_empty() {
        super::commit_outputs(set, "writing the images")?;
    }
    if a.json {
        outln!(
            "{}",
            serde_json::to_string(&hsv_json(&moments, selected.as_ref()))?
        );
    } else {
        outln!("image      {} ({w}x{h})", a.image.display());
        outln!("mask       {} px", moments.count);
        match moments.centroid() {
            Some([x, y]) => outln!("centroid   ({x:.3}, {y:.3})"),
            None => outln!("centroid   none (no pixel in range)"),
        }
        outln!("blobs      {nblobs}");
        match selected {
            Some(b) => outln!(
                "selected   area {} centroid ({:.3}, {:.3}) bbox {:?} circularity {:.3}",
                b.area,
                b.centroid[0],
                b.centroid[1],
                b.bbox,
                b.circularity
            ),
            None => outln!("selected   none"),
        }
    }
    Ok(())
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
