#!/usr/bin/env python3
"""Summarise the t_c replica sweeps (results/study/replicas/*.csv): for each point and t_c, the
mean c over the seed replicas and its standard error, the mean paired difference c(t_c) - c(1e-5 T)
over the same replicas (same placement) and its standard error, events per grain per period
(mean and largest), and the number of replicas in the compact crystal (more than 100 events per
grain per period). Written to results/study/tc_replicas.csv and printed as a Markdown table."""
import csv
import glob
import math
import os
import sys

CRYSTAL_EPP = 100.0
DEFAULT_TC = 1e-5

d = sys.argv[1] if len(sys.argv) > 1 else "results/study/replicas"
out_rows = []
for path in sorted(glob.glob(os.path.join(d, "*.csv"))):
    name = os.path.basename(path)[:-4]
    if name.endswith(".timing"):
        continue
    runs = {}
    for r in csv.DictReader(open(path)):
        t_end = float(r["t_end"])
        epp = float(r["events"]) / (int(r["n"]) * t_end)
        runs[(float(r["run.tc"]), int(r["replica"]))] = (float(r["c"]), epp, r["truncated"])
    tcs = sorted({k[0] for k in runs})
    reps = sorted({k[1] for k in runs})
    for tc in tcs:
        cs = [runs[(tc, k)][0] for k in reps]
        epps = [runs[(tc, k)][1] for k in reps]
        diffs = [runs[(tc, k)][0] - runs[(DEFAULT_TC, k)][0] for k in reps]
        m = len(reps)

        def mean_se(x):
            mu = sum(x) / m
            var = sum((v - mu) ** 2 for v in x) / (m - 1) if m > 1 else float("nan")
            return mu, math.sqrt(var / m)

        c_mean, c_se = mean_se(cs)
        d_mean, d_se = mean_se(diffs)
        out_rows.append({
            "point": name,
            "tc": f"{tc:g}",
            "replicas": m,
            "c_mean": f"{c_mean:.4f}",
            "c_se": f"{c_se:.4f}",
            "diff_from_default": f"{d_mean:+.4f}",
            "diff_se": f"{d_se:.4f}",
            "epp_mean": f"{sum(epps) / m:.1f}",
            "epp_max": f"{max(epps):.1f}",
            "crystal_replicas": sum(e > CRYSTAL_EPP for e in epps),
            "truncated": sum(runs[(tc, k)][2] == "true" for k in reps),
        })

dest = os.path.join(os.path.dirname(d.rstrip("/")), "tc_replicas.csv")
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
