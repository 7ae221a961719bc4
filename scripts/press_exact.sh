#!/usr/bin/env bash
# The pressed-contact valve against its exact limit press_speed = 0 (maps/study_press_exact_*.toml):
# per speed, the mean c over the replicas with its standard error, the mean paired difference
# from press_speed = 0 with its standard error, and events per grain per period; table
# results/study/press_exact.csv.
# SHALLOWBOX: the binary to run (default: build this checkout).
exec "$(dirname "$0")/study_sweeps.sh" 'maps/study_press_exact_*.toml' scripts/replica_table.py \
    results/study/press_exact run.press_speed 0 results/study/press_exact.csv
