#!/usr/bin/env python3
"""Calibration of classify's standard errors: 100 runs at one point, one initial condition each
(seeds 1..100), and the spread of λ₁ and λ₂ over the mean reported standard error.

    python3 scripts/lyapunov_calibration.py target/release/shallowbox CLASSIFY-FLAGS...

e.g. `... --amp 0.04 --zeta 2 --height 1.8` (chaos reset by sticking). Prints the number of
chaotic runs, the mean and spread of λ₁, the mean standard error, their ratio (1 when the errors
are right), the shares of runs within one and two errors of the mean, and the ratio for λ₂."""
import json
import statistics as st
import subprocess
import sys

exe, args = sys.argv[1], sys.argv[2:]
l1, se1, l2, se2 = [], [], [], []
for seed in range(1, 101):
    out = subprocess.run([exe, "classify", "--ics", "1", "--seed", str(seed), "--json"] + args,
                         capture_output=True, text=True, check=True).stdout
    a = json.loads(out)["attractors"][0]
    if a["regime"] != "chaotic" or a["lyapunov_se"] is None:
        print(f"seed {seed}: {a['regime']}, standard error {a['lyapunov_se']}")
        continue
    l1.append(a["lyapunov"]); se1.append(a["lyapunov_se"])
    l2.append(a["lyapunov2"]); se2.append(a["lyapunov2_se"])
m, sd, mse = st.mean(l1), st.stdev(l1), st.mean(se1)
within = lambda k: sum(abs(x - m) <= k * e for x, e in zip(l1, se1)) / len(l1)
print(f"{' '.join(args)}: {len(l1)} chaotic runs, λ₁ = {m:.4f}, spread {sd:.4f}, mean error {mse:.4f}, "
      f"spread/error {sd / mse:.2f}, within one error {within(1):.2f}, within two {within(2):.2f}; "
      f"λ₂ spread/error {st.stdev(l2) / st.mean(se2):.2f}")
