#!/usr/bin/env bash
# Collapse handling study: every maps/study_collapse_*.toml sweep (run.tc × run.v0 × run.tc_walls
# at one dense point each), then one table results/study/collapse_study.csv with c, its standard
# error and events per grain per period for every point and setting.
# SHALLOWBOX: the binary to run (default: build this checkout).
exec "$(dirname "$0")/study_sweeps.sh" 'maps/study_collapse_*.toml' scripts/collapse_table.py results/study
