//! Lanes of a pair scan: the free candidates of one scan, gathered column by column so that
//! their contact times are evaluated in one loop the compiler vectorises.
use super::predict::linear_or_inf;

/// Lanes of a [`Lanes`].
pub(super) const LANES: usize = 16;

/// Free candidates of a pair scan, gathered lane by lane so that their contact times are
/// evaluated in one loop the compiler vectorises; `slow` keeps the candidates riding a wall.
#[derive(Debug, Clone)]
pub(super) struct Lanes {
    pub(super) m: usize,
    pub(super) j: [u32; LANES],
    /// `now.n` − the candidate's own `t.n`
    pub(super) dn: [f64; LANES],
    pub(super) tau: [f64; LANES],
    pub(super) r: [[f64; LANES]; 3],
    pub(super) v: [[f64; LANES]; 3],
    pub(super) shift: [[f64; LANES]; 2],
    pub(super) slow: Vec<(u32, [f64; 2])>,
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes {
            m: 0,
            j: [0; LANES],
            dn: [0.0; LANES],
            tau: [0.0; LANES],
            r: [[0.0; LANES]; 3],
            v: [[0.0; LANES]; 3],
            shift: [[0.0; LANES]; 2],
            slow: Vec::new(),
        }
    }
}

/// The scanning grain of a pair scan: centre and velocity at `now`, gravity, the period (0
/// without one), and the partner it just left.
pub(super) struct Probe {
    pub(super) ri: [f64; 3],
    pub(super) vi: [f64; 3],
    pub(super) now_tau: f64,
    pub(super) g: f64,
    pub(super) pz: f64,
    pub(super) exclude: u32,
}

impl Lanes {
    /// Contact delays of the gathered free candidates (both on parabolas with the same gravity:
    /// the separation is linear), folded into the earliest (delay, partner); empties the batch.
    // lane k of several parallel arrays: an index loop is the form that vectorises
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    pub(super) fn flush(&mut self, p: &Probe, best: &mut (f64, u32)) {
        let m = self.m.min(LANES);
        let mut s = [0.0f64; LANES];
        for k in 0..m {
            // `now.since(&t_j, period)`: with no period both n are 0 and the first term is 0
            let sj = self.dn[k] * p.pz + (p.now_tau - self.tau[k]);
            let xj = self.r[0][k] + self.v[0][k] * sj + self.shift[0][k];
            let yj = self.r[1][k] + self.v[1][k] * sj + self.shift[1][k];
            let zj = self.r[2][k] + sj * (self.v[2][k] - 0.5 * p.g * sj);
            let dr = [p.ri[0] - xj, p.ri[1] - yj, p.ri[2] - zj];
            let dv = [p.vi[0] - self.v[0][k], p.vi[1] - self.v[1][k], p.vi[2] - (self.v[2][k] - p.g * sj)];
            s[k] = linear_or_inf(dr, dv);
        }
        for k in 0..m {
            let j = self.j[k];
            // a zero-time re-collision with the partner just left is round-off
            let sk = if j == p.exclude && s[k] == 0.0 { f64::INFINITY } else { s[k] };
            if precedes(sk, j, *best) {
                *best = (sk, j);
            }
        }
        self.m = 0;
    }
}

/// Whether a contact after delay `s` with partner `j` comes before `best` (delay, partner):
/// earlier, or as early with a lower partner index, so that the pick does not depend on the
/// order in which candidates are met.
#[inline(always)]
pub(super) fn precedes(s: f64, j: u32, best: (f64, u32)) -> bool {
    s < best.0 || (s == best.0 && j < best.1 && s < f64::INFINITY)
}
