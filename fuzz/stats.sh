#!/usr/bin/env bash
# One line per target from the logs fuzz/run.sh wrote (fuzz/artifacts/TARGET.log), for the
# table of docs/fuzzing.md: executions, seconds, exec/s, last cov/ft, committed corpus, crash.
#
#   fuzz/stats.sh [TARGET...]        (default: every target with a log)
cd "$(dirname "$0")/.."
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=($(ls fuzz/artifacts/*.log 2>/dev/null | sed -n 's|.*/\([a-z_0-9]*\)\.log$|\1|p' | grep -v -e '^run-all$' -e '^build' -e '^testbuild$'))
printf '%-20s %10s %6s %7s %6s %7s %6s %9s %s\n' target execs secs exec/s cov ft files bytes crash
for t in "${targets[@]}"; do
    log=fuzz/artifacts/$t.log
    [ -f "$log" ] || continue
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    eps=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    secs=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
    [ -z "$secs" ] && [ -n "$eps" ] && [ "$eps" -gt 0 ] && secs="~$(( execs / eps ))"
    last=$(grep -E '^#[0-9]+' "$log" | grep -E 'cov: ' | tail -1)
    cov=$(sed -n 's/.*cov: \([0-9]*\).*/\1/p' <<<"$last")
    ft=$(sed -n 's/.*ft: \([0-9]*\).*/\1/p' <<<"$last")
    files=$(ls "fuzz/corpus/$t" 2>/dev/null | wc -l)
    bytes=$(cat "fuzz/corpus/$t"/* 2>/dev/null | wc -c)
    crash=$(ls "fuzz/artifacts/$t" 2>/dev/null | grep -E '^(crash|timeout|oom|leak)-' | tr '\n' ' ')
    printf '%-20s %10s %6s %7s %6s %7s %6s %9s %s\n' "$t" "${execs:-?}" "${secs:-?}" "${eps:-?}" "${cov:-?}" "${ft:-?}" "$files" "$bytes" "${crash:--}"
done
