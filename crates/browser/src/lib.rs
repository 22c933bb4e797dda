//! # sightline-browser: drive Debian's headless Chromium from a test
//!
//! The smallest harness that lets a Rust test load a page in a real browser, run JavaScript in
//! it, click with real input events and take a screenshot: Chromium is started headless with a
//! fresh profile and `--remote-debugging-port=0`, and driven over the DevTools protocol (JSON
//! over a WebSocket; the WebSocket client is our own, std-only, in `ws.rs`). No browser is
//! downloaded: the binary is `$SIGHTLINE_CHROMIUM`, else `/usr/bin/chromium`, else `chromium`
//! or `chromium-browser` on `PATH`. When there is none, [`find_chromium`] says so and a test
//! should skip with that message (`.ci/run` installs Debian's `chromium`).
//!
//! Chromium is started with the flags a closed network needs (no first-run, no background
//! networking, no component updates, no sync, no QUIC): without them it floods refused
//! connections. Everything it writes goes to `chromium.log` in the work directory.
//!
//! ```no_run
//! use sightline_browser::{Chromium, find_chromium};
//! use std::time::Duration;
//! let Some(bin) = find_chromium() else { eprintln!("skipped: no chromium"); return; };
//! let dir = std::env::temp_dir().join("browser-doc");
//! let chrome = Chromium::launch(&bin, &dir, (1280, 900)).unwrap();
//! let mut page = chrome.page().unwrap();
//! page.navigate("data:text/html,<button id=b onclick='window.n=(window.n||0)+1'>b</button>").unwrap();
//! page.click_element("#b").unwrap();
//! let n = page.wait_until("window.n", Duration::from_secs(10), "the click").unwrap();
//! assert_eq!(n, 1);
//! std::fs::write(dir.join("shot.png"), page.screenshot_png().unwrap()).unwrap();
//! ```

mod error;
mod ws;

pub use error::BrowserError;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use ws::WebSocket;

/// The Chromium binary to use: `$SIGHTLINE_CHROMIUM`, `/usr/bin/chromium`, or `chromium` /
/// `chromium-browser` on `PATH`; `None` if there is none.
pub fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SIGHTLINE_CHROMIUM") {
        let p = PathBuf::from(p);
        return p.is_file().then_some(p);
    }
    let fixed = PathBuf::from("/usr/bin/chromium");
    if fixed.is_file() {
        return Some(fixed);
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| [d.join("chromium"), d.join("chromium-browser")])
        .find(|p| p.is_file())
}

/// A headless Chromium started by this process. Dropping it closes the browser
/// (`Browser.close`, then a kill of the process it started if it has not exited within 5 s)
/// and removes its profile directory.
pub struct Chromium {
    child: Child,
    binary: PathBuf,
    port: u16,
    browser_path: String,
    profile: PathBuf,
    log: PathBuf,
    viewport: (u32, u32),
}

impl std::fmt::Debug for Chromium {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Chromium")
            .field("pid", &self.child.id())
            .field("port", &self.port)
            .finish_non_exhaustive()
    }
}

/// How long startup and each DevTools call may take (generous: 2 shared cores).
const CALL_TIMEOUT: Duration = Duration::from_secs(60);

impl Chromium {
    /// Start `binary` headless with a fresh profile under `work_dir` (created), a
    /// `viewport` of (width, height) CSS pixels, and wait (≤ 60 s) for its DevTools endpoint.
    pub fn launch(
        binary: &Path,
        work_dir: &Path,
        viewport: (u32, u32),
    ) -> Result<Chromium, BrowserError> {
        let io = |what: &Path, source| BrowserError::Io {
            what: what.display().to_string(),
            source,
        };
        std::fs::create_dir_all(work_dir).map_err(|e| io(work_dir, e))?;
        let profile = work_dir.join(format!("profile-{}", std::process::id()));
        if profile.exists() {
            std::fs::remove_dir_all(&profile).map_err(|e| io(&profile, e))?;
        }
        std::fs::create_dir_all(&profile).map_err(|e| io(&profile, e))?;
        let log = work_dir.join("chromium.log");
        let log_file = std::fs::File::create(&log).map_err(|e| io(&log, e))?;
        let log_err = log_file.try_clone().map_err(|e| io(&log, e))?;
        let child = Command::new(binary)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-extensions",
                "--disable-dev-shm-usage",
                "--hide-scrollbars",
                "--mute-audio",
                "--remote-debugging-address=127.0.0.1",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--window-size={},{}", viewport.0, viewport.1))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(log_file)
            .stderr(log_err)
            .spawn()
            .map_err(|source| BrowserError::Spawn {
                binary: binary.to_path_buf(),
                source,
            })?;
        let mut chrome = Chromium {
            child,
            binary: binary.to_path_buf(),
            port: 0,
            browser_path: String::new(),
            profile,
            log,
            viewport,
        };
        let port_file = chrome.profile.join("DevToolsActivePort");
        let start = Instant::now();
        loop {
            if let Ok(text) = std::fs::read_to_string(&port_file) {
                let mut lines = text.lines();
                if let (Some(port), Some(path)) = (lines.next(), lines.next())
                    && let Ok(port) = port.trim().parse::<u16>()
                {
                    chrome.port = port;
                    chrome.browser_path = path.trim().to_string();
                    return Ok(chrome);
                }
            }
            if let Ok(Some(status)) = chrome.child.try_wait() {
                return Err(chrome.startup_error(format!("it exited with {status}")));
            }
            if start.elapsed() > CALL_TIMEOUT {
                return Err(chrome.startup_error(format!(
                    "no {} within {CALL_TIMEOUT:?}",
                    port_file.display()
                )));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn startup_error(&self, reason: String) -> BrowserError {
        BrowserError::Startup {
            binary: self.binary.clone(),
            reason,
            log: self.log.clone(),
        }
    }

    /// The process id of the browser this harness started.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The DevTools port (on 127.0.0.1).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The browser's log file.
    pub fn log(&self) -> &Path {
        &self.log
    }

    /// Attach to the browser's first page (the `about:blank` it was started with), with the
    /// viewport set and JavaScript exceptions recorded ([`Page::exceptions`]).
    pub fn page(&self) -> Result<Page, BrowserError> {
        let list = http_get(self.port, "/json/list")?;
        let targets: Value = serde_json::from_str(&list).map_err(|e| BrowserError::Protocol {
            what: format!("/json/list is not JSON: {e}"),
        })?;
        let ws_url = targets
            .as_array()
            .into_iter()
            .flatten()
            .find(|t| t["type"] == "page")
            .and_then(|t| t["webSocketDebuggerUrl"].as_str())
            .ok_or_else(|| BrowserError::Protocol {
                what: format!("no page target in /json/list: {list}"),
            })?
            .to_string();
        let rest = ws_url
            .strip_prefix("ws://")
            .ok_or_else(|| BrowserError::Protocol {
                what: format!("unexpected debugger URL {ws_url}"),
            })?;
        let (host_port, path) = rest.split_at(rest.find('/').unwrap_or(rest.len()));
        let ws = WebSocket::connect(host_port, path, CALL_TIMEOUT)?;
        let mut page = Page {
            ws,
            next_id: 1,
            exceptions: Vec::new(),
            console: Vec::new(),
            timeout: CALL_TIMEOUT,
        };
        page.call("Page.enable", json!({}))?;
        page.call("Runtime.enable", json!({}))?;
        page.call(
            "Emulation.setDeviceMetricsOverride",
            json!({ "width": self.viewport.0, "height": self.viewport.1,
                    "deviceScaleFactor": 1, "mobile": false }),
        )?;
        Ok(page)
    }

    fn close(&mut self) {
        if let Ok(mut ws) = WebSocket::connect(
            &format!("127.0.0.1:{}", self.port),
            &self.browser_path,
            Duration::from_secs(5),
        ) {
            let _ = ws.send_text(&json!({ "id": 1, "method": "Browser.close" }).to_string());
        }
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Chromium {
    fn drop(&mut self) {
        self.close();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// `GET path` from the DevTools HTTP endpoint.
fn http_get(port: u16, path: &str) -> Result<String, BrowserError> {
    let what = format!("http://127.0.0.1:{port}{path}");
    let io = |source| BrowserError::Io {
        what: what.clone(),
        source,
    };
    let mut s = TcpStream::connect(("127.0.0.1", port)).map_err(io)?;
    s.set_read_timeout(Some(CALL_TIMEOUT)).map_err(io)?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )
    .map_err(io)?;
    // Chromium keeps the connection open: read the head, then exactly Content-Length bytes.
    let mut raw = Vec::new();
    let mut chunk = [0u8; 8192];
    let protocol = |what: String| BrowserError::Protocol { what };
    let (head_len, body_len) = loop {
        if let Some(i) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&raw[..i]).to_string();
            if !head.starts_with("HTTP/1.1 200") {
                return Err(protocol(format!(
                    "{what}: {}",
                    head.lines().next().unwrap_or("")
                )));
            }
            let len = head
                .lines()
                .filter_map(|l| l.split_once(':'))
                .find(|(n, _)| n.trim().eq_ignore_ascii_case("content-length"))
                .and_then(|(_, v)| v.trim().parse::<usize>().ok())
                .ok_or_else(|| protocol(format!("{what}: no Content-Length")))?;
            break (i + 4, len);
        }
        let n = s.read(&mut chunk).map_err(io)?;
        if n == 0 {
            return Err(protocol(format!("{what}: closed before the response head")));
        }
        raw.extend_from_slice(&chunk[..n]);
    };
    while raw.len() < head_len + body_len {
        let n = s.read(&mut chunk).map_err(io)?;
        if n == 0 {
            return Err(protocol(format!("{what}: closed inside the body")));
        }
        raw.extend_from_slice(&chunk[..n]);
    }
    let body = String::from_utf8_lossy(&raw[head_len..head_len + body_len]);
    Ok(body.to_string())
}

/// One browser tab, driven over its DevTools WebSocket.
pub struct Page {
    ws: WebSocket,
    next_id: u64,
    exceptions: Vec<String>,
    console: Vec<String>,
    timeout: Duration,
}

impl std::fmt::Debug for Page {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Page")
            .field("exceptions", &self.exceptions)
            .finish_non_exhaustive()
    }
}

fn shorten(s: &str) -> String {
    let one: String = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if one.chars().count() > 120 {
        format!("{}...", one.chars().take(117).collect::<String>())
    } else {
        one
    }
}

impl Page {
    /// Call a DevTools method and return its `result` (events arriving meanwhile are recorded:
    /// exceptions and console messages).
    pub fn call(&mut self, method: &str, params: Value) -> Result<Value, BrowserError> {
        let id = self.next_id;
        self.next_id += 1;
        self.ws
            .send_text(&json!({ "id": id, "method": method, "params": params }).to_string())?;
        let deadline = Instant::now() + self.timeout;
        loop {
            let Some(text) = self.ws.recv_text(deadline)? else {
                return Err(BrowserError::Timeout {
                    what: format!("the reply to `{method}`"),
                    after: self.timeout,
                    last: String::new(),
                });
            };
            let msg: Value = serde_json::from_str(&text).map_err(|e| BrowserError::Protocol {
                what: format!("a message is not JSON: {e}"),
            })?;
            if msg["id"].as_u64() == Some(id) {
                if let Some(err) = msg.get("error") {
                    return Err(BrowserError::Cdp {
                        method: method.into(),
                        message: err["message"].as_str().unwrap_or("?").to_string(),
                    });
                }
                return Ok(msg["result"].clone());
            }
            self.record_event(&msg);
        }
    }

    fn record_event(&mut self, msg: &Value) {
        match msg["method"].as_str() {
            Some("Runtime.exceptionThrown") => {
                let d = &msg["params"]["exceptionDetails"];
                let text = d["exception"]["description"]
                    .as_str()
                    .or(d["text"].as_str())
                    .unwrap_or("exception");
                self.exceptions.push(shorten(text));
            }
            Some("Runtime.consoleAPICalled") => {
                let p = &msg["params"];
                let args: Vec<String> = p["args"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|a| {
                        a["value"]
                            .as_str()
                            .map_or_else(|| a["value"].to_string(), str::to_owned)
                    })
                    .collect();
                self.console.push(format!(
                    "{}: {}",
                    p["type"].as_str().unwrap_or("log"),
                    shorten(&args.join(" "))
                ));
            }
            _ => {}
        }
    }

    /// Uncaught JavaScript exceptions seen so far.
    pub fn exceptions(&self) -> &[String] {
        &self.exceptions
    }

    /// `console.*` messages seen so far (`type: text`).
    pub fn console_messages(&self) -> &[String] {
        &self.console
    }

    /// Load `url` and wait until the document has been parsed (`readyState` is not `loading`;
    /// a page with never-ending image streams never reaches `complete`).
    pub fn navigate(&mut self, url: &str) -> Result<(), BrowserError> {
        let r = self.call("Page.navigate", json!({ "url": url }))?;
        if let Some(e) = r["errorText"].as_str() {
            return Err(BrowserError::Cdp {
                method: "Page.navigate".into(),
                message: format!("{url}: {e}"),
            });
        }
        self.wait_until(
            "document.readyState !== 'loading' && location.href !== 'about:blank'",
            self.timeout,
            &format!("{url} to load"),
        )?;
        Ok(())
    }

    /// Evaluate a JavaScript expression (promises are awaited) and return its value as JSON.
    pub fn eval(&mut self, expr: &str) -> Result<Value, BrowserError> {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expr, "returnByValue": true, "awaitPromise": true }),
        )?;
        if let Some(d) = r.get("exceptionDetails") {
            let message = d["exception"]["description"]
                .as_str()
                .or(d["text"].as_str())
                .unwrap_or("exception");
            return Err(BrowserError::Js {
                expr: shorten(expr),
                message: shorten(message),
            });
        }
        Ok(r["result"]["value"].clone())
    }

    /// Evaluate `expr` every 100 ms until it is truthy (not `false`, `null`, `0`, `""` or
    /// undefined) and return that value; [`BrowserError::Timeout`] after `timeout`.
    pub fn wait_until(
        &mut self,
        expr: &str,
        timeout: Duration,
        what: &str,
    ) -> Result<Value, BrowserError> {
        let start = Instant::now();
        loop {
            let last = match self.eval(expr) {
                Ok(v) => {
                    let truthy = match &v {
                        Value::Null => false,
                        Value::Bool(b) => *b,
                        Value::Number(n) => n.as_f64().is_some_and(|x| x != 0.0),
                        Value::String(s) => !s.is_empty(),
                        _ => true,
                    };
                    if truthy {
                        return Ok(v);
                    }
                    v
                }
                // The document may be between navigations: retry.
                Err(BrowserError::Js { message, .. }) => Value::String(message),
                Err(e) => return Err(e),
            };
            if start.elapsed() > timeout {
                return Err(BrowserError::Timeout {
                    what: what.into(),
                    after: timeout,
                    last: shorten(&last.to_string()),
                });
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// A left click at viewport coordinates (CSS px) through the browser's input pipeline
    /// (mouse moved, pressed, released: the page sees a real `click` event).
    pub fn click_at(&mut self, x: f64, y: f64) -> Result<(), BrowserError> {
        self.call(
            "Input.dispatchMouseEvent",
            json!({ "type": "mouseMoved", "x": x, "y": y }),
        )?;
        for kind in ["mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 }),
            )?;
        }
        Ok(())
    }

    /// The viewport rectangle `[left, top, width, height]` (CSS px) of the first element
    /// matching `selector`, scrolled into view first.
    pub fn element_rect(&mut self, selector: &str) -> Result<[f64; 4], BrowserError> {
        let sel = serde_json::to_string(selector).unwrap_or_default();
        let v = self.eval(&format!(
            "(() => {{ const e = document.querySelector({sel}); if (!e) return null; \
             e.scrollIntoView({{block: 'nearest'}}); const r = e.getBoundingClientRect(); \
             return [r.left, r.top, r.width, r.height]; }})()"
        ))?;
        let a: Option<Vec<f64>> = v
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect());
        match a.as_deref() {
            Some(&[l, t, w, h]) => Ok([l, t, w, h]),
            _ => Err(BrowserError::Js {
                expr: selector.into(),
                message: "no such element".into(),
            }),
        }
    }

    /// Click the centre of the first element matching `selector`.
    pub fn click_element(&mut self, selector: &str) -> Result<(), BrowserError> {
        let [l, t, w, h] = self.element_rect(selector)?;
        self.click_at(l + w / 2.0, t + h / 2.0)
    }

    /// A PNG screenshot of the viewport.
    pub fn screenshot_png(&mut self) -> Result<Vec<u8>, BrowserError> {
        let r = self.call("Page.captureScreenshot", json!({ "format": "png" }))?;
        let data = r["data"].as_str().ok_or_else(|| BrowserError::Protocol {
            what: "Page.captureScreenshot returned no data".into(),
        })?;
        base64_decode(data).ok_or_else(|| BrowserError::Protocol {
            what: "Page.captureScreenshot returned invalid base64".into(),
        })
    }
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding (RFC 4648 §4).
///
/// ```
/// assert_eq!(sightline_browser::base64_encode(b"foobar"), "Zm9vYmFy");
/// assert_eq!(sightline_browser::base64_encode(b"fo"), "Zm8=");
/// ```
pub fn base64_encode(data: &[u8]) -> String {
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                out.push(B64[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Decode standard base64 (padding optional); `None` on any other character.
///
/// ```
/// assert_eq!(sightline_browser::base64_decode("Zm9vYmE=").unwrap(), b"fooba");
/// assert_eq!(sightline_browser::base64_decode("Zm9vYg").unwrap(), b"foob");
/// assert!(sightline_browser::base64_decode("Zm9v!").is_none());
/// ```
pub fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let mut table = [u8::MAX; 256];
    for (i, &c) in B64.iter().enumerate() {
        table[c as usize] = i as u8;
    }
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for b in text.bytes().filter(|b| !b.is_ascii_whitespace()) {
        if b == b'=' {
            break;
        }
        let v = table[b as usize];
        if v == u8::MAX {
            return None;
        }
        let v = v as u32;
        acc = acc << 6 | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}
