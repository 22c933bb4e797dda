#!/usr/bin/env bash
# Fuzz one target the way docs/fuzzing.md reports it: until 10^6 executions or
# SECONDS seconds (default 600), at the lowest priority, then minimise the corpus.
#
#   fuzz/run.sh TARGET [SECONDS] [extra libFuzzer flags...]
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`) and a C++ compiler. RUSTC_BOOTSTRAP=1 lets the
# stable toolchain accept the -Z flags cargo-fuzz passes (sanitizers, coverage): no nightly needed.
# The working corpus is fuzz/corpus-work/TARGET (seeded from fuzz/corpus/TARGET and
# fuzz/seeds/TARGET when present); crashes land in fuzz/artifacts/TARGET/; the minimised
# result replaces fuzz/corpus/TARGET (committed; replayed by `cargo test -p sightline-fuzz-targets`).
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: fuzz/run.sh TARGET [SECONDS] [libFuzzer flags...]}
secs=${2:-600}
shift $(( $# >= 2 ? 2 : 1 ))
export RUSTC_BOOTSTRAP=1
# FUZZ_SANITIZER: cargo-fuzz's --sanitizer (address, none, ...). Default none: the parsers are
# safe Rust (no `unsafe` on any parser path), where the checks that find bugs are the panics,
# overflow checks and debug assertions the build keeps; ASan would halve the exec/s and double
# the build time for memory errors safe code cannot make. FUZZ_SANITIZER=address restores it.
san=(--sanitizer "${FUZZ_SANITIZER:-none}")
work=fuzz/corpus-work/$target
mkdir -p "$work" "fuzz/corpus/$target" "fuzz/artifacts/$target"
cp -n fuzz/corpus/"$target"/* "$work"/ 2>/dev/null || true
[ -d "fuzz/seeds/$target" ] && cp -n fuzz/seeds/"$target"/* "$work"/ 2>/dev/null || true
log=fuzz/artifacts/$target.log
start=$(date +%s)
set +e
nice -n 19 cargo fuzz run "${san[@]}" --fuzz-dir fuzz "$target" "$work" -- \
    -runs=1000000 -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -max_len=16384 \
    -print_final_stats=1 -artifact_prefix="fuzz/artifacts/$target/" "$@" >"$log" 2>&1
rc=$?
set -e
grep -E "^#[0-9]+.*DONE|ERROR|panicked|SUMMARY|stat::" "$log" || true
echo "target $target: exit $rc, $(( $(date +%s) - start )) s wall"
# Minimise: the working corpus keeps every input that adds a feature (edges and hit counts);
# the committed one only those that add an edge (-use_counters=0), which is tens of files.
flags=(-max_len=16384 -rss_limit_mb=2048 -timeout=10)
nice -n 19 cargo fuzz cmin "${san[@]}" --fuzz-dir fuzz "$target" "$work" -- "${flags[@]}" \
    >"fuzz/artifacts/$target.cmin.log" 2>&1 || { echo "cmin of $target failed: see fuzz/artifacts/$target.cmin.log"; exit 1; }
rm -rf "fuzz/corpus/$target" && cp -r "$work" "fuzz/corpus/$target"
nice -n 19 cargo fuzz cmin "${san[@]}" --fuzz-dir fuzz "$target" "fuzz/corpus/$target" -- "${flags[@]}" -use_counters=0 \
    >>"fuzz/artifacts/$target.cmin.log" 2>&1 || { echo "cmin of $target failed: see fuzz/artifacts/$target.cmin.log"; exit 1; }
echo "target $target: corpus $(ls "fuzz/corpus/$target" | wc -l) files, $(cat "fuzz/corpus/$target"/* | wc -c) bytes"
exit "$rc"
