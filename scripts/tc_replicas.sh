#!/usr/bin/env bash
# Seed replicas of the collapse study: t_c against 8 replicas at two dense points
# (maps/study_tc_replicas_*.toml), then one table results/study/tc_replicas.csv: per point and
# t_c, the mean c over the replicas with its standard error, the mean paired difference from
# t_c = 1e-5 T (the default) with its standard error, events per grain per period, and how many
# replicas ended in the compact crystal.
set -euo pipefail
cd "$(dirname "$0")/.."
# SHALLOWBOX: the binary to run (default: build this checkout)
bin=${SHALLOWBOX:-}
if [ -z "$bin" ]; then
    cargo build --release --quiet
    bin=./target/release/shallowbox
fi
for spec in maps/study_tc_replicas_*.toml; do
    "$bin" sweep "$spec" --quiet 2>&1 | tail -1
done
python3 scripts/tc_replica_table.py results/study/replicas
