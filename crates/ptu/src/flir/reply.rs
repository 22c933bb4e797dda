//! Parsing one line from a FLIR unit: limit markers, echoed command text, verbose text,
//! success (`*`) and failure (`!`) replies.

/// A line from the unit, taken apart.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Line<'a> {
    /// Unprompted limit markers found in the line (`'P'`, `'T'`), in order.
    pub markers: Vec<char>,
    /// Text before the reply: the echoed command when echo is on.
    pub echo: String,
    /// The reply, if the line holds one.
    pub reply: Option<Reply<'a>>,
}

/// What a unit answered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reply<'a> {
    /// `*` or `* <text>`: success, with the text after the star (trimmed; empty for a bare `*`).
    Ok(std::borrow::Cow<'a, str>),
    /// `! <message>`: refused, with the unit's message (trimmed).
    Err(std::borrow::Cow<'a, str>),
}

impl Line<'_> {
    /// A reset completion (`!T!T!P!P*`, `!P!P*`, `!T!T*`): an axis' markers come twice. A limit
    /// hit sends one marker per axis, so this never mistakes a limit marker plus reply for it.
    pub fn is_reset_completion(&self) -> bool {
        let p = self.markers.iter().filter(|&&m| m == 'P').count();
        let t = self.markers.iter().filter(|&&m| m == 'T').count();
        (p >= 2 || t >= 2) && matches!(&self.reply, Some(Reply::Ok(s)) if s.is_empty())
    }
}

/// Take apart one line (without its line end). Markers are `!P`/`!T` anywhere (an error
/// message always has a space after its `!`); the reply starts at the first remaining `*` or
/// `!`; text before it is the echo.
///
/// ```
/// use sightline_ptu::flir::reply::{parse_line, Reply};
/// let l = parse_line("pp4000 ! Maximum allowable Pan position is 3091");
/// assert_eq!(l.echo, "pp4000");
/// assert_eq!(l.reply, Some(Reply::Err("Maximum allowable Pan position is 3091".into())));
/// let l = parse_line("!P* 24");
/// assert_eq!((l.markers, l.reply), (vec!['P'], Some(Reply::Ok("24".into()))));
/// assert!(parse_line("!T!T!P!P*").is_reset_completion());
/// assert_eq!(parse_line("Initializing...").reply, None);
/// ```
pub fn parse_line(line: &str) -> Line<'_> {
    let line = line.trim_matches(|c: char| c == '\r' || c == '\n');
    let mut markers = Vec::new();
    let mut cleaned = String::with_capacity(line.len());
    let bytes = line.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'!' && i + 1 < bytes.len() && matches!(bytes[i + 1], b'P' | b'T') {
            markers.push(bytes[i + 1] as char);
            i += 2;
            continue;
        }
        let ch = line[i..].chars().next().unwrap_or('\u{FFFD}');
        cleaned.push(ch);
        i += ch.len_utf8().max(1);
    }
    let (echo, reply) = match cleaned.find(['*', '!']) {
        Some(at) => {
            let (echo, rest) = cleaned.split_at(at);
            let body = rest[1..].trim().to_owned();
            let reply = if rest.starts_with('*') {
                Reply::Ok(body.into())
            } else {
                Reply::Err(body.into())
            };
            (echo.trim().to_owned(), Some(reply))
        }
        None => (cleaned.trim().to_owned(), None),
    };
    Line {
        markers,
        echo,
        reply,
    }
}

/// The first whitespace-separated token that is a number, in terse (`185.1428`) or verbose
/// (`Current Pan speed is 450 positions/sec`) text; commas split terse lists (`13.2,99,97`).
///
/// ```
/// use sightline_ptu::flir::reply::first_number;
/// assert_eq!(first_number("185.1428 seconds arc per Pan position"), Some(185.1428));
/// assert_eq!(first_number("Current pan position is -12"), Some(-12.0));
/// assert_eq!(first_number("Pan acceleration is 2000 positions/sec^2"), Some(2000.0));
/// assert_eq!(first_number("13.2,99,97,104"), Some(13.2));
/// assert_eq!(first_number("Echoing OFF"), None);
/// ```
pub fn first_number(text: &str) -> Option<f64> {
    text.split(|c: char| c.is_whitespace() || c == ',')
        .filter_map(|t| t.parse::<f64>().ok())
        .find(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_of_real_units_parse() {
        // Reply strings from the protocol notes §1.4 (DY: a D46 with echo on; PA: a D48E over
        // TCP, leading LF; PY: E-series verbose).
        let l = parse_line("\n* 23.142857\r");
        assert_eq!(l.reply, Some(Reply::Ok("23.142857".into())));
        assert_eq!(l.echo, "");
        let l = parse_line("\n! Illegal Command Entered");
        assert_eq!(l.reply, Some(Reply::Err("Illegal Command Entered".into())));
        let l = parse_line("PS700 ! Pan speed cannot exceed 600 pos/sec");
        assert_eq!(l.echo, "PS700");
        let l = parse_line("PP * Current pan position is 0");
        assert_eq!(
            first_number(match &l.reply {
                Some(Reply::Ok(s)) => s,
                _ => "",
            }),
            Some(0.0)
        );
        let l = parse_line("\n!T!T*");
        assert!(l.is_reset_completion());
        // A limit marker before a bare `*` is one marker: not a reset.
        assert!(!parse_line("!P*").is_reset_completion());
        // Spontaneous verbose text (ROS flir_ptu #22) holds no reply.
        assert_eq!(
            parse_line("independent (default) speed control mode").reply,
            None
        );
    }
}
