//! One module per command family; each owns its clap `Args` and its `run` functions.
pub mod calibrate;
pub mod calibrate_live;
pub mod control;
pub mod kinematics;
pub mod live;
pub mod locate;
pub mod ptu;
pub mod ptu_emu;
pub mod track;
pub mod twin;
pub mod vision;

/// Collapses a multi-line message (e.g. a TOML parser's snippet) into one line.
pub(crate) fn one_line(s: &str) -> String {
    let is_snippet = |l: &str| {
        // TOML's source excerpt: "7 | [[controller]]", "  |", "  ^^^".
        let rest = l
            .trim_start_matches(|c: char| c.is_ascii_digit())
            .trim_start();
        rest.starts_with('|') || l.chars().all(|c| c == '^' || c == ' ')
    };
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !is_snippet(l))
        .collect::<Vec<_>>()
        .join(": ")
}
