#!/usr/bin/env python3
"""How far a regime map's raster boundaries lie from the exact curves drawn over it.

Usage: scripts/curve_distance.py PREFIX   (reads PREFIX.csv and PREFIX.curves.csv of `shallowbox map`)

For every curve point, the distance in pixels to the nearest raster boundary: the shared edge
of two neighbouring pixels whose colours in the paper's palette differ (bottom_T, both_T,
both_2T, everything else), searched within 40 pixels; farther counts as "none". Prints, per
curve label (and panel), the number of points, the median and 90th percentile of the distance,
and the share of points without a raster boundary within 40 pixels (there the curve marks
something the raster does not show).
"""
import csv
import math
import sys
from collections import defaultdict

R = 40


def main(prefix):
    rows = list(csv.DictReader(open(prefix + ".csv")))
    head = list(rows[0].keys())
    panel_key = head[0] if head[2] != "ix" else None
    xk, yk = (head[1], head[2]) if panel_key else (head[0], head[1])
    grids = defaultdict(dict)
    axes = defaultdict(lambda: [set(), set()])
    for r in rows:
        p = r[panel_key] if panel_key else ""
        ix, iy = int(r["ix"]), int(r["iy"])
        d = r["dominant"]
        grids[p][(ix, iy)] = d if d in ("bottom_T", "both_T", "both_2T") else "other"
        axes[p][0].add((ix, float(r[xk])))
        axes[p][1].add((iy, float(r[yk])))
    curves = list(csv.DictReader(open(prefix + ".curves.csv")))
    out = defaultdict(list)
    for p, g in grids.items():
        xs = sorted(axes[p][0])
        ys = sorted(axes[p][1])
        nx, ny = len(xs), len(ys)
        dx = xs[1][1] - xs[0][1]
        dy = ys[1][1] - ys[0][1]
        x0 = xs[0][1] - 0.5 * dx
        y0 = ys[0][1] - 0.5 * dy
        for c in curves:
            if (c[panel_key] if panel_key else "") != p:
                continue
            # the curve point in pixel units (pixel (i, j) spans [i, i+1] × [j, j+1])
            u = (float(c[xk]) - x0) / dx
            v = (float(c[yk]) - y0) / dy
            if not (0 <= u <= nx and 0 <= v <= ny):
                continue
            best = math.inf
            i0, j0 = int(u), int(v)
            for i in range(max(0, i0 - R), min(nx, i0 + R + 1)):
                for j in range(max(0, j0 - R), min(ny, j0 + R + 1)):
                    a = g.get((i, j))
                    b = g.get((i + 1, j))
                    if b is not None and a != b:  # vertical edge x = i + 1, y in [j, j + 1]
                        d = math.hypot(u - (i + 1), max(0.0, j - v, v - (j + 1)))
                        best = min(best, d)
                    b = g.get((i, j + 1))
                    if b is not None and a != b:  # horizontal edge y = j + 1
                        d = math.hypot(max(0.0, i - u, u - (i + 1)), v - (j + 1))
                        best = min(best, d)
            out[(p, c["label"])].append(best)
    print("panel,label,points,median_px,p90_px,share_without_boundary_within_40px")
    for (p, label), ds in sorted(out.items()):
        fin = sorted(d for d in ds if d <= R)
        none = 1 - len(fin) / len(ds)
        med = fin[len(fin) // 2] if fin else float("nan")
        p90 = fin[int(0.9 * (len(fin) - 1))] if fin else float("nan")
        print(f"{p},{label},{len(ds)},{med:.2f},{p90:.2f},{none:.2f}")


if __name__ == "__main__":
    main(sys.argv[1])
