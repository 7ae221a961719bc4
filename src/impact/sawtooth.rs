//! Impacts with fixed walls that approach the grain at V₀ at every hit (sawtooth limit).
use super::quadratic::{earliest, first_contact};
use super::{Column, Flight, Solver, VState};
use crate::wall::{Sawtooth, Side};

#[derive(Debug, Clone)]
pub struct SawtoothSolver {
    pub wall: Sawtooth,
    col: Column,
}

impl SawtoothSolver {
    pub fn new(wall: Sawtooth, col: Column) -> Self {
        SawtoothSolver { wall, col }
    }
}

impl Solver for SawtoothSolver {
    fn period(&self) -> f64 {
        f64::INFINITY
    }
    fn column(&self) -> Column {
        self.col
    }
    fn wall_offset(&self, _tau: f64) -> f64 {
        0.0
    }
    fn wall_velocity(&self, _tau: f64) -> f64 {
        0.0
    }
    fn kick(&self, side: Side) -> f64 {
        side.normal() * self.wall.v0
    }
    fn n_pieces(&self) -> usize {
        1
    }
    fn piece_start(&self, k: usize) -> f64 {
        if k == 0 {
            0.0
        } else {
            f64::INFINITY
        }
    }
    fn piece_of(&self, _tau: f64) -> usize {
        0
    }
    fn piece_sign(&self, _k: usize) -> i8 {
        if self.col.g > 0.0 {
            -1
        } else {
            0
        }
    }
    fn accel_bound(&self) -> f64 {
        self.col.g
    }
    fn rel_accel(&self, _piece: usize, _tau: f64) -> f64 {
        -self.col.g
    }
    #[inline]
    fn flight(&self, st: &mut VState, horizon: f64) -> Flight {
        let (d, a) = (self.col.d, -self.col.g);
        let (y, u) = (st.y, st.u);
        let sb = first_contact(y + d, u, a, horizon);
        let stop = if u > 0.0 { first_contact(d - y, -u, -a, horizon) } else { None };
        let hit = earliest(sb, stop);
        match hit {
            Some((s, side)) => {
                st.t.tau += s;
                st.u = u + a * s;
                st.y = if side == Side::Bottom { -d } else { d };
                Flight::Impact { side, u_in: st.u }
            }
            None => {
                self.advance(st, horizon);
                st.y = st.y.clamp(-d, d);
                Flight::Horizon
            }
        }
    }
    fn advance(&self, st: &mut VState, dt: f64) {
        let a = -self.col.g;
        st.y += dt * (st.u + 0.5 * a * dt);
        st.u += a * dt;
        st.t.tau += dt;
    }
}
