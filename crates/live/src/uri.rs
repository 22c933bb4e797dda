//! Source URIs, parsed once into a typed value.
//!
//! | URI | source |
//! |---|---|
//! | `http://[USER:PASS@]HOST[:PORT]/PATH[?QUERY][#timeout_ms=…&reconnect=…]` | MJPEG over HTTP; the query is the camera's, our options go in the fragment (never sent) |
//! | `v4l2:/dev/videoN[?width=…&height=…&fps=…&format=mjpg\|yuyv]` | a Linux camera (feature `v4l2`) |
//! | `sbs:URI` | one source carrying both images side by side, split at half width |
//! | `dir:PATH[?fps=…&loop=0\|1]` | an image folder replayed at `fps` (default 30) |
//!
//! ```
//! use sightline_live::SourceUri;
//! let u: SourceUri = "sbs:v4l2:/dev/video0?width=2560&height=720&format=yuyv".parse().unwrap();
//! assert_eq!(u.to_string(), "sbs:v4l2:/dev/video0?width=2560&height=720&format=yuyv");
//! assert!(u.is_side_by_side());
//! let e = "rtsp://cam/stream".parse::<SourceUri>().unwrap_err();
//! assert!(e.to_string().starts_with("`rtsp://cam/stream`: unknown source scheme `rtsp`"));
//! let e = "dir:frames?fps=0".parse::<SourceUri>().unwrap_err();
//! assert_eq!(e.to_string(),
//!     "`dir:frames?fps=0`: parameter `fps` = `0`: must be a finite number > 0 (frames per second)");
//! ```

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Duration;

use crate::error::LiveError;

/// Default replay rate of `dir:` (frames per second).
pub const DEFAULT_DIR_FPS: f64 = 30.0;

/// A parsed source URI.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceUri {
    /// `http://…`: an MJPEG stream.
    Http(HttpSpec),
    /// `v4l2:/dev/videoN…`: a V4L2 capture device.
    V4l2(V4l2Spec),
    /// `sbs:URI`: the inner source's frames carry left | right side by side.
    SideBySide(Box<SourceUri>),
    /// `dir:PATH…`: an image folder replayed at a rate.
    Dir(DirSpec),
}

impl SourceUri {
    /// Parse `text` (see the [module docs](self)). A control character (a line break, a NUL)
    /// is refused wherever it is, with the text escaped in the message, which stays one line
    /// (RFC 3986 §2 allows none in a URI; found by the `source_uri` fuzz target).
    pub fn parse(text: &str) -> Result<Self, LiveError> {
        let uri = text.trim();
        if let Some((at, c)) = uri.char_indices().find(|(_, c)| c.is_control()) {
            return Err(LiveError::BadUri {
                uri: uri.escape_debug().to_string(),
                message: format!(
                    "control character U+{:04X} at byte {at} (a URI has none)",
                    u32::from(c)
                ),
            });
        }
        parse_in(uri, uri)
    }

    /// Whether this is an `sbs:` source (both images from one device).
    pub fn is_side_by_side(&self) -> bool {
        matches!(self, SourceUri::SideBySide(_))
    }
}

impl FromStr for SourceUri {
    type Err = LiveError;
    fn from_str(s: &str) -> Result<Self, LiveError> {
        SourceUri::parse(s)
    }
}

impl fmt::Display for SourceUri {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SourceUri::Http(h) => f.write_str(&h.url),
            SourceUri::V4l2(v) => {
                write!(f, "v4l2:{}", v.device.display())?;
                let mut q = Query::default();
                q.opt("width", v.width);
                q.opt("height", v.height);
                q.opt("fps", v.fps);
                q.opt("format", v.format.map(|p| p.name()));
                f.write_str(&q.0)
            }
            SourceUri::SideBySide(inner) => write!(f, "sbs:{inner}"),
            SourceUri::Dir(d) => {
                write!(f, "dir:{}", d.path.display())?;
                let mut q = Query::default();
                q.opt("fps", d.fps_given.then_some(d.fps));
                q.opt("loop", d.looped.then_some(1));
                f.write_str(&q.0)
            }
        }
    }
}

#[derive(Default)]
struct Query(String);

impl Query {
    fn opt(&mut self, k: &str, v: Option<impl fmt::Display>) {
        if let Some(v) = v {
            self.0.push(if self.0.is_empty() { '?' } else { '&' });
            self.0.push_str(&format!("{k}={v}"));
        }
    }
}

/// An MJPEG-over-HTTP source.
#[derive(Debug, Clone, PartialEq)]
pub struct HttpSpec {
    /// The URL as sent (without the fragment), for messages and [`fmt::Display`].
    pub url: String,
    /// Host name or address (IPv6 without brackets).
    pub host: String,
    /// TCP port (default 80).
    pub port: u16,
    /// The request target: path and query (`/stream?x=1`).
    pub target: String,
    /// `user:password` from the URL, sent as HTTP Basic authorisation.
    pub userinfo: Option<String>,
    /// Connection options (from the fragment).
    pub options: HttpOptions,
}

/// Options of an MJPEG-over-HTTP source, given in the URL's fragment
/// (`#timeout_ms=3000&reconnect=5`), which is never sent to the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HttpOptions {
    /// Connect and read timeout (`timeout_ms`, default 5000): a stream silent this long is
    /// dropped and reconnected.
    pub timeout: Duration,
    /// Reconnection attempts after a drop before giving up (`reconnect`, default 10; 0 = never
    /// reconnect). Attempts back off from 100 ms, doubling up to 2 s.
    pub reconnect: u32,
    /// First backoff delay.
    pub backoff_initial: Duration,
    /// Largest backoff delay.
    pub backoff_max: Duration,
}

impl Default for HttpOptions {
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(5000),
            reconnect: 10,
            backoff_initial: Duration::from_millis(100),
            backoff_max: Duration::from_secs(2),
        }
    }
}

impl HttpOptions {
    /// The delay before reconnection attempt `attempt` (1-based): initial · 2^(attempt−1),
    /// capped at the maximum.
    ///
    /// ```
    /// use std::time::Duration;
    /// let o = sightline_live::HttpOptions::default();
    /// assert_eq!(o.backoff(1), Duration::from_millis(100));
    /// assert_eq!(o.backoff(3), Duration::from_millis(400));
    /// assert_eq!(o.backoff(30), Duration::from_secs(2));
    /// ```
    pub fn backoff(&self, attempt: u32) -> Duration {
        let factor = 1u32 << attempt.saturating_sub(1).min(20);
        self.backoff_initial
            .saturating_mul(factor)
            .min(self.backoff_max)
    }
}

/// Pixel format requested from a V4L2 device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelFormat {
    /// Motion-JPEG (`MJPG`): each buffer one JPEG.
    Mjpg,
    /// YUYV 4:2:2 (`YUYV`), converted to RGB with BT.601 limited range (as OpenCV's
    /// `COLOR_YUV2RGB_YUYV`).
    Yuyv,
}

impl PixelFormat {
    /// The name used in URIs (`mjpg`, `yuyv`).
    pub fn name(self) -> &'static str {
        match self {
            PixelFormat::Mjpg => "mjpg",
            PixelFormat::Yuyv => "yuyv",
        }
    }

    /// The V4L2 FourCC.
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            PixelFormat::Mjpg => *b"MJPG",
            PixelFormat::Yuyv => *b"YUYV",
        }
    }
}

/// A V4L2 capture device and the format to ask it for (unset = the device's current one).
#[derive(Debug, Clone, PartialEq)]
pub struct V4l2Spec {
    /// `/dev/videoN`.
    pub device: PathBuf,
    /// Width (px).
    pub width: Option<u32>,
    /// Height (px).
    pub height: Option<u32>,
    /// Frame rate (frames per second).
    pub fps: Option<u32>,
    /// Pixel format.
    pub format: Option<PixelFormat>,
}

/// An image folder replayed as a camera.
#[derive(Debug, Clone, PartialEq)]
pub struct DirSpec {
    /// The folder.
    pub path: PathBuf,
    /// Frames per second (default [`DEFAULT_DIR_FPS`]).
    pub fps: f64,
    /// Whether `fps` was given (for [`fmt::Display`]).
    pub fps_given: bool,
    /// Start again from the first image after the last (`loop=1`).
    pub looped: bool,
}

fn parse_in(whole: &str, uri: &str) -> Result<SourceUri, LiveError> {
    let bad = |message: String| LiveError::BadUri {
        uri: whole.to_owned(),
        message,
    };
    if let Some(rest) = uri.strip_prefix("sbs:") {
        if rest.starts_with("sbs:") {
            return Err(bad("`sbs:` cannot be nested".into()));
        }
        if rest.is_empty() {
            return Err(bad("`sbs:` needs a source URI after it".into()));
        }
        return Ok(SourceUri::SideBySide(Box::new(parse_in(whole, rest)?)));
    }
    if let Some(rest) = uri.strip_prefix("http://") {
        return parse_http(whole, uri, rest).map(SourceUri::Http);
    }
    if let Some(rest) = uri.strip_prefix("v4l2:") {
        return parse_v4l2(whole, rest).map(SourceUri::V4l2);
    }
    if let Some(rest) = uri.strip_prefix("dir:") {
        return parse_dir(whole, rest).map(SourceUri::Dir);
    }
    if uri.starts_with("https://") {
        return Err(bad(
            "https is not supported (MJPEG cameras serve plain http://)".into(),
        ));
    }
    let scheme = match uri.split_once(':') {
        Some((s, _)) if !s.is_empty() => s.to_owned(),
        _ => uri.to_owned(),
    };
    Err(LiveError::UnknownScheme {
        uri: whole.to_owned(),
        scheme,
    })
}

/// `k=v&k=v` pairs; a key twice or without `=value` is an error.
fn pairs<'a>(whole: &str, query: &'a str) -> Result<Vec<(&'a str, &'a str)>, LiveError> {
    let mut out: Vec<(&str, &str)> = Vec::new();
    for item in query.split('&').filter(|s| !s.is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| bad_value(whole, item, "", "expected key=value"))?;
        if out.iter().any(|(k2, _)| *k2 == k) {
            return Err(bad_value(whole, k, v, "given twice"));
        }
        out.push((k, v));
    }
    Ok(out)
}

fn bad_value(whole: &str, k: &str, v: &str, expected: &'static str) -> LiveError {
    LiveError::BadParameter {
        uri: whole.to_owned(),
        key: k.to_owned(),
        value: v.to_owned(),
        expected,
    }
}

fn unknown_key(whole: &str, k: &str, allowed: &'static str) -> LiveError {
    LiveError::UnknownParameter {
        uri: whole.to_owned(),
        key: k.to_owned(),
        allowed,
    }
}

fn positive_u32(whole: &str, k: &str, v: &str) -> Result<u32, LiveError> {
    v.parse::<u32>()
        .ok()
        .filter(|&n| n > 0)
        .ok_or_else(|| bad_value(whole, k, v, "must be a whole number > 0"))
}

fn parse_http(whole: &str, url_full: &str, rest: &str) -> Result<HttpSpec, LiveError> {
    let bad = |message: String| LiveError::BadUri {
        uri: whole.to_owned(),
        message,
    };
    let (rest, fragment) = match rest.split_once('#') {
        Some((r, f)) => (r, Some(f)),
        None => (rest, None),
    };
    let url = match url_full.split_once('#') {
        Some((u, _)) => u.to_owned(),
        None => url_full.to_owned(),
    };
    // A space would end the request target of `GET TARGET HTTP/1.1` (RFC 9112 §3.2) and be lost
    // when the URI is printed and read back (found by the `source_uri` fuzz target).
    if let Some(at) = url.find(char::is_whitespace) {
        return Err(bad(format!(
            "white space at byte {at} of the URL (an HTTP URL has none: write it as %20)"
        )));
    }
    let (authority, target) = match rest.find(['/', '?']) {
        Some(i) => (&rest[..i], rest[i..].to_owned()),
        None => (rest, "/".to_owned()),
    };
    let target = if target.starts_with('?') {
        format!("/{target}")
    } else {
        target
    };
    let (userinfo, hostport) = match authority.rsplit_once('@') {
        Some((u, h)) => (Some(u.to_owned()), h),
        None => (None, authority),
    };
    let (host, port) = if let Some(v6) = hostport.strip_prefix('[') {
        let (h, after) = v6
            .split_once(']')
            .ok_or_else(|| bad("IPv6 host without a closing `]`".into()))?;
        let port = match after.strip_prefix(':') {
            Some(p) => Some(p),
            None if after.is_empty() => None,
            None => return Err(bad(format!("unexpected `{after}` after the IPv6 host"))),
        };
        (h.to_owned(), port)
    } else {
        match hostport.rsplit_once(':') {
            Some((h, p)) => (h.to_owned(), Some(p)),
            None => (hostport.to_owned(), None),
        }
    };
    if host.is_empty() {
        return Err(bad("no host after `http://`".into()));
    }
    let port = match port {
        None => 80,
        Some(p) => p
            .parse::<u16>()
            .ok()
            .filter(|&p| p > 0)
            .ok_or_else(|| bad(format!("port `{p}` is not a number in 1..=65535")))?,
    };
    let mut options = HttpOptions::default();
    if let Some(fragment) = fragment {
        for (k, v) in pairs(whole, fragment)? {
            match k {
                "timeout_ms" => {
                    let ms = v.parse::<u64>().ok().filter(|&n| n > 0).ok_or_else(|| {
                        bad_value(whole, k, v, "must be a whole number of ms > 0")
                    })?;
                    options.timeout = Duration::from_millis(ms);
                }
                "reconnect" => {
                    options.reconnect = v.parse::<u32>().map_err(|_| {
                        bad_value(
                            whole,
                            k,
                            v,
                            "must be a whole number of attempts (0 = never)",
                        )
                    })?;
                }
                _ => {
                    return Err(unknown_key(
                        whole,
                        k,
                        "timeout_ms, reconnect (in the #fragment)",
                    ));
                }
            }
        }
    }
    Ok(HttpSpec {
        url,
        host,
        port,
        target,
        userinfo,
        options,
    })
}

/// The path and the query of `PATH?QUERY`; white space around the path is not part of it (as
/// around the whole URI), so the URI prints as text that parses back the same (found by the
/// `source_uri` fuzz target: `v4l2:/dev/video0 ?` kept the space, printed without the `?`, and
/// read back without the space).
fn split_query(rest: &str) -> (&str, &str) {
    match rest.split_once('?') {
        Some((p, q)) => (p.trim(), q),
        None => (rest.trim(), ""),
    }
}

/// [`split_query`] of a scheme whose path is required: a [`LiveError::BadUri`] saying `missing`
/// when it is empty.
fn path_and_query<'a>(
    whole: &str,
    rest: &'a str,
    missing: &str,
) -> Result<(&'a str, &'a str), LiveError> {
    let (path, query) = split_query(rest);
    if path.is_empty() {
        return Err(LiveError::BadUri {
            uri: whole.to_owned(),
            message: missing.into(),
        });
    }
    Ok((path, query))
}

fn parse_v4l2(whole: &str, rest: &str) -> Result<V4l2Spec, LiveError> {
    let (path, query) = path_and_query(
        whole,
        rest,
        "no device after `v4l2:` (e.g. v4l2:/dev/video0)",
    )?;
    let mut spec = V4l2Spec {
        device: PathBuf::from(path),
        width: None,
        height: None,
        fps: None,
        format: None,
    };
    for (k, v) in pairs(whole, query)? {
        match k {
            "width" => spec.width = Some(positive_u32(whole, k, v)?),
            "height" => spec.height = Some(positive_u32(whole, k, v)?),
            "fps" => spec.fps = Some(positive_u32(whole, k, v)?),
            "format" => {
                spec.format = Some(match v.to_ascii_lowercase().as_str() {
                    "mjpg" | "mjpeg" => PixelFormat::Mjpg,
                    "yuyv" => PixelFormat::Yuyv,
                    _ => return Err(bad_value(whole, k, v, "expected mjpg or yuyv")),
                })
            }
            _ => return Err(unknown_key(whole, k, "width, height, fps, format")),
        }
    }
    if spec.width.is_some() != spec.height.is_some() {
        return Err(LiveError::BadUri {
            uri: whole.to_owned(),
            message: "`width` and `height` must be given together".into(),
        });
    }
    Ok(spec)
}

fn parse_dir(whole: &str, rest: &str) -> Result<DirSpec, LiveError> {
    let (path, query) = path_and_query(whole, rest, "no folder after `dir:`")?;
    let mut spec = DirSpec {
        path: PathBuf::from(path),
        fps: DEFAULT_DIR_FPS,
        fps_given: false,
        looped: false,
    };
    for (k, v) in pairs(whole, query)? {
        match k {
            "fps" => {
                spec.fps = v
                    .parse::<f64>()
                    .ok()
                    .filter(|f| f.is_finite() && *f > 0.0)
                    .ok_or_else(|| {
                        bad_value(
                            whole,
                            k,
                            v,
                            "must be a finite number > 0 (frames per second)",
                        )
                    })?;
                spec.fps_given = true;
            }
            "loop" => {
                spec.looped = match v {
                    "1" | "true" => true,
                    "0" | "false" => false,
                    _ => return Err(bad_value(whole, k, v, "expected 0, 1, true or false")),
                }
            }
            _ => return Err(unknown_key(whole, k, "fps, loop")),
        }
    }
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(s: &str) -> String {
        SourceUri::parse(s).unwrap_err().to_string()
    }

    #[test]
    fn fuzz_source_uri_control_characters_are_refused_on_one_line() {
        // Found by the `source_uri` fuzz target (fuzz/regressions/source_uri/): an unknown
        // scheme followed by a line break gave a two-line message. Expected (RFC 3986 §2: no
        // control characters in a URI): refused, the text escaped, one line.
        assert_eq!(
            err("sbspw@541.0.06.001:8:v4l2\0\n:/dev/v"),
            "`sbspw@541.0.06.001:8:v4l2\\0\\n:/dev/v`: control character U+0000 at byte 25 \
             (a URI has none)"
        );
        assert!(err("dir:frames\n?fps=2").contains("U+000A at byte 10"));
        assert!(err("http://127.0.0.1:8080/a\tb").contains("U+0009"));
        // Surrounding white space is still trimmed, as before.
        assert!(SourceUri::parse(" dir:frames\n").is_ok());
    }

    #[test]
    fn fuzz_source_uri_white_space_around_the_path_is_not_the_path() {
        // Found by the `source_uri` fuzz target (fuzz/regressions/source_uri/): `v4l2:/dhtQi  ?`
        // parsed with the device `/dhtQi  `, printed as `v4l2:/dhtQi  ` and parsed back as
        // `/dhtQi`. Expected: the path is trimmed like the whole URI, and printing round-trips.
        for text in ["v4l2:/dhtQi  ?", "v4l2: /dhtQi", "dir:frames ?fps=2"] {
            let u = SourceUri::parse(text).unwrap();
            assert_eq!(SourceUri::parse(&u.to_string()).unwrap(), u, "{text}");
        }
        let SourceUri::V4l2(v) = SourceUri::parse("v4l2:/dev/video0 ?fps=30").unwrap() else {
            panic!("not v4l2");
        };
        assert_eq!(v.device, std::path::Path::new("/dev/video0"));
        assert!(err("v4l2:  ?fps=30").contains("no device after `v4l2:`"));
    }

    #[test]
    fn fuzz_source_uri_white_space_in_an_http_url_is_refused() {
        // Found by the `source_uri` fuzz target (fuzz/regressions/source_uri/):
        // `http://hnt`bs?heigh'' #` kept the space in the request target, which would split the
        // request line (RFC 9112 §3.2: `GET TARGET HTTP/1.1`) and was trimmed off when printed.
        // Expected: refused, naming the byte.
        assert_eq!(
            err("http://cam/video feed.mjpg"),
            "`http://cam/video feed.mjpg`: white space at byte 16 of the URL (an HTTP URL has \
             none: write it as %20)"
        );
        assert!(err("http://hnt`bs?heigh'' #").contains("white space at byte 21"));
        assert!(SourceUri::parse("http://cam/video%20feed.mjpg#timeout_ms=100").is_ok());
    }

    #[test]
    fn http_uris_parse_into_their_parts() {
        // Expected values: RFC 3986 §3 (authority = userinfo@host:port, then path and query;
        // the fragment is not part of the request target).
        let u = SourceUri::parse("http://admin:pw@192.0.2.7:8081/video.cgi?res=vga#reconnect=3")
            .unwrap();
        let SourceUri::Http(h) = u else { panic!() };
        assert_eq!(h.host, "192.0.2.7");
        assert_eq!(h.port, 8081);
        assert_eq!(h.target, "/video.cgi?res=vga");
        assert_eq!(h.userinfo.as_deref(), Some("admin:pw"));
        assert_eq!(h.options.reconnect, 3);
        assert_eq!(h.url, "http://admin:pw@192.0.2.7:8081/video.cgi?res=vga");
        let SourceUri::Http(h) = SourceUri::parse("http://[::1]/").unwrap() else {
            panic!()
        };
        assert_eq!(
            (h.host.as_str(), h.port, h.target.as_str()),
            ("::1", 80, "/")
        );
        let SourceUri::Http(h) = SourceUri::parse("http://cam?action=stream").unwrap() else {
            panic!()
        };
        assert_eq!(h.target, "/?action=stream");
    }

    #[test]
    fn bad_uris_name_the_part_and_value() {
        // Expected values: the messages this module defines, one per rule.
        assert_eq!(
            err("http://cam:99999/x"),
            "`http://cam:99999/x`: port `99999` is not a number in 1..=65535"
        );
        assert_eq!(err("http:///x"), "`http:///x`: no host after `http://`");
        assert_eq!(
            err("http://cam/x#timeout=3"),
            "`http://cam/x#timeout=3`: unknown parameter `timeout` (allowed: timeout_ms, reconnect (in the #fragment))"
        );
        assert_eq!(
            err("v4l2:/dev/video0?format=h264"),
            "`v4l2:/dev/video0?format=h264`: parameter `format` = `h264`: expected mjpg or yuyv"
        );
        assert_eq!(
            err("v4l2:/dev/video0?width=640"),
            "`v4l2:/dev/video0?width=640`: `width` and `height` must be given together"
        );
        assert_eq!(
            err("v4l2:/dev/video0?fps=30&fps=15"),
            "`v4l2:/dev/video0?fps=30&fps=15`: parameter `fps` = `15`: given twice"
        );
        assert_eq!(
            err("dir:x?speed=2"),
            "`dir:x?speed=2`: unknown parameter `speed` (allowed: fps, loop)"
        );
        assert_eq!(
            err("dir:x?fps=nan").split(": ").nth(1),
            Some("parameter `fps` = `nan`")
        );
        assert_eq!(
            err("sbs:sbs:dir:x"),
            "`sbs:sbs:dir:x`: `sbs:` cannot be nested"
        );
        assert!(err("/dev/video0").contains("unknown source scheme `/dev/video0`"));
        assert!(err("https://cam/x").contains("https is not supported"));
    }

    #[test]
    fn display_round_trips() {
        // Expected values: parse(display(u)) == u for each scheme (the canonical form).
        for s in [
            "http://127.0.0.1:8080/left.mjpg",
            "v4l2:/dev/video2?width=640&height=480&fps=30&format=mjpg",
            "sbs:http://cam/stream",
            "dir:data/frames?fps=2.5&loop=1",
            "dir:frames",
        ] {
            let u = SourceUri::parse(s).unwrap();
            assert_eq!(u.to_string(), s);
            assert_eq!(SourceUri::parse(&u.to_string()).unwrap(), u);
        }
    }
}
