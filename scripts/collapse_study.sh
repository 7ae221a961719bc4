#!/usr/bin/env bash
# Collapse handling study: every maps/study_collapse_*.toml sweep (run.tc × run.v0 × run.tc_walls
# at one dense point each), then one table results/study/collapse_study.csv with c, its standard
# error and events per grain per period for every point and setting.
set -euo pipefail
cd "$(dirname "$0")/.."
# SHALLOWBOX: the binary to run (default: build this checkout)
bin=${SHALLOWBOX:-}
if [ -z "$bin" ]; then
    cargo build --release --quiet
    bin=./target/release/shallowbox
fi
for spec in maps/study_collapse_*.toml; do
    "$bin" sweep "$spec" --quiet 2>&1 | tail -1
done
python3 scripts/collapse_table.py results/study
