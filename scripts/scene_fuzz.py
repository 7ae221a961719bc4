#!/usr/bin/env python3
"""Long runs of seeded random many-grain scenes through the shallowbox binary, for what a short
test cannot reach (a stall after hundreds of periods, a scene that never finishes):

    python3 scripts/scene_fuzz.py target/release/shallowbox [--seed S] [--scenes N]
        [--periods P] [--timeout SECONDS] [--strong]

Each scene draws both drives (β from 0.001 to 0.999), Γ from 5 to 200 (--strong: 100 to
2000), h from 1.01σ to 1.99σ, 100–800 grains at 20–93% of a monolayer, random grain and wall
materials, t_c from 1e-6 to 1e-3 and the pressed-contact valve at 0 (enduring contacts), 0.01
or 0.1, and runs P periods (default 200). Printed: every scene that does not end cleanly (a
stall, a non-zero exit other than a placement refused for a box too full, a non-finite
summary) or that outlives the timeout (default 300 s), with its scene file; then a count. The
scene files and outputs go to a temporary directory, kept when something was printed."""
import argparse, json, math, os, random, shutil, subprocess, sys, tempfile

ap = argparse.ArgumentParser()
ap.add_argument("binary")
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--scenes", type=int, default=100)
ap.add_argument("--periods", type=float, default=200.0)
ap.add_argument("--timeout", type=float, default=300.0)
ap.add_argument("--strong", action="store_true")
a = ap.parse_args()
B = os.path.abspath(a.binary)
if not os.access(B, os.X_OK):
    sys.exit(f"error: {a.binary} is not an executable (build it with cargo build --release)")
rng = random.Random(a.seed)
W = tempfile.mkdtemp(prefix=f"shallowbox-scene-fuzz-{a.seed}-")


def finite(x):
    if isinstance(x, float):
        return math.isfinite(x)
    if isinstance(x, dict):
        return all(finite(v) for v in x.values())
    if isinstance(x, list):
        return all(finite(v) for v in x)
    return True


def material():
    rn, rt, mu = rng.uniform(0.3, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.0, 0.5)
    return f"rn = {rn!r}\nrt = {rt!r}\nmu_s = {1.5 * mu!r}\nmu_d = {mu!r}\n"


counts = {"clean": 0, "refused": 0, "reported": 0}
for k in range(a.scenes):
    lo, hi = (100.0, 2000.0) if a.strong else (5.0, 200.0)
    while True:
        amp, om = 10 ** rng.uniform(-3, 0.5), 10 ** rng.uniform(0, 3)
        if lo <= amp * om * om <= hi and amp * om <= 50:
            break
    prof = rng.choice(["sine", "parabolic"])
    drive = f'profile = "{prof}"\namp = {amp!r}\nomega = {om!r}\n'
    if prof == "parabolic":
        drive += f"beta = {rng.uniform(0.001, 0.999)!r}\n"
    h = rng.choice([rng.uniform(1.01, 1.1), rng.uniform(1.9, 1.99), rng.uniform(1.1, 1.9)])
    n = rng.randint(100, 800)
    area = n / (1.054 * rng.uniform(0.2, 0.93))
    ly = rng.uniform(3.0, math.sqrt(area)) if rng.random() < 0.3 else math.sqrt(area)
    text = (
        f"[box]\nlx = {area / ly!r}\nly = {ly!r}\nheight = {h!r}\ngravity = 1.0\n[drive]\n{drive}"
        f"[grains]\nn = {n}\nseed = {k}\n[grain_grain]\n{material()}[grain_wall]\n{material()}"
        f"[run]\nperiods = {a.periods!r}\nwarmup = 1.0\nsamples_per_period = 1\nsnapshot_every = 0\n"
        f"xyz_every = 0\ncheckpoint_every = 0\nstrip_width = 1.0\n"
        f"tc = {rng.choice([1e-6, 1e-5, 1e-4, 1e-3])!r}\nchatter_window = 1e-9\n"
        f"press_speed = {rng.choice([0.0, 0.0, 0.01, 0.1])!r}\n"
    )
    spec, out = f"{W}/scene{k}.toml", f"{W}/out{k}"
    open(spec, "w").write(text)
    try:
        p = subprocess.run([B, "edmd", spec, "--out", out, "--quiet"], capture_output=True, text=True,
                           timeout=a.timeout)
    except subprocess.TimeoutExpired:
        counts["reported"] += 1
        print(f"TIMEOUT after {a.timeout:.0f} s: {spec}", flush=True)
        continue
    errs = [l for l in p.stderr.splitlines() if l.startswith("error")]
    if p.returncode != 0:
        if p.returncode == 2 and len(errs) == 1 and errs[0].startswith("error: grains.n: could not place"):
            counts["refused"] += 1
        else:
            counts["reported"] += 1
            print(f"EXIT {p.returncode}: {spec}: {(errs or p.stderr.splitlines() or [''])[-1]}", flush=True)
        shutil.rmtree(out, ignore_errors=True)
        continue
    if not finite(json.load(open(f"{out}/summary.json"))):
        counts["reported"] += 1
        print(f"NON-FINITE summary: {spec}", flush=True)
        continue
    counts["clean"] += 1
    shutil.rmtree(out, ignore_errors=True)
    os.remove(spec)
print(f"{a.scenes} scenes: {counts['clean']} clean, {counts['refused']} refused as too full, "
      f"{counts['reported']} reported")
if counts["reported"] == 0:
    shutil.rmtree(W, ignore_errors=True)
else:
    print(f"scene files in {W}")
sys.exit(1 if counts["reported"] else 0)
