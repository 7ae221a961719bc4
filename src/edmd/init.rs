//! Initial state: N grains without overlap (seeded random sequential addition, falling back to
//! a two-level checkerboard lattice at high density), Gaussian velocities and spins.
use super::cells::{min_image, Cells, NONE};
use crate::error::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Contact distance with a margin, so no pair starts touching.
const CLEAR: f64 = 1.0 + 1e-9;

/// Lab positions (x ∈ [0, lx), y ∈ [0, ly), z relative to the box mid-plane at t = 0, whose
/// walls are displaced by `offset0`) of `n` grains whose centres move in [−d, d] + offset0.
pub fn place(n: usize, lx: f64, ly: f64, d: f64, offset0: f64, seed: u64) -> Result<Vec<[f64; 3]>> {
    let h = 2.0 * d + 1.0;
    check_capacity(n, lx, ly, d, h)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let dz = d - 1e-9;
    if let Some(r) = rsa(n, lx, ly, dz, &mut rng) {
        return Ok(r.into_iter().map(|p| [p[0], p[1], p[2] + offset0]).collect());
    }
    match lattice(n, lx, ly, dz, &mut rng) {
        Some(r) => Ok(r.into_iter().map(|p| [p[0], p[1], p[2] + offset0]).collect()),
        None => Err(Error::invalid(
            "grains.n",
            format!(
                "could not place {n} grains without overlap in {lx}σ × {ly}σ with h = {h}σ \
                 (random addition and the two-level lattice both failed; areal density {:.3}/σ²): \
                 lower grains.n or enlarge the box",
                n as f64 / (lx * ly)
            ),
        )),
    }
}

/// Upper bound on the grain count: N π/6 ≤ 0.7405 × the box volume (close packing).
/// Refuse, naming `grains.n`, more grains than [`capacity_bound`] lets into the box (centres in
/// [−d, d] across the gap; `h`, the box height, as the user gave it for the message).
pub fn check_capacity(n: usize, lx: f64, ly: f64, d: f64, h: f64) -> Result<()> {
    let cap = capacity_bound(lx, ly, d);
    if n <= cap {
        return Ok(());
    }
    Err(Error::range(
        "grains.n",
        n,
        &format!(
            "[1, {cap}] (an upper bound: more hard spheres than close packing fits in {lx}σ × {ly}σ × {h}σ; the \
             random placement fits fewer, and refuses what it cannot place)"
        ),
    ))
}

pub fn capacity_bound(lx: f64, ly: f64, d: f64) -> usize {
    let h = 2.0 * d + 1.0;
    (0.7405 * lx * ly * h / (std::f64::consts::PI / 6.0)).floor() as usize
}

/// Random sequential addition: a random (x, y), then z uniform over the heights left free by
/// the neighbours there (each forbids |z − z_q| < √(1 − ρ²) at horizontal distance ρ < 1).
fn rsa(n: usize, lx: f64, ly: f64, dz: f64, rng: &mut Xoshiro256PlusPlus) -> Option<Vec<[f64; 3]>> {
    let mut cells = Cells::new(lx, ly, n);
    let mut r: Vec<[f64; 3]> = Vec::with_capacity(n);
    let max_tries = 200 * n as u64 + 10_000;
    let mut tries = 0u64;
    let mut bans: Vec<(f64, f64)> = Vec::with_capacity(16);
    while r.len() < n {
        tries += 1;
        if tries > max_tries {
            return None;
        }
        let (x, y) = (rng.random::<f64>() * lx, rng.random::<f64>() * ly);
        let (cx, cy) = cells.coords_of(x, y);
        bans.clear();
        let mut blocked = false;
        'scan: for c in cells.around(cx, cy) {
            let mut j = cells.head(c);
            while j != NONE {
                let q = r[j as usize];
                let (ddx, ddy) = (min_image(x - q[0], lx), min_image(y - q[1], ly));
                let rho2 = ddx * ddx + ddy * ddy;
                if rho2 < CLEAR * CLEAR {
                    let half = (CLEAR * CLEAR - rho2).sqrt();
                    if half >= 2.0 * dz {
                        blocked = true;
                        break 'scan;
                    }
                    bans.push((q[2] - half, q[2] + half));
                }
                j = cells.next(j);
            }
        }
        if blocked {
            continue;
        }
        // free set of [−dz, dz] minus the bans, then a uniform point of it
        bans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut free: Vec<(f64, f64)> = Vec::with_capacity(bans.len() + 1);
        let mut lo = -dz;
        for &(a, b) in &bans {
            if a > lo {
                free.push((lo, a.min(dz)));
            }
            lo = lo.max(b);
            if lo >= dz {
                break;
            }
        }
        if lo < dz {
            free.push((lo, dz));
        }
        let total: f64 = free.iter().map(|f| (f.1 - f.0).max(0.0)).sum();
        if !(total > 0.0) {
            continue;
        }
        let mut u = rng.random::<f64>() * total;
        let mut z = free[free.len() - 1].1;
        for f in &free {
            let w = (f.1 - f.0).max(0.0);
            if u <= w {
                z = f.0 + u;
                break;
            }
            u -= w;
        }
        let z = z.clamp(-dz, dz);
        let c = cells.index(cx, cy);
        cells.insert(r.len() as u32, c);
        r.push([x, y, z]);
    }
    Some(r)
}

/// Checkerboard sites on an even nx × ny lattice, alternating z = ±dz; N random sites.
fn lattice(n: usize, lx: f64, ly: f64, dz: f64, rng: &mut Xoshiro256PlusPlus) -> Option<Vec<[f64; 3]>> {
    let mut best: Option<(usize, usize)> = None;
    let (mx, my) = ((2.0 * lx) as usize + 2, (2.0 * ly) as usize + 2);
    for ny in (2..=my).step_by(2) {
        for nx in (2..=mx).step_by(2) {
            let (ax, ay) = (lx / nx as f64, ly / ny as f64);
            let same = (2.0 * ax).min(2.0 * ay).min((ax * ax + ay * ay).sqrt());
            let m = ax.min(ay);
            let other = (m * m + 4.0 * dz * dz).sqrt();
            if same >= CLEAR && other >= CLEAR && nx * ny >= n {
                let better = match best {
                    None => true,
                    Some((bx, by)) => nx * ny < bx * by,
                };
                if better {
                    best = Some((nx, ny));
                }
            }
        }
    }
    let (nx, ny) = best?;
    let mut sites: Vec<usize> = (0..nx * ny).collect();
    // Fisher–Yates, first n
    for k in 0..n {
        let j = k + (rng.random::<f64>() * (sites.len() - k) as f64) as usize;
        let last = sites.len() - 1;
        sites.swap(k, j.min(last));
    }
    let (ax, ay) = (lx / nx as f64, ly / ny as f64);
    Some(
        sites[..n]
            .iter()
            .map(|&s| {
                let (ix, iy) = (s % nx, s / nx);
                let z = if (ix + iy) % 2 == 0 { -dz } else { dz };
                [(ix as f64 + 0.5) * ax, (iy as f64 + 0.5) * ay, z]
            })
            .collect(),
    )
}

/// Gaussian vectors with rms `scale` per component, seeded (stream independent of `place`).
pub fn gaussian(n: usize, scale: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut normal = || {
        // Box–Muller
        let u1 = 1.0 - rng.random::<f64>();
        let u2 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    (0..n).map(|_| [scale * normal(), scale * normal(), scale * normal()]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn placements_never_overlap() {
        for (n, lx, ly) in [(410, 90.01, 4.65), (2000, 40.0, 40.0), (180, 20.0, 4.65)] {
            let r = place(n, lx, ly, 0.4, 0.1, 7).unwrap();
            assert_eq!(r.len(), n);
            for i in 0..n {
                assert!(r[i][2] >= 0.1 - 0.4 && r[i][2] <= 0.1 + 0.4);
                for j in 0..i {
                    let mut d = [r[i][0] - r[j][0], r[i][1] - r[j][1], r[i][2] - r[j][2]];
                    d[0] -= lx * (d[0] / lx).round();
                    d[1] -= ly * (d[1] / ly).round();
                    assert!(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= 1.0, "{n}: {i} {j}");
                }
            }
        }
    }
}
