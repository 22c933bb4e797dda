//! Targets of `sightline-vision`: the project's image loader ([`sightline_vision::image_io`])
//! and the HSV colour-range parser ([`ColorSpec::parse`]).

use sightline_vision::ColorSpec;
use sightline_vision::image_io::{self, LoadOptions};

use crate::{check_error, text};

/// The name the image target gives its input; every error must name it.
const IMAGE: &str = "fuzz.png";

/// The pixel budget of the image target: 1 Mpx (the loader's default is 100 Mpx; a smaller one
/// keeps each execution fast, and the budget check is the same code).
const MAX_PIXELS: u64 = 1 << 20;

/// The image loader on bytes ([`image_io::decode_image_with`], [`image_io::probe_bytes`]).
///
/// Properties (the loader's module docs): errors are one line naming the input; an image that
/// decodes has the size its header announces (what [`image_io::probe_bytes`] reports), within
/// the pixel budget, and `3·w·h` bytes as RGB; a small decoded image written as PNG (by the
/// `image` crate) loads again to the same RGB pixels.
pub fn image_io(data: &[u8]) {
    let opts = LoadOptions {
        max_pixels: MAX_PIXELS,
    };
    let probed = image_io::probe_bytes(data, IMAGE, &opts);
    let img = match image_io::decode_image_with(data, IMAGE, &opts) {
        Ok(img) => img,
        Err(e) => return check_error(&e, IMAGE),
    };
    let info = probed.expect("an image that decodes has a header that probes");
    assert_eq!((img.width(), img.height()), (info.width, info.height));
    assert!(info.pixels() <= MAX_PIXELS && info.width > 0 && info.height > 0);
    let rgb = img.into_rgb8();
    assert_eq!(
        rgb.as_raw().len(),
        3 * rgb.width() as usize * rgb.height() as usize
    );
    if info.pixels() <= 4096 {
        let mut png = Vec::new();
        rgb.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .expect("encode PNG");
        let back = image_io::decode_rgb_with(&png, IMAGE, &opts)
            .unwrap_or_else(|e| panic!("a PNG written from a loaded image does not load: {e}"));
        assert!(back == rgb, "PNG round trip changed the pixels");
    }
}

/// The HSV colour ranges ([`ColorSpec::parse`]): the first input byte chooses the hue scale
/// (bit 0: full), the rest is one range per line (`H,S,V:H,S,V`).
///
/// Properties: errors are one line (naming the offending text, or the count); an accepted spec
/// passes [`ColorSpec::validate`], has 1..=[`sightline_vision::MAX_RANGES`] boxes, on the half
/// scale no hue bound above 180, each box matches some HSV colour (its low corner), and its
/// boxes print (`Display`) as texts that parse back to the same spec.
pub fn color_spec(data: &[u8]) {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let Some(t) = text(rest) else { return };
    let hue_full = mode & 1 != 0;
    let texts: Vec<&str> = t.lines().collect();
    let spec = match ColorSpec::parse(&texts, hue_full) {
        Ok(s) => s,
        Err(e) => {
            check_error(&e, "");
            // A range error names the text it refuses, quoted as the message shows it.
            let msg = e.to_string();
            if msg.starts_with("bad colour range") {
                assert!(
                    texts.iter().any(|x| msg.contains(&format!("{x:?}"))),
                    "error names none of the texts: {msg:?}"
                );
            }
            return;
        }
    };
    spec.validate().expect("a parsed spec validates");
    assert_eq!(spec.hue_full, hue_full);
    assert!(!spec.ranges.is_empty() && spec.ranges.len() <= sightline_vision::MAX_RANGES);
    for r in &spec.ranges {
        if !hue_full {
            assert!(r.lo[0] <= 180 && r.hi[0] <= 180, "hue above 180: {r}");
        }
        // On the half scale hue 180 does not exist: a box from 180 wraps to its high bound.
        let h = if hue_full || r.lo[0] < 180 {
            r.lo[0]
        } else {
            r.hi[0]
        };
        assert!(
            spec.contains_hsv([h, r.lo[1], r.lo[2]]),
            "box {r} matches not even its low corner"
        );
    }
    let printed: Vec<String> = spec.ranges.iter().map(ToString::to_string).collect();
    let back = ColorSpec::parse(&printed, hue_full)
        .unwrap_or_else(|e| panic!("printed ranges {printed:?} do not parse: {e}"));
    assert_eq!(back, spec, "colour spec round trip");
}
