#!/usr/bin/env bash
# Re-runs urdfdom's own parser (`check_urdf`, Debian package liburdfdom-tools) on the documents of
# crates/kinematics/tests/urdf_reader.rs and on data/urdf/*.urdf, and compares its verdicts with
# the ones the test expects. Not needed by `cargo test`; a cross-check against the peer.
#   apt-get install liburdfdom-tools && bash crates/kinematics/scripts/urdfdom_verdicts.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
command -v check_urdf >/dev/null || { echo "check_urdf not found (apt-get install liburdfdom-tools)"; exit 2; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
URDF_CASES_DIR="$dir" cargo test -q -p sightline-kinematics --test urdf_reader -- --ignored write_cases_for_check_urdf >/dev/null
bad=0
while read -r n expected what; do
    # A crash while printing the tree (a cycle) still means the parser accepted the document.
    if timeout 10 check_urdf "$dir/$n.urdf" >"$dir/$n.out" 2>&1 || grep -q "Successfully Parsed" "$dir/$n.out"; then got=accept; else got=refuse; fi
    if [ "$got" != "$expected" ]; then echo "DIFFERENT $n ($what): urdfdom says $got, the test expects $expected"; bad=1; fi
done <"$dir/verdicts.txt"
for f in data/urdf/*.urdf; do
    if check_urdf "$f" >/dev/null 2>&1; then echo "urdfdom accepts $f"; else echo "urdfdom refuses $f"; fi
done
echo "$(wc -l <"$dir/verdicts.txt") cases compared with $(dpkg-query -W -f='${Package} ${Version}' liburdfdom-tools 2>/dev/null || echo check_urdf)"
exit $bad
