//! Errors: [`ConsoleError`] for starting the console, [`ApiError`] for a refused HTTP request.

use std::net::SocketAddr;

/// Why the console could not start. Messages are one line and name the field or address.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConsoleError {
    /// A configuration value is outside its domain.
    #[error("console: `{field}` = {value}: {reason}")]
    Config {
        /// The field of [`crate::ConsoleConfig`] (or of one of its parts).
        field: &'static str,
        /// The value given, as text.
        value: String,
        /// What is required.
        reason: String,
    },
    /// The listening socket could not be bound.
    #[error("console: cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// An image could not be encoded as JPEG.
    #[error("console: cannot encode a {width}x{height} image as JPEG: {reason}")]
    Jpeg {
        /// Image width (px).
        width: u32,
        /// Image height (px).
        height: u32,
        /// The encoder's reason.
        reason: String,
    },
    /// A server thread could not be started.
    #[error("console: cannot start the {what} thread: {source}")]
    Thread {
        /// Which thread.
        what: &'static str,
        /// The operating system's reason.
        source: std::io::Error,
    },
}

/// A request the console refused. [`ApiError::status`] is the HTTP status it is answered with,
/// the message (one line, naming the endpoint, the field and the value) is the body's
/// `{"error": "..."}`. Nothing is applied when a request is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ApiError {
    /// The request line or headers are malformed.
    #[error("bad request: {reason}")]
    BadRequest {
        /// What was wrong.
        reason: String,
    },
    /// The headers or the body exceed the console's limits.
    #[error("{what} of {got} bytes exceeds the limit of {limit} bytes")]
    TooLarge {
        /// `"request head"` or `"body"`.
        what: &'static str,
        /// Bytes received or announced.
        got: usize,
        /// The limit.
        limit: usize,
    },
    /// No such path.
    #[error("no such path `{path}`; served: {served}")]
    NotFound {
        /// The path asked for.
        path: String,
        /// The paths served, comma-separated.
        served: &'static str,
    },
    /// The path exists but not with this method.
    #[error("{method} {path} is not served; use {allowed}")]
    MethodNotAllowed {
        /// The method used.
        method: String,
        /// The path.
        path: String,
        /// The method to use.
        allowed: &'static str,
    },
    /// A cross-origin request (its `Origin` is not the page's own): refused so that another web
    /// page open in the same browser cannot steer the head.
    #[error("{path}: cross-origin request from `{origin}` refused (host `{host}`)")]
    CrossOrigin {
        /// The path.
        path: String,
        /// The `Origin` header.
        origin: String,
        /// The `Host` header.
        host: String,
    },
    /// A request to a loopback console whose `Host` is not a loopback name: refused so that a
    /// web page cannot reach the console through DNS rebinding.
    #[error("Host `{host}` refused: this console listens on loopback only; use http://{listen}/")]
    ForeignHost {
        /// The `Host` header (empty if none).
        host: String,
        /// The address listened on.
        listen: String,
    },
    /// A POST that carries settings was not sent as JSON.
    #[error(
        "{endpoint}: the body must be sent with `Content-Type: application/json` (got `{got}`)"
    )]
    NotJson {
        /// The endpoint.
        endpoint: &'static str,
        /// The content type given (empty if none).
        got: String,
    },
    /// The body is not valid JSON, not an object, or has an unknown key.
    #[error("{endpoint}: {reason}")]
    BadBody {
        /// The endpoint.
        endpoint: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// A field has the wrong type or an inadmissible value.
    #[error("{endpoint}: `{field}` = {value}: {reason}")]
    BadField {
        /// The endpoint.
        endpoint: &'static str,
        /// The JSON key.
        field: &'static str,
        /// The value given (JSON text).
        value: String,
        /// What is required.
        reason: String,
    },
    /// A required field is missing.
    #[error("{endpoint}: missing `{field}` ({expected})")]
    MissingField {
        /// The endpoint.
        endpoint: &'static str,
        /// The JSON key.
        field: &'static str,
        /// What it should hold.
        expected: &'static str,
    },
    /// No frame of that camera has been published within the wait (nothing to pick from).
    #[error(
        "/api/range: no {side} camera frame within {waited_ms} ms (is the loop publishing images?)"
    )]
    NoFrame {
        /// `left` or `right`.
        side: &'static str,
        /// How long the request waited.
        waited_ms: u64,
    },
    /// The loop has not drained earlier commands: it is not polling (stalled or finished).
    #[error("{endpoint}: the loop has {pending} commands it has not taken yet; nothing was queued")]
    QueueFull {
        /// The endpoint.
        endpoint: &'static str,
        /// Commands waiting.
        pending: usize,
    },
    /// The loop has ended (its [`crate::Publisher`] was dropped).
    #[error("{endpoint}: the loop is no longer running; nothing was queued")]
    LoopGone {
        /// The endpoint.
        endpoint: &'static str,
    },
}

impl ApiError {
    /// The HTTP status code and reason phrase this error is answered with.
    ///
    /// ```
    /// use sightline_console::ApiError;
    /// let e = ApiError::MissingField { endpoint: "/api/gain", field: "gain", expected: "a number" };
    /// assert_eq!(e.status(), (400, "Bad Request"));
    /// assert_eq!(e.to_string(), "/api/gain: missing `gain` (a number)");
    /// ```
    pub fn status(&self) -> (u16, &'static str) {
        match self {
            ApiError::BadRequest { .. }
            | ApiError::BadBody { .. }
            | ApiError::BadField { .. }
            | ApiError::MissingField { .. } => (400, "Bad Request"),
            ApiError::CrossOrigin { .. } | ApiError::ForeignHost { .. } => (403, "Forbidden"),
            ApiError::NotFound { .. } => (404, "Not Found"),
            ApiError::MethodNotAllowed { .. } => (405, "Method Not Allowed"),
            ApiError::TooLarge { .. } => (413, "Content Too Large"),
            ApiError::NotJson { .. } => (415, "Unsupported Media Type"),
            ApiError::NoFrame { .. } | ApiError::QueueFull { .. } | ApiError::LoopGone { .. } => {
                (503, "Service Unavailable")
            }
        }
    }

    /// The JSON body `{"error": "..."}` (one line).
    pub fn json(&self) -> String {
        serde_json::json!({ "error": self.to_string() }).to_string()
    }
}

/// Why a request could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// The peer closed or timed out before a full request head: nothing to answer.
    Closed,
    /// A malformed or oversized request: answer with this error.
    Api(ApiError),
}
