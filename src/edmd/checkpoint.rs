//! Exact binary checkpoints: every f64 as its bit pattern, so a resumed run continues bit for
//! bit. File layout ([`seal`]): magic `SBXEDMD` and the format version (one ASCII digit), the
//! payload length (u64), the payload, and a 64-bit FNV-1a checksum of everything before it.
//! Payload: the scene text, the system (grains, predictions, counters, time), then the caller's
//! own data. The queue and cell lists are rebuilt from the stored per-grain predictions; their
//! pop order depends only on (time, grain index).
use super::cells::NONE;
use super::lean::{Lean, LeanStart, MAX_LEANERS};
use super::state::{Grain, Mode, Next, Pred, WallKind};
use super::system::{Counts, System};
use crate::error::{Error, Result};
use crate::impact::{PhaseCache, Solver, VState};
use crate::time::PhaseTime;
use crate::wall::Side;
use std::io::Write;

const MAGIC: &[u8; 7] = b"SBXEDMD";
/// Format version this build writes and reads (4: the payload of 5 without length and checksum;
/// 5: time-series rows without the contrasts by strip width and the first Fourier mode; 6:
/// without enduring contacts; 7: without the stall checks' count of spin probes in a row; 8:
/// without the grains' labels).
pub const VERSION: u8 = 9;

/// 64-bit FNV-1a (Fowler, Noll, Vo; offset basis and prime of the 64-bit variant). Each step is
/// a bijection of the state for a fixed byte, so any single changed byte changes the sum.
pub fn fnv1a64(b: &[u8]) -> u64 {
    fnv1a64_on(0xcbf2_9ce4_8422_2325, b)
}

/// FNV-1a continued from state `h` over `b`: fnv1a64(a ++ b) = fnv1a64_on(fnv1a64(a), b).
pub fn fnv1a64_on(mut h: u64, b: &[u8]) -> u64 {
    for &x in b {
        h ^= x as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The bytes before a payload: magic, version, payload length.
fn header(len: usize) -> [u8; 16] {
    let mut h = [0u8; 16];
    h[..7].copy_from_slice(MAGIC);
    h[7] = b'0' + VERSION;
    h[8..].copy_from_slice(&(len as u64).to_le_bytes());
    h
}

/// Write the payload that `encode` produces, framed as [`seal`] does, to `path` atomically,
/// without the payload in memory (a checkpoint of 10⁵ grains is 35 MB): `encode` runs twice,
/// once for the length that the header states, then streaming through a 1 MB buffer with the
/// running checksum. `encode` must produce the same bytes both times.
pub fn write_streamed(path: &std::path::Path, encode: impl Fn(&mut Enc)) -> Result<()> {
    let mut count = Enc::streaming(None, 0);
    encode(&mut count);
    let (_, len, _) = count.finish();
    crate::output::write_atomic_with(path, |w| {
        let head = header(len as usize);
        w.write_all(&head)?;
        let mut e = Enc::streaming(Some(&mut *w), fnv1a64(&head));
        encode(&mut e);
        let (hash, written, err) = e.finish();
        if let Some(err) = err {
            return Err(err);
        }
        if written != len {
            return Err(std::io::Error::other(format!("checkpoint encoded {written} bytes after {len}")));
        }
        w.write_all(&hash.to_le_bytes())
    })
}

/// Frame a payload as a checkpoint file: magic, version, length, payload, checksum.
pub fn seal(payload: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(payload.len() + 24);
    f.extend_from_slice(&header(payload.len()));
    f.extend_from_slice(payload);
    let sum = fnv1a64(&f);
    f.extend_from_slice(&sum.to_le_bytes());
    f
}

/// The payload of a checkpoint file, after checking magic, version, length and checksum;
/// `what` names the file in the error.
pub fn unseal<'a>(file: &'a [u8], what: &str) -> Result<&'a [u8]> {
    let name = format!("checkpoint {what}");
    if file.len() < 8 || &file[..7] != MAGIC {
        return Err(Error::invalid(&name, "not a shallowbox EDMD checkpoint"));
    }
    if file[7] != b'0' + VERSION {
        let v = if file[7].is_ascii_digit() { (file[7] - b'0').to_string() } else { format!("byte 0x{:02x}", file[7]) };
        return Err(Error::invalid(
            &name,
            format!("format version {v}, this build reads {VERSION}; remove it and start the run again"),
        ));
    }
    let corrupt = |why: &str| Error::invalid(&name, format!("corrupt: {why}; remove it and start the run again"));
    let len = file.get(8..16).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])));
    let Some(len) = len else { return Err(corrupt("cut short in its header")) };
    let body = file.len() - 16;
    if body < 8 || len != (body - 8) as u64 {
        return Err(corrupt(&format!("{} bytes where its header says {}", file.len(), len.saturating_add(24))));
    }
    let (head, sum) = file.split_at(file.len() - 8);
    if fnv1a64(head) != u64::from_le_bytes(sum.try_into().unwrap_or([0; 8])) {
        return Err(corrupt("checksum mismatch"));
    }
    Ok(&head[16..])
}

/// Little-endian writer: into memory (`Enc::default`, the bytes in `buf`), or streamed to a
/// file through a buffer of `SPILL` bytes ([`write_streamed`]).
#[derive(Default)]
pub struct Enc<'w> {
    pub buf: Vec<u8>,
    spill: Option<Spill<'w>>,
}

/// Where a streaming [`Enc`] sends its full buffers: a writer (with the running checksum), or
/// nowhere when only the length is wanted.
struct Spill<'w> {
    w: Option<&'w mut dyn Write>,
    hash: u64,
    len: u64,
    err: Option<std::io::Error>,
}

/// Buffer of a streaming [`Enc`].
const SPILL: usize = 1 << 20;

impl<'w> Enc<'w> {
    /// A streaming writer into `w` (none: the length alone is counted), its checksum
    /// continued from `hash`.
    fn streaming(w: Option<&'w mut dyn Write>, hash: u64) -> Self {
        Enc { buf: Vec::with_capacity(SPILL + 4096), spill: Some(Spill { w, hash, len: 0, err: None }) }
    }

    /// Drain what is left: the checksum, the bytes written and the first write error.
    fn finish(mut self) -> (u64, u64, Option<std::io::Error>) {
        self.drain();
        match self.spill.take() {
            Some(sp) => (sp.hash, sp.len, sp.err),
            None => (0, self.buf.len() as u64, None),
        }
    }

    #[inline]
    fn put(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
        if self.buf.len() >= SPILL && self.spill.is_some() {
            self.drain();
        }
    }

    fn drain(&mut self) {
        if let Some(sp) = &mut self.spill {
            sp.len += self.buf.len() as u64;
            if let Some(w) = &mut sp.w {
                sp.hash = fnv1a64_on(sp.hash, &self.buf);
                if sp.err.is_none() {
                    if let Err(e) = w.write_all(&self.buf) {
                        sp.err = Some(e);
                    }
                }
            }
            self.buf.clear();
        }
    }

    pub fn u64(&mut self, x: u64) {
        self.put(&x.to_le_bytes());
    }
    pub fn i64(&mut self, x: i64) {
        self.u64(x as u64);
    }
    pub fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.put(b);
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
    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.b.len().saturating_sub(self.at)
    }
    /// Fail unless every byte was read.
    pub fn finish(&self) -> Result<()> {
        if self.remaining() == 0 {
            Ok(())
        } else {
            Err(self.bad())
        }
    }
    pub fn u64(&mut self) -> Result<u64> {
        let s = self.b.get(self.at..self.at.saturating_add(8)).ok_or_else(|| self.bad())?;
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
        let n = usize::try_from(self.u64()?).map_err(|_| self.bad())?;
        let s = self.b.get(self.at..self.at.saturating_add(n)).ok_or_else(|| self.bad())?;
        self.at += n;
        Ok(s)
    }
    pub fn t(&mut self) -> Result<PhaseTime> {
        Ok(PhaseTime { n: self.i64()?, tau: self.f64()? })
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
    e.bytes(scene_text.as_bytes());
    e.t(sys.now);
    e.u64(sys.watch.strikes as u64);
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
            Mode::Lean(k) => 3 + k as u64,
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
            WallKind::LeanEnd => 6,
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
    for &id in &sys.ids {
        e.u64(id as u64);
    }
    e.u64(sys.leans.len() as u64);
    for l in &sys.leans {
        match l {
            None => e.u64(0),
            Some(l) => {
                e.u64(1);
                let st = l.st;
                e.u64(st.r as u64);
                e.u64(side_code(st.side));
                e.t(st.t0);
                for x in [st.c0, st.p, st.off_r] {
                    e.f64(x[0]);
                    e.f64(x[1]);
                }
                e.u64(st.k as u64);
                for i in 0..st.k {
                    e.u64(st.f[i] as u64);
                    for x in [st.off_f[i], st.rho[i], st.drho[i]] {
                        e.f64(x[0]);
                        e.f64(x[1]);
                    }
                }
                e.f64(st.h);
                e.f64(st.span);
            }
        }
    }
}

/// The scene text a checkpoint file was written for (None if it is not an intact checkpoint of
/// this format).
pub fn stored_scene(file: &[u8]) -> Option<String> {
    let payload = unseal(file, "").ok()?;
    let mut d = Dec::new(payload, "");
    d.bytes().ok().map(|t| String::from_utf8_lossy(t).into_owned())
}

/// Restore a system serialised by [`encode`] (the payload [`unseal`] returns) into `sys`, built
/// from the same scene. `accept` sees the scene text the checkpoint was written for first, and
/// refuses a scene the run cannot continue under by returning the error.
pub fn decode<S: Solver>(sys: &mut System<S>, d: &mut Dec, accept: impl FnOnce(&str) -> Result<()>) -> Result<()> {
    let text = d.bytes()?;
    let text = std::str::from_utf8(text)
        .map_err(|_| Error::invalid(&d.what, "unreadable scene text; start over with --fresh"))?;
    accept(text)?;
    sys.now = d.t()?;
    // the stall checks start a new window at the restored time, with the spin probes found
    // positive in a row before it
    sys.restart_checks();
    let strikes = d.u64()?;
    sys.watch.strikes = u32::try_from(strikes).map_err(|_| d.bad())?;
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
    let (nx, ny) = (sys.cells.nx, sys.cells.ny);
    for k in 0..n {
        let (t, r, v, w) = (d.t()?, d.a3()?, d.a3()?, d.a3()?);
        let cell = [d.u64()? as u32, d.u64()? as u32];
        let mode = match d.u64()? {
            0 => Mode::Free,
            m @ 1..=2 => Mode::Ride(side_of(m - 1)),
            m => Mode::Lean((m - 3) as u32),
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
            6 => WallKind::LeanEnd,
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
        // a checkpoint whose checksum holds can still be of another layout or made by hand:
        // what indexes the state is checked, so that no such file can panic the run
        if cell[0] as usize >= nx || cell[1] as usize >= ny {
            return Err(Error::invalid(
                &d.what,
                format!(
                    "grain {k} in cell ({}, {}) outside the {nx} × {ny} cells; start over with --fresh",
                    cell[0], cell[1]
                ),
            ));
        }
        if partner != NONE && partner as usize >= n || cross.0 > 1 || !(cross.1 == 1 || cross.1 == -1) {
            return Err(Error::invalid(
                &d.what,
                format!("grain {k}: a prediction names no grain or cell face; start over with --fresh"),
            ));
        }
        if !g.r.iter().chain(&g.v).chain(&g.w).all(|x| x.is_finite()) {
            return Err(Error::invalid(
                &d.what,
                format!("grain {k}: a position, velocity or spin is not finite; start over with --fresh"),
            ));
        }
        sys.grains[k] = g;
        sys.preds[k] =
            Pred { vs, wall_t, wall_kind, wall_state, phase, pair_t, partner, partner_stamp, cross_t, cross, next };
    }
    // the labels: each of 0..n once
    let mut seen = vec![false; n];
    for k in 0..n {
        let id = d.u64()?;
        if id >= n as u64 || std::mem::replace(&mut seen[id as usize], true) {
            return Err(Error::invalid(
                &d.what,
                format!("grain {k}: its label is out of range or taken twice; start over with --fresh"),
            ));
        }
        sys.ids[k] = id as u32;
    }
    let nl = d.u64()? as usize;
    if nl > n {
        return Err(Error::invalid(&d.what, "more enduring contacts than grains"));
    }
    sys.leans = Vec::with_capacity(nl);
    for _ in 0..nl {
        if d.u64()? == 0 {
            sys.leans.push(None);
            continue;
        }
        let (r, side, t0) = (d.u64()? as u32, side_of(d.u64()?), d.t()?);
        let mut a = [[0.0; 2]; 3];
        for x in a.iter_mut() {
            *x = [d.f64()?, d.f64()?];
        }
        let k = d.u64()? as usize;
        if k == 0 || k > MAX_LEANERS {
            return Err(Error::invalid(&d.what, "an enduring contact with no or too many leaning grains"));
        }
        let (mut f, mut off_f, mut rho, mut drho) =
            ([0u32; MAX_LEANERS], [[0.0; 2]; MAX_LEANERS], [[0.0; 2]; MAX_LEANERS], [[0.0; 2]; MAX_LEANERS]);
        for i in 0..k {
            f[i] = d.u64()? as u32;
            off_f[i] = [d.f64()?, d.f64()?];
            rho[i] = [d.f64()?, d.f64()?];
            drho[i] = [d.f64()?, d.f64()?];
        }
        let (h, span) = (d.f64()?, d.f64()?);
        if f[..k].iter().any(|&g| g as usize >= n) || r as usize >= n || !(h > 0.0) {
            return Err(Error::invalid(&d.what, "an enduring contact names no grain"));
        }
        let st = LeanStart { r, side, k, f, t0, c0: a[0], p: a[1], off_r: a[2], off_f, rho, drho, h, span };
        sys.leans.push(Some(Lean::integrate(&sys.solver, &st, sys.d())));
    }
    sys.n_lean = sys.leans.iter().flatten().count();
    for g in &sys.grains {
        if let Mode::Lean(k) = g.mode {
            if sys.leans.get(k as usize).is_none_or(|l| l.is_none()) {
                return Err(Error::invalid(&d.what, "a grain leans in an empty slot"));
            }
        }
    }
    sys.rebuild_queue_from_preds();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_reference_values() {
        // published test vectors of 64-bit FNV-1a
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn streamed_checkpoint_is_the_sealed_payload() {
        // 2.4 MB, so that the 1 MB buffer is drained twice, then a tail
        let words: Vec<u64> = (0..300_001u64).map(|i| i.wrapping_mul(0x9e37_79b9_7f4a_7c15)).collect();
        let payload: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let p = std::env::temp_dir().join(format!("shallowbox_streamed_{}", std::process::id()));
        write_streamed(&p, |e| words.iter().for_each(|&w| e.u64(w))).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), seal(&payload));
        // an encoder that does not repeat itself is refused, and leaves the file as it was
        let calls = std::cell::Cell::new(0u64);
        let r = write_streamed(&p, |e| {
            calls.set(calls.get() + 1);
            (0..calls.get()).for_each(|w| e.u64(w));
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), seal(&payload));
        let _ = std::fs::remove_file(&p);
    }

    /// A payload that passes its checksum but names a cell, a grain or a face that does not
    /// exist, or holds a non-finite position, is refused in one line (a cell index of 10⁶
    /// panicked the cell lists).
    #[test]
    fn a_checkpoint_naming_what_does_not_exist_is_refused() {
        use crate::impact::SineSolver;
        // two grains between static walls, 10σ × 10σ
        let (sys, _) = super::super::lean::tests::shallow(
            &[[2.0, 2.0, 0.0], [5.0, 5.0, 0.1]],
            &[[0.3, 0.1, 0.2], [-0.2, 0.0, -0.1]],
        );
        let load = |from: &System<SineSolver>| {
            let mut e = Enc::default();
            encode(from, "scene", &mut e);
            let mut to = sys.clone();
            decode(&mut to, &mut Dec::new(&e.buf, "ck"), |_| Ok(())).map(|_| to)
        };
        let back = load(&sys).unwrap();
        assert_eq!(back.grains, sys.grains);
        let mut bad = sys.clone();
        bad.grains[0].cell[0] = 1_000_000;
        assert!(load(&bad).unwrap_err().to_string().contains("grain 0 in cell (1000000, "));
        let mut bad = sys.clone();
        bad.preds[1].partner = 7;
        assert!(load(&bad).unwrap_err().to_string().contains("grain 1: a prediction names no grain"));
        let mut bad = sys.clone();
        bad.preds[1].cross = (2, 1);
        assert!(load(&bad).unwrap_err().to_string().contains("cell face"));
        let mut bad = sys.clone();
        bad.grains[0].r[1] = f64::NAN;
        assert!(load(&bad).unwrap_err().to_string().contains("grain 0: a position, velocity or spin is not finite"));
    }

    #[test]
    fn every_flipped_byte_and_every_cut_is_refused() {
        let payload: Vec<u8> = (0..200u32).map(|i| (i * 37 % 251) as u8).collect();
        let f = seal(&payload);
        assert_eq!(unseal(&f, "x").unwrap(), &payload[..]);
        for i in 0..f.len() {
            let mut g = f.clone();
            g[i] ^= 0x01;
            assert!(unseal(&g, "x").is_err(), "flip at {i} accepted");
        }
        for n in 0..f.len() {
            assert!(unseal(&f[..n], "x").is_err(), "cut at {n} accepted");
        }
    }
}
