//! Replays the committed fuzz corpora and the recorded findings through the target functions on
//! stable Rust (what `cargo fuzz run` would do with them, without a fuzzer).
//!
//! Expected values: every input must pass its target's properties (see the crate docs); the
//! inputs are the files under `fuzz/corpus/<target>/` (minimised with `cargo fuzz cmin`) and
//! `fuzz/regressions/<target>/` (one file per finding, named after it).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use sightline_fuzz_targets::{KNOWN_FAILING, TARGETS, target};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

/// The files of `fuzz/<kind>/<target>/`, sorted (none when the folder is missing).
fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let dir = fuzz_dir().join(kind).join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

fn known_failing(target: &str, path: &Path) -> bool {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    KNOWN_FAILING
        .iter()
        .any(|k| k.target == target && k.file == name)
}

/// Runs `files` through `run`; returns `file: panic message` for each that fails.
fn replay(run: fn(&[u8]), files: &[PathBuf]) -> Vec<String> {
    let mut failures = Vec::new();
    for f in files {
        let data = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| run(&data))) {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            let first = msg.lines().next().unwrap_or("").to_string();
            failures.push(format!("{}: {first}", f.display()));
        }
    }
    failures
}

#[test]
fn every_corpus_file_and_recorded_finding_passes() {
    let mut failures = Vec::new();
    let mut count = 0;
    for t in TARGETS {
        let mut files = inputs("corpus", t.name);
        files.extend(inputs("regressions", t.name));
        files.retain(|f| !known_failing(t.name, f));
        count += files.len();
        failures.extend(replay(t.run, &files));
    }
    assert!(count > 0, "no corpus found under {}", fuzz_dir().display());
    assert!(
        failures.is_empty(),
        "{} inputs fail:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn every_target_has_a_binary_and_a_corpus() {
    // Expected: the table of the crate, the cargo-fuzz manifest and the corpus folders agree.
    let manifest = std::fs::read_to_string(fuzz_dir().join("Cargo.toml")).unwrap();
    for t in TARGETS {
        let bin = fuzz_dir()
            .join("fuzz_targets")
            .join(format!("{}.rs", t.name));
        let src =
            std::fs::read_to_string(&bin).unwrap_or_else(|e| panic!("{}: {e}", bin.display()));
        assert!(
            src.contains(&format!("sightline_fuzz_targets::{}(", t.name)),
            "{} does not call its target function",
            bin.display()
        );
        assert!(
            manifest.contains(&format!("name = \"{}\"", t.name)),
            "fuzz/Cargo.toml has no [[bin]] {}",
            t.name
        );
        assert!(
            !inputs("corpus", t.name).is_empty(),
            "fuzz/corpus/{} is empty",
            t.name
        );
    }
}

#[test]
fn known_failing_entries_name_existing_reproducers() {
    for k in KNOWN_FAILING {
        assert!(target(k.target).is_some(), "unknown target {}", k.target);
        let f = fuzz_dir().join("regressions").join(k.target).join(k.file);
        assert!(
            f.is_file(),
            "{}: missing reproducer for {}",
            f.display(),
            k.finding
        );
    }
}

/// The findings not fixed yet: fails while they are, passes once their crate is fixed (then
/// delete the entry from `KNOWN_FAILING`).
#[test]
#[ignore = "known failing findings in crates being changed by others: see KNOWN_FAILING"]
fn known_failing_reproducers() {
    let mut failures = Vec::new();
    for k in KNOWN_FAILING {
        let t = target(k.target).expect("known target");
        let f = fuzz_dir().join("regressions").join(k.target).join(k.file);
        failures.extend(
            replay(t.run, &[f])
                .into_iter()
                .map(|m| format!("{m} ({})", k.finding)),
        );
    }
    assert!(
        failures.is_empty(),
        "still failing:\n{}",
        failures.join("\n")
    );
}
