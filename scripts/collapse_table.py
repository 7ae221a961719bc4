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

# Per point: cost and contrast over all settings, and the mean c for each t_c and each v0
# (over the other settings) to show whether either moves c beyond the spread.
import statistics as st
print()
print("| point | settings | events/grain/T median (max) | capped at 10⁷ | c median (min–max) | c by t_c = 0, 1e-7, 1e-6, 1e-5, 1e-4 T | c by v0 = 0, 0.01, 0.03, 0.1 |")
print("|---|---|---|---|---|---|---|")
for name in sorted({r["point"] for r in rows}):
    rs = [r for r in rows if r["point"] == name]
    e = [float(r["events_per_grain_period"]) for r in rs]
    c = [float(r["c"]) for r in rs]
    cap = sum(int(r["truncated"]) for r in rs)
    def by(key, vals):
        out = []
        for v in vals:
            cc = [float(r["c"]) for r in rs if float(r[key]) == v]
            out.append(f"{st.mean(cc):.3f}" if cc else "-")
        return ", ".join(out)
    print(f"| {name} | {len(rs)} | {st.median(e):.0f} ({max(e):.0f}) | {cap} | {st.median(c):.3f} ({min(c):.3f}–{max(c):.3f}) "
          f"| {by('tc', [0, 1e-7, 1e-6, 1e-5, 1e-4])} | {by('v0', [0, 0.01, 0.03, 0.1])} |")
