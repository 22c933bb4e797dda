//! Targets of `sightline-live`: the MJPEG stream parsers (multipart body, chunked transfer
//! coding, response head), the source URI parser and the JPEG decoder of camera frames.

use sightline_live::SourceUri;
use sightline_live::multipart::{
    ChunkedDecoder, MultipartError, MultipartParser, Part, content_type_boundary,
    parse_response_head,
};

use crate::{check_error, text};

/// Cut points for the split-invariance checks: the first byte of the input picks a stride,
/// the data is fed in pieces of `1 + (stride + i) % 7` bytes.
fn pieces(data: &[u8], seed: u8) -> impl Iterator<Item = &[u8]> {
    let mut rest = data;
    let mut i = usize::from(seed);
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let n = (1 + i % 7).min(rest.len());
        i += 1;
        let (a, b) = rest.split_at(n);
        rest = b;
        Some(a)
    })
}

/// What a parser made of a stream: the parts in order, the first error, and `finish`.
type Outcome = (
    Vec<Part>,
    Option<MultipartError>,
    Result<(), MultipartError>,
);

fn run_multipart(boundary: Option<&str>, feeds: impl Iterator<Item = impl AsRef<[u8]>>) -> Outcome {
    // Small limits so that the size checks are reached by short inputs.
    let mut p = MultipartParser::new(boundary).with_limits(512, 64);
    let mut parts = Vec::new();
    let mut error = None;
    for chunk in feeds {
        p.feed(chunk.as_ref());
        // Bounded: each part consumes input; an error ends the stream.
        loop {
            match p.next_part() {
                Ok(Some(part)) => {
                    assert!(part.body.len() <= 512, "part over the limit");
                    parts.push(part);
                }
                Ok(None) => break,
                Err(e) => {
                    assert!(!e.to_string().contains('\n'), "two-line error: {e}");
                    error.get_or_insert(e);
                    break;
                }
            }
        }
    }
    (parts, error, p.finish())
}

/// The `multipart/x-mixed-replace` parser. The first input byte chooses the boundary (given as
/// `--frame`, `frame`, or learnt from the body) and the feeding pattern; the rest is the body.
///
/// Property (the parser's documented invariant): the same parts in the same order, the same
/// first error and the same end state whether the body is fed whole, in small pieces, or byte
/// by byte; parts respect the size limit; errors are one line. One allowance: where a limit
/// error ends either run, the run that stopped earlier has a prefix of the other's parts (a
/// limit is checked on what is buffered, and a delimiter still arriving counts towards it).
pub fn mjpeg_multipart(data: &[u8]) {
    let Some((&mode, body)) = data.split_first() else {
        return;
    };
    let boundary = match mode % 3 {
        0 => Some("--frame"),
        1 => Some("frame"),
        _ => None,
    };
    let whole = run_multipart(boundary, std::iter::once(body));
    let split = run_multipart(boundary, pieces(body, mode));
    consistent(&whole, &split, "fed whole vs in pieces");
    if body.len() <= 256 {
        let bytes = run_multipart(boundary, body.chunks(1));
        consistent(&whole, &bytes, "fed whole vs byte by byte");
    }
}

fn is_limit(e: &Option<MultipartError>) -> bool {
    matches!(
        e,
        Some(
            MultipartError::PartTooLarge { .. }
                | MultipartError::NoBoundary { .. }
                | MultipartError::HeaderTooLong { .. }
        )
    )
}

fn consistent(a: &Outcome, b: &Outcome, what: &str) {
    if is_limit(&a.1) || is_limit(&b.1) {
        let n = a.0.len().min(b.0.len());
        assert_eq!(a.0[..n], b.0[..n], "{what}: parts before a limit error");
        let shorter = if a.0.len() < b.0.len() { a } else { b };
        assert!(
            a.0.len() == b.0.len() || is_limit(&shorter.1),
            "{what}: one run stopped early without a limit error: {:?} vs {:?}",
            a.1,
            b.1
        );
    } else {
        assert_eq!(a, b, "{what}");
    }
}

/// Chunked transfer coding ([`ChunkedDecoder`]).
///
/// Property: the decoded bytes, the error and the end state do not depend on how the input is
/// split; the output is never longer than the input; errors are one line.
pub fn http_chunked(data: &[u8]) {
    let Some((&mode, body)) = data.split_first() else {
        return;
    };
    let run = |feeds: &mut dyn Iterator<Item = &[u8]>| {
        let mut d = ChunkedDecoder::default();
        let mut out = Vec::new();
        let mut err = None;
        for chunk in feeds {
            if let Err(e) = d.feed(chunk, &mut out) {
                assert!(!e.to_string().contains('\n'), "two-line error: {e}");
                err = Some(e);
                break;
            }
        }
        assert!(out.len() <= body.len());
        (out, err, d.is_done(), d.at_boundary())
    };
    let whole = run(&mut std::iter::once(body));
    let split = run(&mut pieces(body, mode));
    assert_eq!(whole.0, split.0, "decoded bytes, whole vs in pieces");
    assert_eq!(whole.1, split.1, "error, whole vs in pieces");
    assert_eq!(whole.2, split.2, "done, whole vs in pieces");
    if whole.1.is_none() {
        assert_eq!(whole.3, split.3, "at_boundary, whole vs in pieces");
    }
}

/// The HTTP response head ([`parse_response_head`], then [`content_type_boundary`] of its
/// `Content-Type`).
///
/// Properties: a complete head's length is within the input and the same head is found in any
/// longer input starting with it; an incomplete one stays incomplete (or becomes an error) for
/// every prefix; errors are one line.
pub fn http_response_head(data: &[u8]) {
    match parse_response_head(data) {
        Ok(Some((head, n))) => {
            assert!(n <= data.len());
            // The head ends at a line end: what precedes is all it read.
            let again = parse_response_head(&data[..n])
                .expect("the head alone parses")
                .expect("the head alone is complete");
            assert_eq!(again, (head.clone(), n));
            if let Some(ct) = head.header("content-type") {
                let (media, boundary) = content_type_boundary(ct);
                assert_eq!(media, media.to_ascii_lowercase());
                assert!(boundary.is_none_or(|b| !b.is_empty()));
            }
        }
        Ok(None) => {
            for cut in [data.len() / 2, data.len().saturating_sub(1)] {
                if let Ok(Some(_)) = parse_response_head(&data[..cut]) {
                    panic!("a prefix of an incomplete head is complete (cut {cut})");
                }
            }
        }
        Err(e) => assert!(!e.contains('\n'), "two-line error: {e}"),
    }
}

/// Source URIs ([`SourceUri::parse`]).
///
/// Properties: errors are one line; an accepted URI prints ([`std::fmt::Display`]) as text
/// that parses back to the same value (for `http:` without the fragment's connection options,
/// which the display leaves out by design: it is the URL as sent to the camera).
pub fn source_uri(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let uri = match SourceUri::parse(t) {
        Ok(u) => u,
        Err(e) => return check_error(&e, ""),
    };
    let printed = uri.to_string();
    let mut back = SourceUri::parse(&printed)
        .unwrap_or_else(|e| panic!("`{t}` prints as `{printed}`, which does not parse: {e}"));
    if let (SourceUri::Http(b), SourceUri::Http(u)) = (&mut back, &uri) {
        b.options = u.options;
    }
    if let (SourceUri::SideBySide(b), SourceUri::SideBySide(u)) = (&mut back, &uri)
        && let (SourceUri::Http(b), SourceUri::Http(u)) = (&mut **b, &**u)
    {
        b.options = u.options;
    }
    assert_eq!(back, uri, "`{t}` prints as `{printed}`");
}

/// The JPEG decoder of camera frames ([`sightline_live::decode_jpeg`]).
///
/// Properties: errors are one line; a decoded frame has a non-zero size and `3·w·h` bytes.
pub fn live_jpeg(data: &[u8]) {
    match sightline_live::decode_jpeg(data) {
        Ok(img) => {
            assert!(img.width() > 0 && img.height() > 0);
            assert_eq!(
                img.as_raw().len(),
                3 * img.width() as usize * img.height() as usize
            );
        }
        Err(e) => assert!(!e.contains('\n'), "two-line error: {e}"),
    }
}
