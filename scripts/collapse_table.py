#!/usr/bin/env python3
"""Join the collapse-study sweeps (results/study/*.csv, one per dense point) into one table:
point, tc (T), tc_walls, v0 (sqrt(g sigma)), c, c_se, events per grain per period, t_end,
truncated; written to results/study/collapse_study.csv and printed as a Markdown table."""
import csv
import glob
import os
import sys

d = sys.argv[1] if len(sys.argv) > 1 else "results/study"
rows = []
for path in sorted(glob.glob(os.path.join(d, "*.csv"))):
    name = os.path.basename(path)[:-4]
    if name.endswith(".timing") or name == "collapse_study":
        continue
    for r in csv.DictReader(open(path)):
        t_end = float(r["t_end"])
        n = int(r["n"])
        epp = float(r["events"]) / (n * t_end) if t_end > 0 else float("nan")
        rows.append({
            "point": name,
            "tc": r["run.tc"],
            "tc_walls": r["run.tc_walls"],
            "v0": r["run.v0"],
            "c": r["c"],
            "c_se": r["c_se"],
            "events_per_grain_period": f"{epp:.1f}",
            "t_end": r["t_end"],
            "truncated": r["truncated"],
        })
out = os.path.join(d, "collapse_study.csv")
with open(out + ".partial", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
    w.writeheader()
    w.writerows(rows)
os.replace(out + ".partial", out)
print("| point | tc (T) | tc_walls | v0 | c | c_se | events/grain/T | t_end | truncated |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print("| " + " | ".join(str(v) for v in r.values()) + " |")
