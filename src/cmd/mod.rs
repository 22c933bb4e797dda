//! One module per command family; each owns its clap `Args` and its `run` functions.

/// `println!` that treats a closed stdout (`sightline … | head`) as the end of the output
/// instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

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

/// Plans the files `names` inside the directory `out` as one all-or-nothing output set, before
/// the run: every path is checked now (a directory in the way, a name too long, a label used
/// twice, an unwritable directory), so a run never works for nothing (see `sightline-io`).
pub(crate) fn plan_outputs(
    out: &std::path::Path,
    names: &[String],
) -> anyhow::Result<sightline_io::OutputSet> {
    let mut set = sightline_io::OutputSet::new();
    for n in names {
        set.plan_in(out, n)
            .map_err(|e| anyhow::anyhow!("--out {}: {e}", out.display()))?;
    }
    Ok(set)
}

/// Commits an output set; the error names the file that failed and says that the old files
/// are kept (`what` says which outputs, e.g. "writing outputs to out/").
pub(crate) fn commit_outputs(
    set: sightline_io::OutputSet,
    what: impl std::fmt::Display,
) -> anyhow::Result<Vec<std::path::PathBuf>> {
    set.commit()
        .map_err(|e| anyhow::anyhow!("{what}: {e} (the old files are kept)"))
}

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

/// The command line's way to allow a non-loopback address, for a library message that refused
/// one (the libraries do not name flags).
pub(crate) fn remote_hint(message: &str) -> &'static str {
    if message.contains("not a loopback address") {
        "; on the command line: --allow-remote"
    } else {
        ""
    }
}
