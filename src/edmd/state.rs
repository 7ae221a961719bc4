//! Per-grain state (particle-local time) and per-grain predictions.
use crate::impact::{PhaseCache, VState};
use crate::time::PhaseTime;
use crate::wall::Side;

/// How the grain moves vertically between events.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Free flight under gravity (lab parabola).
    Free,
    /// Riding a wall after its chatter collapsed (centre at ±d in the wall frame). Horizontal
    /// velocity and spin are frozen while riding: the friction of the chatter is applied
    /// impact by impact up to the last resolved rebound, none after.
    Ride(Side),
    /// In an enduring contact (`lean::Lean`, its slot here): a free grain sliding on a riding
    /// one, or the riding one it slides on.
    Lean(u32),
}

/// A grain at its own time `t`: centre r (x, y in the frame of its cell: shifted by ±L when
/// it crosses a periodic seam; z lab, above the box's mid-plane), velocity v (lab), spin w.
/// The fields a pair prediction reads (t, r, v) share the first cache line.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct Grain {
    pub t: PhaseTime,
    pub r: [f64; 3],
    pub v: [f64; 3],
    pub w: [f64; 3],
    pub cell: [u32; 2],
    pub mode: Mode,
    /// a pair contact (collision or pressed-contact valve) since the grain last left a wall
    /// faster than the settling speed: it is in a contact network, not a lone chatter series
    /// (wall settling rule, `System::settles`)
    pub contact: bool,
    /// its last pair contact was the pressed-contact valve's kick off a riding grain
    pub pressed: bool,
    /// incremented whenever the trajectory changes (lazy invalidation of partners' events)
    pub stamp: u64,
    /// time of its last collision for the TC model: pair collisions, and wall impacts too when
    /// `Config::tc_walls` is set
    pub last_hit: PhaseTime,
}

impl Grain {
    /// Horizontal centre (cell frame) `s` after the grain's own time: its horizontal motion is
    /// linear, free or riding.
    #[inline(always)]
    pub fn xy_after(&self, s: f64) -> [f64; 2] {
        [self.r[0] + self.v[0] * s, self.r[1] + self.v[1] * s]
    }
}

/// The wall-side event a grain has pending.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WallKind {
    Impact(Side),
    /// No impact within the search window: re-check from the cached state.
    Horizon,
    /// A riding grain is let go by the wall.
    Release,
    /// Riding for good (the wall never lets go): no wall event.
    Never,
    /// Free flight not computed yet: `wall_t` is a lower bound on its end.
    Pending,
    /// The end of the grain's enduring contact's track (`lean::LeanEnd`).
    LeanEnd,
}

/// Which of its predictions sits in the queue for the grain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    Wall,
    Pair,
    /// Cell crossing: axis 0 (x) or 1 (y), direction +1 or −1.
    Cross(u8, i8),
}

/// Cached predictions of one grain (valid while its stamp is unchanged).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pred {
    /// vertical state in the wall frame, at its own time (≥ the grain's `t`)
    pub vs: VState,
    pub wall_t: PhaseTime,
    pub wall_kind: WallKind,
    /// vertical state at `wall_t` (on the wall for an impact, with u = incoming velocity)
    pub wall_state: VState,
    /// sin/cos of the phase at `wall_state` as the solver left them (the next flight from that
    /// impact reuses them exactly as `map::Bouncer` does)
    pub phase: PhaseCache,
    pub pair_t: PhaseTime,
    /// partner, or `NONE` for a re-check of an undecided search
    pub partner: u32,
    pub partner_stamp: u64,
    pub cross_t: PhaseTime,
    pub cross: (u8, i8),
    pub next: Next,
}

pub const NEVER: PhaseTime = PhaseTime::NEVER;
