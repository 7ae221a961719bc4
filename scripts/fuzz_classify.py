"""Recheck in high precision (scripts/fuzz_hp.py) every time or u_in disagreement in the output
of the solver fuzz, to tell the reference's error from the solver's:

  cargo test --release --test solver_fuzz -- --nocapture > fuzz.txt
  python3 scripts/fuzz_classify.py fuzz.txt

One line per case: its tag and kind, β, the periods the flight spans, the impact time, and the
relative errors of the reference and of the solver against the true root."""
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fuzz_hp import bits, recheck  # noqa: E402
from mpmath import nstr  # noqa: E402

HEX = r"\((0x[0-9a-f]{16})\)"

text = open(sys.argv[1]).read()
for block in re.split(r"\n(?=\[)", text):
    head = re.match(r"\[([^\]]+)\] (TIME off|U_IN off)", block)
    if not head:
        continue
    desc = re.search(r"(sine|parabolic) A=.*\| horizon=.*", block).group(0)
    kind = desc.split()[0]
    hx = [bits(h) for h in re.findall(HEX, desc)]
    if kind == "sine":
        amp, omega, d, g, tau0, y0, u0 = hx[:7]
        beta = 0.0
    else:
        amp, omega, beta, d, g, tau0, y0, u0 = hx[:8]
    hit = re.search(r"Hit \{ wall: (\w+), s: ([0-9.e+-]+)", block)
    which, s_ref = hit.group(1), hit.group(2)
    s_got = repr(bits(re.search(r"after \S+ " + HEX, block).group(1)))
    n0 = int(re.search(r"start n=(\d+)", block).group(1))
    n1 = int(re.search(r"PhaseTime \{ n: (\d+)", block).group(1))
    s, e_ref, e_got, _ = recheck(kind, amp, omega, beta, tau0, y0, u0, d, g, which, s_ref, s_got)
    print(
        f"{head.group(1):10s} {head.group(2):8s} {kind:9s} β={beta:.4g} periods={n1 - n0:5d} "
        f"s={float(s):.3e} ref_rel={nstr(e_ref, 3):>10s} solver_rel={nstr(e_got, 3):>10s}"
    )
