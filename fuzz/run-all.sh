#!/usr/bin/env bash
# Fuzz the targets one after the other with fuzz/run.sh, sharing a time box fairly:
#
#   fuzz/run-all.sh END_EPOCH_SECONDS TARGET...
#
# Each target gets min(600, (END - now) / targets left - OVERHEAD) seconds (OVERHEAD: the
# cmin and start-up time run.sh spends besides fuzzing), and stops earlier at 10^6
# executions. A summary line per target goes to fuzz/artifacts/run-all.log.
set -uo pipefail
cd "$(dirname "$0")/.."
end=${1:?usage: fuzz/run-all.sh END_EPOCH_SECONDS TARGET...}
shift
overhead=${OVERHEAD:-25}
summary=fuzz/artifacts/run-all.log
mkdir -p fuzz/artifacts
left=$#
for t in "$@"; do
    now=$(date +%s)
    secs=$(( (end - now) / left - overhead ))
    (( secs > 600 )) && secs=600
    (( secs < 30 )) && secs=30
    echo "$(date -u +%H:%M:%S) start $t ${secs}s load $(cut -d' ' -f1-3 /proc/loadavg)" >>"$summary"
    fuzz/run.sh "$t" "$secs" >>"$summary" 2>&1
    echo "$(date -u +%H:%M:%S) end $t exit $?" >>"$summary"
    left=$(( left - 1 ))
done
echo "$(date -u +%H:%M:%S) all done" >>"$summary"
