#!/usr/bin/env python3
"""Summarise seed-replica sweeps of one scene parameter:

    replica_table.py DIR KEY DEFAULT OUT.csv
    e.g. replica_table.py results/study/replicas run.tc 1e-5 results/study/tc_replicas.csv

For each point (DIR/*.csv) and value of KEY: the mean c over the seed replicas and its standard
error, the mean paired difference c(value) - c(DEFAULT) over the same replicas (same placement)
and its standard error, events per grain per period (mean and largest), and the number of
replicas in the compact crystal (more than 100 events per grain per period). Written to OUT.csv
and printed as a Markdown table."""
import csv
import glob
import math
import os
import sys

CRYSTAL_EPP = 100.0

d, key, default, dest = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
column = key.split(".")[-1]
out_rows = []
for path in sorted(glob.glob(os.path.join(d, "*.csv"))):
    name = os.path.basename(path)[:-4]
    if name.endswith(".timing"):
        continue
    runs = {}
    for r in csv.DictReader(open(path)):
        t_end = float(r["t_end"])
        epp = float(r["events"]) / (int(r["n"]) * t_end)
        runs[(float(r[key]), int(r["replica"]))] = (float(r["c"]), epp, r["truncated"])
    values = sorted({k[0] for k in runs})
    reps = sorted({k[1] for k in runs})
    for x in values:
        cs = [runs[(x, k)][0] for k in reps]
        epps = [runs[(x, k)][1] for k in reps]
        diffs = [runs[(x, k)][0] - runs[(default, k)][0] for k in reps]
        m = len(reps)

        def mean_se(x):
            mu = sum(x) / m
            var = sum((v - mu) ** 2 for v in x) / (m - 1) if m > 1 else float("nan")
            return mu, math.sqrt(var / m)

        c_mean, c_se = mean_se(cs)
        d_mean, d_se = mean_se(diffs)
        out_rows.append({
            "point": name,
            column: f"{x:g}",
            "replicas": m,
            "c_mean": f"{c_mean:.4f}",
            "c_se": f"{c_se:.4f}",
            "diff_from_default": f"{d_mean:+.4f}",
            "diff_se": f"{d_se:.4f}",
            "epp_mean": f"{sum(epps) / m:.1f}",
            "epp_max": f"{max(epps):.1f}",
            "crystal_replicas": sum(e > CRYSTAL_EPP for e in epps),
            "truncated": sum(runs[(x, k)][2] == "true" for k in reps),
        })

with open(dest + ".tmp", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(out_rows[0]))
    w.writeheader()
    w.writerows(out_rows)
os.replace(dest + ".tmp", dest)
cols = list(out_rows[0])
print("| " + " | ".join(cols) + " |")
print("|" + "---|" * len(cols))
for r in out_rows:
    print("| " + " | ".join(str(r[c]) for c in cols) + " |")
