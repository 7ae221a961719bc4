//! Impacts under the piecewise-parabolic drive: on each arc y″ is constant, so each wall's gap is
//! a quadratic in time and its first root is closed-form.
use super::quadratic::first_wall_contact;
use super::{next_piece, step_within, Column, Flight, FlightStart, LabParabola, Solver, VState};
use crate::wall::{Parabolic, Side, WallMotion};

#[derive(Debug, Clone)]
pub struct ParabolicSolver {
    pub wall: Parabolic,
    col: Column,
    /// y″ = −g − Aα″ on each arc.
    rel: [f64; 4],
    bounds: [f64; 5],
    /// max |y″| over the arcs
    bound: f64,
}

impl ParabolicSolver {
    pub fn new(wall: Parabolic, col: Column) -> Self {
        let rel = std::array::from_fn(|k| -col.g - wall.arc_accel(k));
        let bound = rel.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        ParabolicSolver { wall, col, rel, bounds: *wall.bounds(), bound }
    }

    /// The rest of a flight that has reached its second period start (`st` there, `left` of
    /// the horizon remaining; `start`: the flight's start, in period `n0`): the arcs, with the
    /// lab-frame parabola at every period start. Out of `flight`'s loop, which stays that of
    /// the short flights. `WALLS`: as in [`Self::arcs`].
    #[cold]
    #[inline(never)]
    fn long_flight<const WALLS: bool>(&self, st: &mut VState, left: f64, start: FlightStart, n0: i64) -> Flight {
        let lab = LabParabola::of(self, &start);
        lab.place(self, st, st.t.n - n0, self.lim::<WALLS>());
        if left <= 0.0 {
            return Flight::Horizon;
        }
        self.arcs::<WALLS>(st, left, n0, Some(&lab)).unwrap_or(Flight::Horizon)
    }

    /// How far y may go: the gap's half-width in a flight between the walls, unbounded in a
    /// free flight.
    #[inline(always)]
    fn lim<const WALLS: bool>(&self) -> f64 {
        if WALLS {
            self.col.d
        } else {
            f64::INFINITY
        }
    }

    /// A flight arc by arc over `left`, from period `n0`, to the first impact (`WALLS`), or
    /// free, the walls ignored (`advance`). With `lab`, from the second period start on the
    /// state is that lab-frame parabola at every period start; without, `Err` with the horizon
    /// left at the flight's second period start, for `long_flight` to go on from.
    #[inline(always)]
    fn arcs<const WALLS: bool>(
        &self,
        st: &mut VState,
        mut left: f64,
        n0: i64,
        lab: Option<&LabParabola>,
    ) -> Result<Flight, f64> {
        let d = self.lim::<WALLS>();
        loop {
            let k = st.piece;
            let a = self.rel[k];
            let end = self.bounds[k + 1];
            let span = (end - st.t.tau).max(0.0);
            let s_max = if span < left { span } else { left };
            let (y, u) = (st.y, st.u);
            if WALLS {
                if let Some((s, side)) = first_wall_contact(y, u, a, d, s_max) {
                    let u_in = u + a * s;
                    st.y = if side == Side::Bottom { -d } else { d };
                    st.u = u_in;
                    if s >= span {
                        next_piece(self, st);
                    } else {
                        step_within(self, st, s);
                    }
                    return Ok(Flight::Impact { side, u_in });
                }
            }
            st.y = (y + s_max * (u + 0.5 * a * s_max)).clamp(-d, d);
            st.u = u + a * s_max;
            if s_max >= span {
                next_piece(self, st);
                left -= span;
                if k == 3 && st.t.n - n0 >= 2 {
                    match lab {
                        Some(lab) => lab.place(self, st, st.t.n - n0, d),
                        None => return Err(left),
                    }
                }
                if left <= 0.0 {
                    return Ok(Flight::Horizon);
                }
            } else {
                step_within(self, st, s_max);
                return Ok(Flight::Horizon);
            }
        }
    }
}

impl Solver for ParabolicSolver {
    fn period(&self) -> f64 {
        self.bounds[4]
    }
    /// Under gravity too: the arcs' rounded ends and accelerations do not add up to −gT over a
    /// period (by up to ~10⁻¹⁰ in velocity at β near 0 or 1), so a state carried from window to
    /// window drifts, while the sine solver's, the closed form of each step, moves by round-off
    /// only.
    fn windows_on_lab_parabola(&self) -> bool {
        self.period().is_finite()
    }
    fn column(&self) -> Column {
        self.col
    }
    fn wall_offset(&self, tau: f64) -> f64 {
        self.wall.offset(tau)
    }
    fn wall_velocity(&self, tau: f64) -> f64 {
        self.wall.velocity(tau)
    }
    fn kick(&self, _side: Side) -> f64 {
        0.0
    }
    fn n_pieces(&self) -> usize {
        4
    }
    fn piece_start(&self, k: usize) -> f64 {
        self.bounds[k]
    }
    fn piece_of(&self, tau: f64) -> usize {
        self.wall.arc_of(tau)
    }
    fn piece_sign(&self, k: usize) -> i8 {
        let a = self.rel[k];
        if a > 0.0 {
            1
        } else if a < 0.0 {
            -1
        } else {
            0
        }
    }
    fn accel_bound(&self) -> f64 {
        self.bound
    }
    fn rel_accel(&self, piece: usize, _tau: f64) -> f64 {
        self.rel[piece]
    }

    #[inline]
    fn flight(&self, st: &mut VState, horizon: f64) -> Flight {
        let (start, n0) = (FlightStart::of(st), st.t.n);
        match self.arcs::<true>(st, horizon, n0, None) {
            Ok(f) => f,
            Err(left) => self.long_flight::<true>(st, left, start, n0),
        }
    }

    fn advance(&self, st: &mut VState, dt: f64) {
        let (start, n0) = (FlightStart::of(st), st.t.n);
        if let Err(left) = self.arcs::<false>(st, dt, n0, None) {
            self.long_flight::<false>(st, left, start, n0);
        }
    }
}
