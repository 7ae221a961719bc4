#!/usr/bin/env bash
# Seed replicas of the pressed-contact speed: run.press_speed against 8 replicas at dense
# points (maps/study_press_replicas_*.toml), then one table results/study/press_replicas.csv: per
# point and speed, the mean c over the replicas with its standard error, the mean paired
# difference from press_speed = 0.01 (the earlier default) with its standard error, events per
# grain per period, and how many replicas ended in the compact crystal.
# SHALLOWBOX: the binary to run (default: build this checkout).
exec "$(dirname "$0")/study_sweeps.sh" 'maps/study_press_replicas_*.toml' scripts/replica_table.py \
    results/study/press_replicas run.press_speed 0.01 results/study/press_replicas.csv
