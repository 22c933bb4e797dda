#!/usr/bin/env bash
# Instructions per iteration of one divan bench under callgrind (stable on a loaded machine,
# unlike wall time): the bench binary is run at two --sample-size values with one sample each,
# and the difference of the instruction totals is divided by the extra iterations, so the
# set-up and divan's own work cancel.
#
#   scripts/callgrind_bench.sh BENCH_BINARY BENCH_NAME [SMALL LARGE]   (default 100 2100)
set -euo pipefail
bin=${1:?usage: scripts/callgrind_bench.sh BENCH_BINARY BENCH_NAME [SMALL LARGE]}
name=${2:?usage: scripts/callgrind_bench.sh BENCH_BINARY BENCH_NAME [SMALL LARGE]}
small=${3:-100}
large=${4:-2100}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
total() {
    valgrind --tool=callgrind --callgrind-out-file="$tmp/out.$1" "$bin" --bench "$name" \
        --sample-count 1 --sample-size "$1" >/dev/null 2>"$tmp/log.$1"
    sed -n 's/^summary: *//p' "$tmp/out.$1"
}
a=$(total "$small")
b=$(total "$large")
awk -v a="$a" -v b="$b" -v n=$((large - small)) -v name="$name" \
    'BEGIN { printf "%s: %.1f instructions per iteration (%d extra iterations)\n", name, (b - a) / n, n }'
