//! Event queue: an indexed binary min-heap with exactly one entry per grain (its earliest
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
    #[inline(always)]
    fn lt(self, o: Key) -> bool {
        self.n < o.n || (self.n == o.n && self.tau < o.tau)
    }
}

#[derive(Debug, Clone)]
pub struct EventQueue {
    /// heap of grain indices
    heap: Vec<u32>,
    /// position of each grain in `heap`
    pos: Vec<u32>,
    key: Vec<Key>,
}

impl EventQueue {
    /// A queue holding grains 0..n, all at +∞.
    pub fn new(n: usize) -> Self {
        EventQueue { heap: (0..n as u32).collect(), pos: (0..n as u32).collect(), key: vec![Key::INF; n] }
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    #[inline(always)]
    fn less(&self, a: u32, b: u32) -> bool {
        let (ka, kb) = (self.key[a as usize], self.key[b as usize]);
        ka.lt(kb) || (!kb.lt(ka) && a < b)
    }

    /// The grain with the earliest event and its key.
    #[inline]
    pub fn peek(&self) -> (u32, Key) {
        let i = self.heap[0];
        (i, self.key[i as usize])
    }

    pub fn key(&self, i: u32) -> Key {
        self.key[i as usize]
    }

    /// Set grain `i`'s key and restore the heap order.
    #[inline]
    pub fn update(&mut self, i: u32, k: Key) {
        let old = self.key[i as usize];
        self.key[i as usize] = k;
        let p = self.pos[i as usize] as usize;
        if k.lt(old) {
            self.sift_up(p);
        } else {
            self.sift_down(p);
        }
    }

    #[inline]
    fn sift_up(&mut self, mut p: usize) {
        let i = self.heap[p];
        while p > 0 {
            let q = (p - 1) / 2;
            let j = self.heap[q];
            if !self.less(i, j) {
                break;
            }
            self.heap[p] = j;
            self.pos[j as usize] = p as u32;
            p = q;
        }
        self.heap[p] = i;
        self.pos[i as usize] = p as u32;
    }

    #[inline]
    fn sift_down(&mut self, mut p: usize) {
        let n = self.heap.len();
        let i = self.heap[p];
        loop {
            let mut c = 2 * p + 1;
            if c >= n {
                break;
            }
            if c + 1 < n && self.less(self.heap[c + 1], self.heap[c]) {
                c += 1;
            }
            let j = self.heap[c];
            if !self.less(j, i) {
                break;
            }
            self.heap[p] = j;
            self.pos[j as usize] = p as u32;
            p = c;
        }
        self.heap[p] = i;
        self.pos[i as usize] = p as u32;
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
