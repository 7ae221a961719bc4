#!/usr/bin/env bash
# Seed replicas of the collapse study: t_c against 8 replicas at two dense points
# (maps/study_tc_replicas_*.toml), then one table results/study/tc_replicas.csv: per point and
# t_c, the mean c over the replicas with its standard error, the mean paired difference from
# t_c = 1e-5 T (the default) with its standard error, events per grain per period, and how many
# replicas ended in the compact crystal.
# SHALLOWBOX: the binary to run (default: build this checkout).
exec "$(dirname "$0")/study_sweeps.sh" 'maps/study_tc_replicas_*.toml' scripts/replica_table.py results/study/replicas \
    run.tc 1e-5 results/study/tc_replicas.csv
