"""High-precision first impact of a grain in the vibrated box, for rechecking a case the solver
fuzz (tests/solver_fuzz.rs) reports: MODEL.md's drives in mpmath (60 digits), the float inputs
taken exactly and the period T = fl(2π/ω) (the value the crate and the reference both use),
the parabolic arcs at the exact βT/2, βT, (1+β)T/2.

  python3 scripts/fuzz_hp.py KIND A ω β τ0 y0 u0 d g WALL S_REF S_GOT

KIND is sine or parabolic, the floats are given by their bits (0x…) as the fuzz prints them
(β is ignored for the sine), WALL is Bottom or Top, S_REF and S_GOT the reference's and the
solver's impact times (decimal); prints the true impact time near them, both errors and the
true u_in."""
import math
import struct
import sys

from mpmath import cos, floor, mp, mpf, nstr, sin

mp.dps = 60


def bits(h):
    return struct.unpack("<d", struct.pack("<Q", int(h, 16)))[0]


def parabolic(tau, beta, T):
    """α and α′ at phase τ ∈ [0, T), MODEL.md's table."""
    b, c = beta * T, (1 - beta) * T
    if tau <= b / 2:
        return (b * b - 4 * tau * tau) / (b * b), -8 * tau / (b * b)
    if tau <= b:
        return (2 * tau - b) * (2 * tau - 3 * b) / (b * b), (8 * tau - 8 * b) / (b * b)
    if tau <= (1 + beta) * T / 2:
        p, q = 2 * tau + (1 - 3 * beta) * T, 2 * tau - (1 + beta) * T
        return p * q / (c * c), (2 * q + 2 * p) / (c * c)
    p, q = 2 * tau - (3 - beta) * T, (1 + beta) * T - 2 * tau
    return p * q / (c * c), (2 * q - 2 * p) / (c * c)


def make(kind, amp, omega, beta, tau0, y0, u0, d, g):
    """The gap to a wall after s and the wall-frame velocity after s, from a wall-frame start."""
    T = mpf(2.0 * math.pi / omega)
    amp, omega, beta, tau0, y0, u0, d, g = map(mpf, (amp, omega, beta, tau0, y0, u0, d, g))

    def wall(t):
        if kind == "sine":
            return amp * cos(omega * t), -amp * omega * sin(omega * t)
        a, da = parabolic(t - floor(t / T) * T, beta, T)
        return amp * a, amp * da

    w0, wv0 = wall(tau0)
    z0, v0 = y0 + w0, u0 + wv0

    def gap(which, s):
        z = z0 + v0 * s - g * s * s / 2
        w = wall(tau0 + s)[0]
        return (z - w + d) if which == "Bottom" else (d + w - z)

    def rel_u(s):
        return v0 - g * s - wall(tau0 + s)[1]

    return gap, rel_u


def root(gap, which, lo, hi):
    """Bisection on a bracket with the gap open at lo and closed at hi."""
    lo, hi = mpf(lo), mpf(hi)
    assert gap(which, lo) > 0 and gap(which, hi) <= 0, (gap(which, lo), gap(which, hi))
    for _ in range(200):
        m = (lo + hi) / 2
        if gap(which, m) > 0:
            lo = m
        else:
            hi = m
    return lo


def recheck(kind, amp, omega, beta, tau0, y0, u0, d, g, which, s_ref, s_got):
    """The true impact time on `which` near s_ref and s_got, and both errors (relative)."""
    gap, rel_u = make(kind, amp, omega, beta, tau0, y0, u0, d, g)
    a, b = sorted([float(s_ref), float(s_got)])
    w = max(b - a, 1e-15 * b)
    s = root(gap, which, max(a - 1000 * w, 0.0), b + 1000 * w)
    return s, (mpf(s_ref) - s) / s, (mpf(s_got) - s) / s, rel_u(s)


if __name__ == "__main__":
    kind = sys.argv[1]
    floats = [bits(h) for h in sys.argv[2:10]]
    which, s_ref, s_got = sys.argv[10:13]
    s, e_ref, e_got, u = recheck(kind, *floats, which, s_ref, s_got)
    print("true s    =", nstr(s, 25))
    print("ref  rel  =", nstr(e_ref, 5))
    print("got  rel  =", nstr(e_got, 5))
    print("true u_in =", nstr(u, 20))
