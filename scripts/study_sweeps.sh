#!/usr/bin/env bash
# Run every sweep spec matching a glob, then a table script on their outputs (any further
# arguments are passed on to it):
#   scripts/study_sweeps.sh 'maps/study_collapse_*.toml' scripts/collapse_table.py results/study
# SHALLOWBOX: the binary to run (default: build this checkout).
set -euo pipefail
cd "$(dirname "$0")/.."
glob=$1 table=$2 dir=$3
shift 3
bin=${SHALLOWBOX:-}
if [ -z "$bin" ]; then
    cargo build --release --quiet
    bin=./target/release/shallowbox
fi
for spec in $glob; do
    "$bin" sweep "$spec" --quiet 2>&1 | tail -1
done
python3 "$table" "$dir" "$@"
