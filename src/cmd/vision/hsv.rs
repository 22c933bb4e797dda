//! `sightline hsv`: segment one image, print the mask moments and the selected blob, write the
//! optional mask, HSV and overlay PNGs as one all-or-nothing set.
use std::path::PathBuf;

use anyhow::Context;
use sightline_io::OutputSet;
use sightline_vision::{
    Blob, HueScale, LearnParams, MaskMoments, SampleRegion, SelectPolicy, blob_overlay,
    convert_to_hsv, learn_range,
};

use super::{BlobJson, RangeArgs, parse_policy, read_rgb_image};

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
        blob: blob.map(BlobJson::from),
    }
}

/// `sightline hsv IMAGE --range … [--learn X,Y,W,H] [--mask-out --hsv-out --overlay] [--json]`.
pub fn hsv(mut a: HsvArgs) -> anyhow::Result<()> {
    if a.learn.is_none() {
        a.range.spec()?; // report a bad or missing --range before reading the image
    }
    // Every output path is checked before the work; the outputs are committed as one set.
    let mut set = OutputSet::new();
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
    write_images(&a, &img, seg.mask(), selected.as_ref(), set)?;
    print_result(&a, (w, h), &moments, selected.as_ref(), nblobs)
}

/// Renders every requested PNG in memory, then commits them as one set (a failure writes
/// nothing half-done).
fn write_images(
    a: &HsvArgs,
    img: &image::RgbImage,
    mask: &[u8],
    selected: Option<&Blob>,
    mut set: OutputSet,
) -> anyhow::Result<()> {
    let (w, h) = img.dimensions();
    let mut outputs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    if let Some(p) = &a.mask_out {
        outputs.push((
            p.clone(),
            encode_png(w, h, mask, image::ExtendedColorType::L8)?,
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
        let o = blob_overlay(img, mask, selected);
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
        crate::cmd::commit_outputs(set, "writing the images")?;
    }
    Ok(())
}

/// Prints the result as one JSON object (`--json`) or as text.
fn print_result(
    a: &HsvArgs,
    (w, h): (u32, u32),
    moments: &MaskMoments,
    selected: Option<&Blob>,
    nblobs: usize,
) -> anyhow::Result<()> {
    if a.json {
        outln!("{}", serde_json::to_string(&hsv_json(moments, selected))?);
        return Ok(());
    }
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
    Ok(())
}
