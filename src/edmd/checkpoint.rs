//! Exact binary checkpoints: every f64 as its bit pattern, so a resumed run continues bit for
//! bit. Layout: magic, version, the scene text, the system (grains, predictions, counters,
//! time), then the caller's own payload. The queue and cell lists are rebuilt from the stored
//! per-grain predictions; their pop order depends only on (time, grain index).
use super::state::{Grain, Mode, Next, Pred, WallKind};
use super::system::{Counts, System};
use crate::error::{Error, Result};
use crate::impact::{PhaseCache, Solver, VState};
use crate::time::PhaseTime;
use crate::wall::Side;

const MAGIC: &[u8; 8] = b"SBXEDMD4";

/// Little-endian writer.
#[derive(Default)]
pub struct Enc(pub Vec<u8>);

impl Enc {
    pub fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn i64(&mut self, x: i64) {
        self.u64(x as u64);
    }
    pub fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.extend_from_slice(b);
    }
    pub fn t(&mut self, t: PhaseTime) {
        self.i64(t.n);
        self.f64(t.tau);
    }
    fn vs(&mut self, s: &VState) {
        self.t(s.t);
        self.u64(s.piece as u64);
        self.f64(s.y);
        self.f64(s.u);
    }
    fn a3(&mut self, a: &[f64; 3]) {
        for &x in a {
            self.f64(x);
        }
    }
}

/// Reader matching [`Enc`].
pub struct Dec<'a> {
    b: &'a [u8],
    at: usize,
    what: String,
}

impl<'a> Dec<'a> {
    pub fn new(b: &'a [u8], what: &str) -> Self {
        Dec { b, at: 0, what: what.to_string() }
    }
    fn bad(&self) -> Error {
        Error::invalid(&self.what, "truncated or corrupt checkpoint")
    }
    pub fn u64(&mut self) -> Result<u64> {
        let s = self.b.get(self.at..self.at + 8).ok_or_else(|| self.bad())?;
        self.at += 8;
        Ok(u64::from_le_bytes(s.try_into().unwrap()))
    }
    pub fn i64(&mut self) -> Result<i64> {
        Ok(self.u64()? as i64)
    }
    pub fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    pub fn bytes(&mut self) -> Result<&'a [u8]> {
        let n = self.u64()? as usize;
        let s = self.b.get(self.at..self.at + n).ok_or_else(|| self.bad())?;
        self.at += n;
        Ok(s)
    }
    pub fn t(&mut self) -> Result<PhaseTime> {
        Ok(PhaseTime { n: self.i64()?, tau: self.f64()? })
    }
    /// No bytes left.
    pub fn at_end(&self) -> bool {
        self.at >= self.b.len()
    }
    fn vs(&mut self) -> Result<VState> {
        Ok(VState { t: self.t()?, piece: self.u64()? as usize, y: self.f64()?, u: self.f64()? })
    }
    fn a3(&mut self) -> Result<[f64; 3]> {
        Ok([self.f64()?, self.f64()?, self.f64()?])
    }
}

fn side_code(s: Side) -> u64 {
    match s {
        Side::Bottom => 0,
        Side::Top => 1,
    }
}

fn side_of(c: u64) -> Side {
    if c == 0 {
        Side::Bottom
    } else {
        Side::Top
    }
}

/// Serialise the system (with the scene text it came from, checked on load).
pub fn encode<S: Solver>(sys: &System<S>, scene_text: &str, e: &mut Enc) {
    e.0.extend_from_slice(MAGIC);
    e.bytes(scene_text.as_bytes());
    e.t(sys.now);
    let mut c = sys.counts;
    for f in c.fields_mut() {
        e.u64(*f);
    }
    e.f64(c.max_overlap);
    e.u64(sys.grains.len() as u64);
    for (g, p) in sys.grains.iter().zip(&sys.preds) {
        e.t(g.t);
        e.a3(&g.r);
        e.a3(&g.v);
        e.a3(&g.w);
        e.u64(g.cell[0] as u64);
        e.u64(g.cell[1] as u64);
        e.u64(match g.mode {
            Mode::Free => 0,
            Mode::Ride(s) => 1 + side_code(s),
        });
        e.u64(g.contact as u64 | (g.pressed as u64) << 1);
        e.u64(g.stamp);
        e.t(g.last_hit);
        e.vs(&p.vs);
        e.t(p.wall_t);
        e.u64(match p.wall_kind {
            WallKind::Impact(s) => side_code(s),
            WallKind::Horizon => 2,
            WallKind::Release => 3,
            WallKind::Never => 4,
            WallKind::Pending => 5,
        });
        e.vs(&p.wall_state);
        e.f64(p.phase.tau);
        e.f64(p.phase.cos);
        e.f64(p.phase.sin);
        e.u64(p.phase.chain as u64);
        e.t(p.pair_t);
        e.u64(p.partner as u64);
        e.u64(p.partner_stamp);
        e.t(p.cross_t);
        e.u64(p.cross.0 as u64);
        e.i64(p.cross.1 as i64);
        e.u64(match p.next {
            Next::Wall => 0,
            Next::Pair => 1,
            Next::Cross(..) => 2,
        });
    }
}

/// The scene text a checkpoint was written for (None if `bytes` is not a checkpoint of this
/// format).
pub fn stored_scene(bytes: &[u8]) -> Option<String> {
    if bytes.get(0..8)? != MAGIC {
        return None;
    }
    let mut d = Dec { b: bytes, at: 8, what: String::new() };
    d.bytes().ok().map(|t| String::from_utf8_lossy(t).into_owned())
}

/// Restore a system serialised by [`encode`] into `sys` (built from the same scene); fails if
/// the scene text differs.
pub fn decode<S: Solver>(sys: &mut System<S>, scene_text: &str, d: &mut Dec) -> Result<()> {
    let magic = d.b.get(0..8).ok_or_else(|| d.bad())?;
    if magic != MAGIC {
        let why = if magic.starts_with(b"SBXEDMD") {
            "checkpoint format of another shallowbox version (the per-grain state changed); \
             remove it and start the run again"
        } else {
            "not a shallowbox EDMD checkpoint"
        };
        return Err(Error::invalid(&d.what, why));
    }
    d.at = 8;
    let text = d.bytes()?;
    if text != scene_text.as_bytes() {
        return Err(Error::invalid(
            &d.what,
            "the checkpoint was written for a different scene file; remove it or restore the scene",
        ));
    }
    sys.now = d.t()?;
    let mut c = Counts::default();
    for f in c.fields_mut() {
        *f = d.u64()?;
    }
    c.max_overlap = d.f64()?;
    sys.counts = c;
    let n = d.u64()? as usize;
    if n != sys.grains.len() {
        return Err(Error::invalid(&d.what, "grain count differs from the scene"));
    }
    for k in 0..n {
        let (t, r, v, w) = (d.t()?, d.a3()?, d.a3()?, d.a3()?);
        let cell = [d.u64()? as u32, d.u64()? as u32];
        let mode = match d.u64()? {
            0 => Mode::Free,
            m => Mode::Ride(side_of(m - 1)),
        };
        let flags = d.u64()?;
        let g = Grain {
            t,
            r,
            v,
            w,
            cell,
            mode,
            contact: flags & 1 != 0,
            pressed: flags & 2 != 0,
            stamp: d.u64()?,
            last_hit: d.t()?,
        };
        let vs = d.vs()?;
        let wall_t = d.t()?;
        let wall_kind = match d.u64()? {
            k @ 0..=1 => WallKind::Impact(side_of(k)),
            2 => WallKind::Horizon,
            3 => WallKind::Release,
            5 => WallKind::Pending,
            _ => WallKind::Never,
        };
        let wall_state = d.vs()?;
        let phase = PhaseCache { tau: d.f64()?, cos: d.f64()?, sin: d.f64()?, chain: d.u64()? as u32 };
        let pair_t = d.t()?;
        let partner = d.u64()? as u32;
        let partner_stamp = d.u64()?;
        let cross_t = d.t()?;
        let cross = (d.u64()? as u8, d.i64()? as i8);
        let next = match d.u64()? {
            0 => Next::Wall,
            1 => Next::Pair,
            _ => Next::Cross(cross.0, cross.1),
        };
        sys.grains[k] = g;
        sys.preds[k] =
            Pred { vs, wall_t, wall_kind, wall_state, phase, pair_t, partner, partner_stamp, cross_t, cross, next };
    }
    sys.rebuild_queue_from_preds();
    Ok(())
}
