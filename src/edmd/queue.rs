//! Event queue with exactly one entry per grain (its earliest predicted event), keyed by
//! (time, grain index) so that ties pop in a fixed order whatever the internal layout.
//!
//! A calendar of K slots over one wall period ("years" of one period; without a period, of
//! unit time) lists each grain under the slot of its time; only the grains of the current slot
//! (and any earlier time) sit in a small indexed 4-ary heap. The slot of a time is a monotone
//! function of (n, τ), so every listed grain is strictly later than every grain in the heap
//! and the heap's top is the global minimum. Listing pushes a (grain, generation) record onto
//! the slot's singly linked list (records live in one pool with a free list); an update leaves
//! the old record behind, recognised as stale when its slot is reached. Keys of later years
//! stay listed in their slot until their year comes.
use crate::time::PhaseTime;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    pub n: i64,
    pub tau: f64,
}

impl Key {
    pub const INF: Key = Key { n: i64::MAX, tau: f64::INFINITY };
    #[inline(always)]
    pub fn of(t: PhaseTime) -> Key {
        Key { n: t.n, tau: t.tau }
    }
    #[inline(always)]
    pub fn time(self) -> PhaseTime {
        PhaseTime { n: self.n, tau: self.tau }
    }
}

/// One heap slot: the key is stored inline so that sifting reads contiguous memory.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    n: i64,
    tau: f64,
    i: u32,
}

impl Entry {
    #[inline(always)]
    fn lt(&self, o: &Entry) -> bool {
        self.n < o.n || (self.n == o.n && (self.tau < o.tau || (self.tau == o.tau && self.i < o.i)))
    }
}

/// 4-ary heap: half the levels of a binary heap, children in adjacent slots.
const D: usize = 4;
/// `loc` of a listed grain
const LISTED: u32 = u32::MAX - 1;
/// `loc` of a grain without event (key +∞)
const IDLE: u32 = u32::MAX;

const NIL: u32 = u32::MAX;

/// A grain listed in a slot under the generation it had then.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Record {
    grain: u32,
    generation: u32,
    next: u32,
}

/// Per-grain queue state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    key: Key,
    /// heap position, `LISTED` or `IDLE`
    loc: u32,
    /// incremented at every update: older listings are stale
    generation: u32,
}

#[derive(Debug, Clone)]
pub struct EventQueue {
    /// slots per year
    k: u32,
    /// slots per unit time
    rate: f64,
    periodic: bool,
    nodes: Vec<Node>,
    /// first record of each slot's list (`NIL`: empty)
    head: Vec<u32>,
    /// (grain, generation, next record) records, listed or free (stale ones included)
    pool: Vec<Record>,
    /// first free record
    free: u32,
    n_listed: usize,
    /// the current (year, slot): the heap holds every key up to its end
    cur: (i64, u32),
    heap: Vec<Entry>,
}

impl EventQueue {
    /// A queue holding grains 0..n, all at +∞, for times with wall period `period` (∞: none).
    pub fn new(n: usize, period: f64) -> Self {
        // a few keys per slot: about 4 slots per grain and period (the EDMD takes tens of
        // events per grain and period); the pop order does not depend on this choice
        let k = (4 * n).clamp(64, 1 << 24) as u32;
        let periodic = period.is_finite();
        let rate = if periodic { k as f64 / period } else { k as f64 };
        EventQueue {
            k,
            rate,
            periodic,
            nodes: vec![Node { key: Key::INF, loc: IDLE, generation: 0 }; n],
            head: vec![NIL; k as usize],
            pool: Vec::with_capacity(2 * n),
            free: NIL,
            n_listed: 0,
            cur: (i64::MIN, 0),
            heap: Vec::with_capacity(n),
        }
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// (year, slot) of a finite key (τ ≥ 0): monotone non-decreasing in (n, τ).
    #[inline(always)]
    fn bucket(&self, k: Key) -> (i64, u32) {
        // truncation is the floor for τ ≥ 0 (and saturates)
        if self.periodic {
            // τ < T, but τ·K/T may round up to K
            (k.n, ((k.tau * self.rate) as u32).min(self.k - 1))
        } else {
            let q = (k.tau * self.rate) as i64;
            (q / self.k as i64, (q % self.k as i64) as u32)
        }
    }

    /// The grain with the earliest event and its key (grain 0 at +∞ if none has an event).
    #[inline]
    pub fn peek(&mut self) -> (u32, Key) {
        if self.heap.is_empty() {
            if self.n_listed == 0 {
                return (0, Key::INF);
            }
            self.advance();
        }
        let e = self.heap[0];
        (e.i, Key { n: e.n, tau: e.tau })
    }

    pub fn key(&self, i: u32) -> Key {
        self.nodes[i as usize].key
    }

    /// Set grain `i`'s key.
    #[inline]
    pub fn update(&mut self, i: u32, k: Key) {
        let iu = i as usize;
        let finite = k.n != i64::MAX && k.tau.is_finite();
        let b = self.bucket(k);
        let near = finite && b <= self.cur;
        let node = &mut self.nodes[iu];
        node.key = k;
        node.generation = node.generation.wrapping_add(1);
        let at = node.loc;
        if at < LISTED {
            let e = Entry { n: k.n, tau: k.tau, i };
            if near {
                self.heap_change(at as usize, e);
                return;
            }
            self.heap_remove(at as usize);
        } else if at == LISTED {
            self.n_listed -= 1;
        }
        if near {
            self.heap_push(Entry { n: k.n, tau: k.tau, i });
        } else if finite {
            let node = &mut self.nodes[iu];
            node.loc = LISTED;
            let rec = Record { grain: i, generation: node.generation, next: self.head[b.1 as usize] };
            let r = if self.free != NIL {
                let r = self.free;
                self.free = self.pool[r as usize].next;
                self.pool[r as usize] = rec;
                r
            } else {
                self.pool.push(rec);
                (self.pool.len() - 1) as u32
            };
            self.head[b.1 as usize] = r;
            self.n_listed += 1;
        } else {
            self.nodes[iu].loc = IDLE;
        }
    }

    /// Move to the next slot holding keys of its year, and those keys into the (empty) heap.
    #[cold]
    fn advance(&mut self) {
        for _ in 0..=self.k {
            let (mut y, mut s) = self.cur;
            s += 1;
            if s == self.k || y == i64::MIN {
                s = 0;
                y = y.saturating_add(1);
            }
            self.cur = (y, s);
            self.pull(s);
            if !self.heap.is_empty() {
                return;
            }
        }
        // a year without keys: jump to the earliest listed slot
        let mut best = (i64::MAX, u32::MAX);
        for node in &self.nodes {
            if node.loc == LISTED {
                best = best.min(self.bucket(node.key));
            }
        }
        self.cur = best;
        self.pull(best.1);
    }

    /// Move the grains listed in slot `s` whose year has come into the heap; free stale
    /// records, keep those of later years.
    fn pull(&mut self, s: u32) {
        let mut r = self.head[s as usize];
        let mut kept = NIL;
        while r != NIL {
            let rec = self.pool[r as usize];
            let node = self.nodes[rec.grain as usize];
            let live = node.generation == rec.generation && node.loc == LISTED;
            let b = self.bucket(node.key);
            if live && b.1 == s && b > self.cur {
                // a later year: keep
                self.pool[r as usize].next = kept;
                kept = r;
            } else {
                if live && b.1 == s {
                    self.n_listed -= 1;
                    self.heap_push(Entry { n: node.key.n, tau: node.key.tau, i: rec.grain });
                }
                self.pool[r as usize].next = self.free;
                self.free = r;
            }
            r = rec.next;
        }
        self.head[s as usize] = kept;
    }

    #[inline]
    fn heap_push(&mut self, e: Entry) {
        self.heap.push(e);
        let p = self.heap.len() - 1;
        self.sift_up(p, e);
    }

    #[inline]
    fn heap_remove(&mut self, p: usize) {
        let last = self.heap.pop().expect("heap entry");
        if p < self.heap.len() {
            self.heap_change(p, last);
        }
    }

    /// Put `e` at heap position `p` (whose entry it replaces) and restore the order.
    #[inline]
    fn heap_change(&mut self, p: usize, e: Entry) {
        if e.lt(&self.heap[p]) {
            self.sift_up(p, e);
        } else {
            self.sift_down(p, e);
        }
    }

    #[inline]
    fn sift_up(&mut self, mut p: usize, e: Entry) {
        while p > 0 {
            let q = (p - 1) / D;
            let parent = self.heap[q];
            if !e.lt(&parent) {
                break;
            }
            self.heap[p] = parent;
            self.nodes[parent.i as usize].loc = p as u32;
            p = q;
        }
        self.heap[p] = e;
        self.nodes[e.i as usize].loc = p as u32;
    }

    #[inline]
    fn sift_down(&mut self, mut p: usize, e: Entry) {
        let n = self.heap.len();
        loop {
            let first = D * p + 1;
            if first >= n {
                break;
            }
            let last = (first + D).min(n);
            let mut c = first;
            for k in first + 1..last {
                if self.heap[k].lt(&self.heap[c]) {
                    c = k;
                }
            }
            let child = self.heap[c];
            if !child.lt(&e) {
                break;
            }
            self.heap[p] = child;
            self.nodes[child.i as usize].loc = p as u32;
            p = c;
        }
        self.heap[p] = e;
        self.nodes[e.i as usize].loc = p as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn pops_in_key_then_index_order() {
        let mut q = EventQueue::new(5, 1.0);
        let ks = [3.0, 1.0, 2.0, 1.0, 0.5];
        for (i, &t) in ks.iter().enumerate() {
            let p = PhaseTime::from_time(t, 1.0);
            q.update(i as u32, Key::of(p));
        }
        let mut order = vec![];
        for _ in 0..5 {
            let (i, _) = q.peek();
            order.push(i);
            q.update(i, Key::INF);
        }
        assert_eq!(order, vec![4, 1, 3, 2, 0]);
        assert_eq!(q.peek().1, Key::INF);
        q.update(2, Key { n: 1, tau: 0.0 });
        q.update(0, Key { n: 0, tau: 0.9 });
        assert_eq!(q.peek().0, 0);
    }

    /// Against a sorted reference: random keys (near, far, idle, ties), updates of listed and
    /// heap grains, keys earlier than the current slot, with and without a period.
    #[test]
    fn matches_a_sorted_reference() {
        for period in [0.7, f64::INFINITY] {
            let n = 40;
            let mut q = EventQueue::new(n, period);
            let mut keys = vec![Key::INF; n];
            let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
            let mut rnd = move || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x
            };
            let mut now = PhaseTime::ZERO;
            let p = if period.is_finite() { period } else { 1.0 };
            for step in 0..20_000 {
                let r = rnd();
                let i = (r % n as u64) as u32;
                let k = match (r >> 8) % 8 {
                    0 => Key::INF,
                    1 => Key::of(now), // a tie with now
                    2 => {
                        let mut t = now;
                        t.advance(p * 50.0 * ((r >> 16) % 1000) as f64 / 1000.0, period);
                        Key::of(t)
                    }
                    _ => {
                        let mut t = now;
                        t.advance(p * 0.01 * ((r >> 16) % 1000) as f64 / 1000.0, period);
                        Key::of(t)
                    }
                };
                keys[i as usize] = k;
                q.update(i, k);
                if step % 3 == 0 {
                    let (j, kj) = q.peek();
                    let best = (0..n)
                        .min_by(|&a, &b| {
                            let (ka, kb) = (keys[a], keys[b]);
                            (ka.n, ka.tau, a).partial_cmp(&(kb.n, kb.tau, b)).unwrap()
                        })
                        .unwrap();
                    if keys[best] == Key::INF {
                        assert_eq!(kj, Key::INF);
                        continue;
                    }
                    assert_eq!((j as usize, kj), (best, keys[best]), "step {step}");
                    now = kj.time();
                }
            }
        }
    }
}
