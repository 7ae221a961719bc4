//! Event queue: an indexed 4-ary min-heap with exactly one entry per grain (its earliest
//! predicted event), keyed by (time, grain index) so that ties pop in a fixed order whatever
//! the heap's layout. O(log N) update of a grain's key.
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

#[derive(Debug, Clone)]
pub struct EventQueue {
    heap: Vec<Entry>,
    /// position of each grain in `heap`
    pos: Vec<u32>,
}

impl EventQueue {
    /// A queue holding grains 0..n, all at +∞.
    pub fn new(n: usize) -> Self {
        EventQueue {
            heap: (0..n as u32).map(|i| Entry { n: Key::INF.n, tau: Key::INF.tau, i }).collect(),
            pos: (0..n as u32).collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// The grain with the earliest event and its key.
    #[inline]
    pub fn peek(&self) -> (u32, Key) {
        let e = self.heap[0];
        (e.i, Key { n: e.n, tau: e.tau })
    }

    pub fn key(&self, i: u32) -> Key {
        let e = self.heap[self.pos[i as usize] as usize];
        Key { n: e.n, tau: e.tau }
    }

    /// Set grain `i`'s key and restore the heap order.
    #[inline]
    pub fn update(&mut self, i: u32, k: Key) {
        let p = self.pos[i as usize] as usize;
        let e = Entry { n: k.n, tau: k.tau, i };
        let up = e.lt(&self.heap[p]);
        if up {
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
            self.pos[parent.i as usize] = p as u32;
            p = q;
        }
        self.heap[p] = e;
        self.pos[e.i as usize] = p as u32;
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
            self.pos[child.i as usize] = p as u32;
            p = c;
        }
        self.heap[p] = e;
        self.pos[e.i as usize] = p as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn pops_in_key_then_index_order() {
        let mut q = EventQueue::new(5);
        let ks = [3.0, 1.0, 2.0, 1.0, 0.5];
        for (i, &t) in ks.iter().enumerate() {
            q.update(i as u32, Key { n: 0, tau: t });
        }
        let mut order = vec![];
        for _ in 0..5 {
            let (i, _) = q.peek();
            order.push(i);
            q.update(i, Key::INF);
        }
        assert_eq!(order, vec![4, 1, 3, 2, 0]);
        q.update(2, Key { n: 1, tau: 0.0 });
        q.update(0, Key { n: 0, tau: 9.0 });
        assert_eq!(q.peek().0, 0);
    }
}
