//! The sans-IO MJPEG parsers on every framing real cameras send, split at every position, and
//! on truncated streams. Expected values: the bodies written into each stream (a parser must
//! return exactly them, in order), RFC 2046 §5.1.1 (multipart) and RFC 9112 §7.1 (chunked).

use proptest::prelude::*;
use sightline_live::multipart::{ChunkedDecoder, MultipartError, MultipartParser, Part};

/// Three small JPEG-shaped bodies (SOI … EOI) whose bytes include CR, LF, dashes and the
/// boundary's letters, so a sloppy search would cut them.
fn small_bodies() -> Vec<Vec<u8>> {
    vec![
        b"\xFF\xD8\xFF\xE0--fram\r\n\r\nfr-ame--\n\xFF\xD9".to_vec(),
        b"\xFF\xD8\x00\x01\x02-\r\n-\xFF\xD9".to_vec(),
        b"\xFF\xD8\xFF\xDB\x00\x43frame\xFF\xD9".to_vec(),
    ]
}

/// The real JPEGs of the OpenCV stereo sample.
fn real_bodies() -> Vec<Vec<u8>> {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-stereo-chessboard"
    );
    ["left01.jpg", "right01.jpg", "left02.jpg"]
        .iter()
        .map(|f| std::fs::read(format!("{dir}/{f}")).unwrap())
        .collect()
}

/// How a stream frames its parts.
#[derive(Debug, Clone, Copy)]
struct Framing {
    /// The boundary parameter of the Content-Type header (`None`: no parameter).
    param: Option<&'static str>,
    /// The delimiter line the body uses (without line end).
    delim: &'static str,
    /// Line end.
    eol: &'static str,
    /// Send Content-Length.
    length: bool,
    /// Send part headers at all.
    headers: bool,
    /// Put the line break before each delimiter (false: glued to the body's last byte).
    break_before: bool,
    /// Junk before the first delimiter.
    preamble: &'static str,
    /// End with the close delimiter.
    close: bool,
}

const BASE: Framing = Framing {
    param: Some("frame"),
    delim: "--frame",
    eol: "\r\n",
    length: true,
    headers: true,
    break_before: true,
    preamble: "",
    close: false,
};

fn framings() -> Vec<(&'static str, Framing)> {
    vec![
        ("standard CRLF with Content-Length", BASE),
        (
            "param with leading dashes, body uses it literally",
            Framing {
                param: Some("--frame"),
                ..BASE
            },
        ),
        (
            "param with leading dashes, body adds two more",
            Framing {
                param: Some("--frame"),
                delim: "----frame",
                ..BASE
            },
        ),
        (
            "quoted param",
            Framing {
                param: Some("\"frame\""),
                ..BASE
            },
        ),
        ("LF only", Framing { eol: "\n", ..BASE }),
        (
            "no Content-Length",
            Framing {
                length: false,
                ..BASE
            },
        ),
        (
            "no Content-Length, LF, delimiter glued to the JPEG",
            Framing {
                length: false,
                eol: "\n",
                break_before: false,
                ..BASE
            },
        ),
        (
            "no part headers at all",
            Framing {
                length: false,
                headers: false,
                ..BASE
            },
        ),
        (
            "no boundary parameter (learnt from the body)",
            Framing {
                param: None,
                ..BASE
            },
        ),
        (
            "preamble and close delimiter",
            Framing {
                preamble: "this is the preamble\r\n",
                close: true,
                ..BASE
            },
        ),
        (
            "body without dashes on the delimiter line",
            Framing {
                param: Some("frame"),
                delim: "frame",
                length: true,
                ..BASE
            },
        ),
    ]
}

fn build(f: &Framing, bodies: &[Vec<u8>]) -> Vec<u8> {
    let mut s = Vec::new();
    s.extend_from_slice(f.preamble.as_bytes());
    for (i, b) in bodies.iter().enumerate() {
        if i > 0 && f.break_before {
            s.extend_from_slice(f.eol.as_bytes());
        }
        s.extend_from_slice(f.delim.as_bytes());
        s.extend_from_slice(f.eol.as_bytes());
        if f.headers {
            s.extend_from_slice(format!("Content-Type: image/jpeg{}", f.eol).as_bytes());
            if f.length {
                s.extend_from_slice(format!("Content-Length: {}{}", b.len(), f.eol).as_bytes());
            }
            s.extend_from_slice(format!("X-Timestamp: {}.000100{}", 1000 + i, f.eol).as_bytes());
            s.extend_from_slice(f.eol.as_bytes());
        }
        s.extend_from_slice(b);
    }
    if f.break_before {
        s.extend_from_slice(f.eol.as_bytes());
    }
    s.extend_from_slice(f.delim.as_bytes());
    if f.close {
        s.extend_from_slice(b"--");
    }
    s.extend_from_slice(f.eol.as_bytes());
    s
}

/// Feed `stream` in the given chunk sizes (cycled), collecting every part.
fn parse_chunked(
    param: Option<&str>,
    stream: &[u8],
    sizes: &[usize],
) -> (Vec<Part>, MultipartParser) {
    let mut p = MultipartParser::new(param);
    let mut parts = Vec::new();
    let mut off = 0;
    let mut k = 0;
    while off < stream.len() {
        let n = sizes[k % sizes.len()].max(1).min(stream.len() - off);
        k += 1;
        p.feed(&stream[off..off + n]);
        off += n;
        while let Some(part) = p.next_part().unwrap() {
            parts.push(part);
        }
    }
    (parts, p)
}

fn bodies_of(parts: &[Part]) -> Vec<Vec<u8>> {
    parts.iter().map(|p| p.body.clone()).collect()
}

#[test]
fn every_framing_split_at_every_position_gives_the_bodies_back() {
    let bodies = small_bodies();
    for (name, f) in framings() {
        let stream = build(&f, &bodies);
        // Whole, then split in two at every position, then byte by byte.
        let (parts, p) = parse_chunked(f.param, &stream, &[stream.len()]);
        assert_eq!(bodies_of(&parts), bodies, "{name}: whole");
        assert_eq!(p.is_closed(), f.close, "{name}");
        assert!(p.finish().is_ok(), "{name}");
        for cut in 1..stream.len() {
            let (parts, _) = parse_chunked(f.param, &stream, &[cut, stream.len()]);
            assert_eq!(bodies_of(&parts), bodies, "{name}: split at {cut}");
        }
        let (parts, _) = parse_chunked(f.param, &stream, &[1]);
        assert_eq!(bodies_of(&parts), bodies, "{name}: byte by byte");
        if f.headers {
            assert_eq!(
                parts[2].header("x-timestamp"),
                Some("1002.000100"),
                "{name}"
            );
        }
    }
}

#[test]
fn real_jpegs_through_every_framing_in_odd_chunks() {
    let bodies = real_bodies();
    for (name, f) in framings() {
        let stream = build(&f, &bodies);
        for sizes in [&[1usize, 3, 1400][..], &[4096], &[65536], &[7, 13]] {
            let (parts, _) = parse_chunked(f.param, &stream, sizes);
            assert_eq!(bodies_of(&parts), bodies, "{name}: chunks {sizes:?}");
        }
        // The parts decode to the 640x480 images they are.
        let img = sightline_live::decode_jpeg(&bodies[1]).unwrap();
        assert_eq!(img.dimensions(), (640, 480));
    }
}

#[test]
fn truncated_streams_give_the_complete_parts_and_say_where_they_were_cut() {
    let bodies = small_bodies();
    for (name, f) in framings() {
        let stream = build(&f, &bodies);
        for cut in 0..stream.len() {
            let (parts, p) = parse_chunked(f.param, &stream[..cut], &[cut.max(1)]);
            // Every part returned is one of the bodies, in order, complete.
            assert_eq!(
                bodies_of(&parts),
                bodies[..parts.len()].to_vec(),
                "{name}: cut {cut}"
            );
            match p.finish() {
                Ok(()) => assert!(!p.in_part() || p.buffered() == 0, "{name}: cut {cut}"),
                Err(MultipartError::Truncated { part, .. }) => {
                    assert_eq!(part as usize, parts.len(), "{name}: cut {cut}")
                }
                Err(e) => panic!("{name}: cut {cut}: {e}"),
            }
        }
    }
}

#[test]
fn a_short_content_length_resyncs_at_the_next_delimiter() {
    // mjpg-streamer forks and some cameras under-report Content-Length: the part is cut short
    // (its JPEG will not decode), but the stream goes on at the next delimiter, counted.
    let bodies = small_bodies();
    let mut stream = Vec::new();
    for (i, b) in bodies.iter().enumerate() {
        let len = if i == 1 { b.len() - 3 } else { b.len() };
        stream.extend_from_slice(
            format!("--frame\r\nContent-Type: image/jpeg\r\nContent-Length: {len}\r\n\r\n")
                .as_bytes(),
        );
        stream.extend_from_slice(b);
        stream.extend_from_slice(b"\r\n");
    }
    stream.extend_from_slice(b"--frame\r\n");
    let (parts, p) = parse_chunked(Some("frame"), &stream, &[5]);
    assert_eq!(parts.len(), 3);
    assert_eq!(parts[0].body, bodies[0]);
    assert_eq!(parts[1].body, bodies[1][..bodies[1].len() - 3]);
    assert_eq!(parts[2].body, bodies[2]);
    assert_eq!(p.stats().resyncs, 1);
    assert_eq!(p.stats().skipped_bytes, 3 + 2); // the 3 bytes and the CRLF after them
}

#[test]
fn limits_are_errors_not_unbounded_buffers() {
    // A body with no delimiter within the limit, a Content-Length above it, a header line
    // without end, garbage without any boundary: each a typed error naming the limit.
    let mut p = MultipartParser::new(Some("b")).with_limits(1000, 64);
    p.feed(b"--b\r\n\r\n\xFF\xD8");
    p.feed(&[0u8; 2000]);
    assert!(matches!(
        p.next_part(),
        Err(MultipartError::PartTooLarge { limit: 1000, .. })
    ));
    let mut p = MultipartParser::new(Some("b")).with_limits(1000, 64);
    p.feed(b"--b\r\nContent-Length: 5000\r\n\r\n");
    assert_eq!(
        p.next_part().unwrap_err().to_string(),
        "multipart part 0 exceeds 1000 bytes (Content-Length 5000)"
    );
    let mut p = MultipartParser::new(Some("b")).with_limits(1000, 64);
    p.feed(b"--b\r\nX-Long: ");
    p.feed(&[b'a'; 100]);
    assert!(matches!(
        p.next_part(),
        Err(MultipartError::HeaderTooLong { .. })
    ));
    let mut p = MultipartParser::new(Some("b")).with_limits(1000, 64);
    p.feed(b"--b\r\nContent-Length: twelve\r\n\r\n");
    assert_eq!(
        p.next_part().unwrap_err().to_string(),
        "multipart part 0: Content-Length `twelve` is not a byte count"
    );
    let mut p = MultipartParser::new(Some("b")).with_limits(1000, 64);
    p.feed(&[b'x'; 1500]);
    assert_eq!(
        p.next_part().unwrap_err().to_string(),
        "no multipart boundary `--b` in the first 1000 bytes of the body"
    );
}

#[test]
fn fuzz_mjpeg_multipart_limits_hold_when_the_delimiter_comes_in_the_same_read() {
    // Found by the `mjpeg_multipart` fuzz target (fuzz/regressions/mjpeg_multipart/): a body,
    // junk or header line over the limit was accepted when its end arrived in the same feed,
    // and refused when fed in pieces. Expected: the limit errors of
    // `limits_are_errors_not_unbounded_buffers`, fed whole or byte by byte alike.
    type IsLimit = fn(&MultipartError) -> bool;
    let cases: [(&[u8], IsLimit); 3] = [
        (b"--b\r\n\r\n\xFF\xD8", |e| {
            matches!(e, MultipartError::PartTooLarge { limit: 1000, .. })
        }),
        (b"", |e| {
            matches!(e, MultipartError::NoBoundary { limit: 1000, .. })
        }),
        (b"--b\r\nX-Long: ", |e| {
            matches!(e, MultipartError::HeaderTooLong { limit: 64, .. })
        }),
    ];
    for (i, (head, is_limit)) in cases.iter().enumerate() {
        let mut stream = head.to_vec();
        stream.extend(std::iter::repeat_n(b'a', 1500));
        stream.extend(b"\r\n--b\r\n\r\nnext\r\n--b--\r\n");
        for split in [stream.len(), 1] {
            let mut p = MultipartParser::new(Some("b")).with_limits(1000, 64);
            let mut got = None;
            for piece in stream.chunks(split) {
                p.feed(piece);
                match p.next_part() {
                    Ok(Some(part)) => {
                        panic!("case {i}, split {split}: part of {} bytes", part.body.len())
                    }
                    Ok(None) => {}
                    Err(e) => {
                        got = Some(e);
                        break;
                    }
                }
            }
            let e = got.unwrap_or_else(|| panic!("case {i}, split {split}: no error"));
            assert!(is_limit(&e), "case {i}, split {split}: {e}");
        }
    }
}

/// Chunked transfer coding of `body` with the given chunk sizes (cycled), extensions on
/// some chunks, a trailer at the end.
fn chunk_encode(body: &[u8], sizes: &[usize], eol: &str) -> Vec<u8> {
    let mut out = Vec::new();
    let mut off = 0;
    let mut k = 0;
    while off < body.len() {
        let n = sizes[k % sizes.len()].max(1).min(body.len() - off);
        let ext = if k % 3 == 1 { ";name=val" } else { "" };
        out.extend_from_slice(format!("{n:X}{ext}{eol}").as_bytes());
        out.extend_from_slice(&body[off..off + n]);
        out.extend_from_slice(eol.as_bytes());
        off += n;
        k += 1;
    }
    out.extend_from_slice(format!("0{eol}X-Trailer: 1{eol}{eol}").as_bytes());
    out
}

#[test]
fn chunked_transfer_of_an_mjpeg_stream_decodes_at_any_split() {
    let bodies = small_bodies();
    let stream = build(&BASE, &bodies);
    for eol in ["\r\n", "\n"] {
        for sizes in [&[1usize][..], &[5, 17], &[4096]] {
            let wire = chunk_encode(&stream, sizes, eol);
            for cut in 1..wire.len() {
                let mut d = ChunkedDecoder::default();
                let mut out = Vec::new();
                d.feed(&wire[..cut], &mut out).unwrap();
                d.feed(&wire[cut..], &mut out).unwrap();
                assert_eq!(out, stream, "eol {eol:?} sizes {sizes:?} cut {cut}");
                assert!(d.is_done());
            }
        }
    }
    let mut d = ChunkedDecoder::default();
    let e = d.feed(b"zz\r\n", &mut Vec::new()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "chunked transfer coding: chunk size `zz` is not hexadecimal"
    );
    let mut d = ChunkedDecoder::default();
    let e = d.feed(b"2\r\nabX", &mut Vec::new()).unwrap_err();
    assert!(e.to_string().contains("byte 0x58 after a chunk's data"));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Any body bytes (not containing the delimiter), any framing with Content-Length, any
    /// chunking of the stream: the bodies come back.
    #[test]
    fn random_bodies_and_chunkings_round_trip(
        bodies in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..300), 1..5),
        sizes in prop::collection::vec(1usize..64, 1..8),
        which in 0usize..11,
    ) {
        let (_, mut f) = framings()[which];
        // Without Content-Length a body may not hold the delimiter: keep the length framings,
        // and make random bodies JPEG-shaped for the header-less framing.
        f.length = true;
        f.headers = true;
        let stream = build(&f, &bodies);
        let (parts, _) = parse_chunked(f.param, &stream, &sizes);
        prop_assert_eq!(bodies_of(&parts), bodies);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Bad input never panics: arbitrary bytes (biased towards the characters framing is made
    /// of) through the response-head parser, the chunked decoder and the multipart parser, in
    /// arbitrary pieces, end in parts, `Ok(None)` or a typed error.
    #[test]
    fn garbage_never_panics(
        bytes in prop::collection::vec(
            prop_oneof![any::<u8>(), Just(b'-'), Just(b'\r'), Just(b'\n'), Just(b'b'), Just(b':')],
            0..2000,
        ),
        sizes in prop::collection::vec(1usize..300, 1..6),
        boundary in prop_oneof![Just(None), Just(Some("b")), Just(Some("--b")), Just(Some("\"\""))],
    ) {
        let _ = sightline_live::multipart::parse_response_head(&bytes);
        let mut d = ChunkedDecoder::default();
        let mut out = Vec::new();
        let mut p = MultipartParser::new(boundary).with_limits(4096, 256);
        let (mut off, mut k) = (0, 0);
        while off < bytes.len() {
            let n = sizes[k % sizes.len()].min(bytes.len() - off);
            k += 1;
            let _ = d.feed(&bytes[off..off + n], &mut out);
            p.feed(&bytes[off..off + n]);
            off += n;
            while let Ok(Some(part)) = p.next_part() {
                prop_assert!(part.body.len() <= 4096);
            }
        }
        let _ = p.finish();
    }
}

#[test]
fn fuzz_mjpeg_multipart_long_padding_after_a_split_delimiter_is_still_a_delimiter() {
    // Found by the `mjpeg_multipart` fuzz target (fuzz/regressions/mjpeg_multipart/
    // long_padding_after_a_split_delimiter): a body without Content-Length ends at a delimiter
    // followed by more than 64 spaces before its line end. RFC 2046 §5.1.1 allows any amount of
    // such "transport padding". Fed whole, the part came out; fed in pieces that cut the
    // padding, the search restarted 64 bytes before the end of what it had seen, past the
    // delimiter, and the part never came. Expected: the same two parts for every split.
    let mut stream = b"--b\r\n\r\nfirst".to_vec();
    stream.extend(b"\r\n--b");
    stream.extend(std::iter::repeat_n(b' ', 200));
    stream.extend(b"\r\n\r\nsecond\r\n--b-");
    stream.extend(b"-\r\n");
    for split in [stream.len(), 100, 7, 1] {
        let mut p = MultipartParser::new(Some("b"));
        let mut bodies = Vec::new();
        for piece in stream.chunks(split) {
            p.feed(piece);
            while let Some(part) = p.next_part().unwrap() {
                bodies.push(String::from_utf8(part.body).unwrap());
            }
        }
        assert_eq!(bodies, ["first", "second"], "split {split}");
        assert!(p.is_closed(), "split {split}");
        p.finish().unwrap();
    }
}
