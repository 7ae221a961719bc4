//! 2D cell grid in x, y (cells ≥ σ wide, at least 3 per side). With 1σ < h < 2σ no grain can
//! sit above another, so columns over the whole height suffice: a grain can only touch grains
//! in its own or the 8 surrounding columns. Membership is an intrusive doubly linked list.
pub const NONE: u32 = u32::MAX;

/// The periodic image of a separation `d` along a side of length `l` nearest to 0, for
/// |d| < 1.5 l (positions in their cells' frames differ by less than that).
#[inline]
pub fn min_image(d: f64, l: f64) -> f64 {
    if d > 0.5 * l {
        d - l
    } else if d < -0.5 * l {
        d + l
    } else {
        d
    }
}

#[derive(Debug, Clone)]
pub struct Cells {
    pub nx: usize,
    pub ny: usize,
    /// cell widths (σ)
    pub wx: f64,
    pub wy: f64,
    pub lx: f64,
    pub ly: f64,
    head: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
}

impl Cells {
    /// Grid of the largest number of cells ≥ σ wide (at least 3 per side) for `n` grains.
    pub fn new(lx: f64, ly: f64, n: usize) -> Self {
        let nx = (lx.floor() as usize).max(3);
        let ny = (ly.floor() as usize).max(3);
        assert!(lx / nx as f64 >= 1.0 && ly / ny as f64 >= 1.0, "box too small for cells");
        Cells {
            nx,
            ny,
            wx: lx / nx as f64,
            wy: ly / ny as f64,
            lx,
            ly,
            head: vec![NONE; nx * ny],
            next: vec![NONE; n],
            prev: vec![NONE; n],
        }
    }

    /// Cell coordinates of a point inside the box [0, lx) × [0, ly).
    #[inline]
    pub fn coords_of(&self, x: f64, y: f64) -> (u32, u32) {
        let cx = ((x / self.wx).floor() as i64).clamp(0, self.nx as i64 - 1);
        let cy = ((y / self.wy).floor() as i64).clamp(0, self.ny as i64 - 1);
        (cx as u32, cy as u32)
    }

    #[inline]
    pub fn index(&self, cx: u32, cy: u32) -> u32 {
        cy * self.nx as u32 + cx
    }

    #[inline]
    pub fn head(&self, c: u32) -> u32 {
        self.head[c as usize]
    }

    #[inline]
    pub fn next(&self, i: u32) -> u32 {
        self.next[i as usize]
    }

    /// The successor of every grain in its cell's list (`NONE` at the end).
    #[inline]
    pub fn links(&self) -> &[u32] {
        &self.next
    }

    #[inline]
    pub fn insert(&mut self, i: u32, c: u32) {
        let h = self.head[c as usize];
        self.next[i as usize] = h;
        self.prev[i as usize] = NONE;
        if h != NONE {
            self.prev[h as usize] = i;
        }
        self.head[c as usize] = i;
    }

    #[inline]
    pub fn remove(&mut self, i: u32, c: u32) {
        let (p, n) = (self.prev[i as usize], self.next[i as usize]);
        if p != NONE {
            self.next[p as usize] = n;
        } else {
            self.head[c as usize] = n;
        }
        if n != NONE {
            self.prev[n as usize] = p;
        }
    }

    /// The 3 × 3 cells around cell (cx, cy), periodic, row by row (dy = −1, 0, 1 outer).
    pub fn around(&self, cx: u32, cy: u32) -> [u32; 9] {
        let mut c = [0u32; 9];
        for (k, (oy, ox)) in (-1i64..=1).flat_map(|oy| (-1i64..=1).map(move |ox| (oy, ox))).enumerate() {
            let ux = (cx as i64 + ox).rem_euclid(self.nx as i64) as u32;
            let uy = (cy as i64 + oy).rem_euclid(self.ny as i64) as u32;
            c[k] = self.index(ux, uy);
        }
        c
    }

    /// Members of cell `c` (in list order).
    pub fn members(&self, c: u32) -> Vec<u32> {
        let mut v = vec![];
        let mut j = self.head[c as usize];
        while j != NONE {
            v.push(j);
            j = self.next[j as usize];
        }
        v
    }
}
