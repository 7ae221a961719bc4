//! Reading a start state from an extended-XYZ frame (`[grains] from`): the format
//! [`super::run::xyz_frame`] writes (and OVITO reads and writes): a count line, a comment line
//! with `Lattice="…"` and `Properties=…`, then one line per grain with at least `pos:R:3`,
//! `velo:R:3` and `omega:R:3` columns (names and order from `Properties`).
//!
//! Positions are lab positions; the frame is taken as the state at t = 0 of the scene that reads
//! it, so its z must lie inside that scene's gap at t = 0 (frames the EDMD writes at whole
//! periods, phase 0, fit any drive of the same amplitude and height: every profile starts at its
//! top, α(0) = 1).
use super::cells::{min_image, Cells, NONE};
use crate::error::{short, Error, Result};
use std::path::Path;

/// Positions, velocities and spins of the grains of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameState {
    pub r: Vec<[f64; 3]>,
    pub v: Vec<[f64; 3]>,
    pub w: Vec<[f64; 3]>,
}

/// Overlaps below this (σ) are round-off of touching grains, not overlaps.
const TOUCH_TOL: f64 = 1e-9;

/// Largest speed (√(gσ)) and spin (√(g/σ)) of a grain read from a frame: ten times the bound
/// on the scene's `init_speed` and `init_spin`, as `--v0` is ten times ζ's.
const MAX_FRAME_SPEED: f64 = 1e4;

/// Read the frame in `path` for a box `lx` × `ly` whose grain centres move in [−d, d] + `off0`
/// at t = 0, expecting `n` grains; every defect is one error naming the file, the line and the
/// allowed range.
pub fn read_frame(path: &Path, lx: f64, ly: f64, d: f64, off0: f64, n: usize) -> Result<FrameState> {
    let name = path.display().to_string();
    let text = crate::output::read_regular(path).map_err(|e| Error::invalid("grains.from", e.to_string()))?;
    parse_frame(&text, &name, lx, ly, d, off0, n)
}

/// [`read_frame`] on the text of a frame; `name` names it in errors.
pub fn parse_frame(text: &str, name: &str, lx: f64, ly: f64, d: f64, off0: f64, n: usize) -> Result<FrameState> {
    let bad = |line: usize, msg: String| Error::invalid("grains.from", format!("{name}, line {line}: {msg}"));
    let mut lines = text.lines();
    let count_line = lines.next().ok_or_else(|| bad(1, "empty file, not an extended-XYZ frame".into()))?;
    let count: usize =
        count_line.trim().parse().map_err(|_| bad(1, format!("`{}` is not a grain count", count_line.trim())))?;
    if count != n {
        return Err(bad(1, format!("the frame holds {count} grains, the scene's grains.n is {n}")));
    }
    let comment = lines.next().ok_or_else(|| bad(2, "missing comment line (Lattice, Properties)".into()))?;
    check_lattice(comment, lx, ly).map_err(|m| bad(2, m))?;
    let cols = columns(comment).map_err(|m| bad(2, m))?;
    let mut st = FrameState { r: Vec::with_capacity(n), v: Vec::with_capacity(n), w: Vec::with_capacity(n) };
    let mut fields: Vec<&str> = Vec::with_capacity(cols.width);
    // the `id` column, when the frame has one (OVITO's particle identifier)
    let mut ids: Vec<u64> = Vec::new();
    for k in 0..n {
        let ln = k + 3;
        let line = lines.next().ok_or_else(|| bad(ln, format!("the file ends after {k} of {n} grains")))?;
        fields.clear();
        fields.extend(line.split_whitespace());
        if fields.len() != cols.width {
            return Err(bad(ln, format!("{} columns, Properties declares {}", fields.len(), cols.width)));
        }
        let num = |j: usize| -> Result<f64> {
            fields[j]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(ln, format!("column {}: `{}` is not a finite number", j + 1, fields[j])))
        };
        let v3 = |j: usize| -> Result<[f64; 3]> { Ok([num(j)?, num(j + 1)?, num(j + 2)?]) };
        let (mut r, v, w) = (v3(cols.pos)?, v3(cols.velo)?, v3(cols.omega)?);
        for (what, x, unit) in [("speed |velo|", v, "√(gσ)"), ("spin |omega|", w, "√(g/σ)")] {
            let m = x[0].hypot(x[1]).hypot(x[2]);
            if !(m <= MAX_FRAME_SPEED) {
                return Err(bad(
                    ln,
                    format!(
                        "grain {}: {what} = {} {unit}, allowed [0, 1e4] (ten times the scene's init_speed bound)",
                        k + 1,
                        short(m)
                    ),
                ));
            }
        }
        if let Some(j) = cols.radius {
            let rad = num(j)?;
            if (rad - 0.5).abs() > 1e-12 {
                return Err(bad(ln, format!("radius {}: the EDMD's grains have radius 0.5σ", short(rad))));
            }
        }
        for (ax, len) in [(0usize, lx), (1, ly)] {
            if !(r[ax] >= 0.0 && r[ax] <= len) {
                return Err(bad(
                    ln,
                    format!("grain {} at {} = {}: outside the box [0, {len}]σ", k + 1, ["x", "y"][ax], short(r[ax])),
                ));
            }
            if r[ax] == len {
                r[ax] = 0.0;
            }
        }
        let z = r[2] - off0;
        if !(z.abs() <= d + TOUCH_TOL) {
            return Err(bad(
                ln,
                format!(
                    "grain {} at z = {}: outside the gap [{}, {}]σ at t = 0 (grain centres move in ±{d}σ about \
                     the wall offset {off0}σ)",
                    k + 1,
                    short(r[2]),
                    off0 - d,
                    off0 + d
                ),
            ));
        }
        r[2] = off0 + z.clamp(-d, d);
        if let Some(j) = cols.id {
            // (a malformed id only forgoes the ordering by id, below)
            ids.push(fields[j].parse().unwrap_or(0));
        }
        st.r.push(r);
        st.v.push(v);
        st.w.push(w);
    }
    if let Some((ln, extra)) = lines.enumerate().find(|(_, l)| !l.trim().is_empty()) {
        return Err(bad(
            n + 3 + ln,
            format!(
                "`{}…`: more lines than the {n} grains (one frame per file)",
                extra.chars().take(20).collect::<String>()
            ),
        ));
    }
    if let Some((a, b, dist)) = first_overlap(&st.r, lx, ly) {
        return Err(bad(b + 3, format!("grains {} and {} overlap (centre distance {dist:.12}σ < 1σ)", a + 1, b + 1)));
    }
    // ids 1..N (each once, as the EDMD writes them and OVITO keeps them): grain k is the one
    // with id k + 1, whatever the line order; any other ids leave the grains in line order
    let mut at = vec![usize::MAX; n];
    let by_id = ids.len() == n
        && ids.iter().enumerate().all(|(line, &id)| {
            (1..=n as u64).contains(&id) && std::mem::replace(&mut at[id as usize - 1], line) == usize::MAX
        });
    if by_id {
        st = FrameState {
            r: at.iter().map(|&l| st.r[l]).collect(),
            v: at.iter().map(|&l| st.v[l]).collect(),
            w: at.iter().map(|&l| st.w[l]).collect(),
        };
    }
    Ok(st)
}

/// `Lattice="lx 0 0 0 ly 0 0 0 hz"` must match the scene's box in x and y.
fn check_lattice(comment: &str, lx: f64, ly: f64) -> std::result::Result<(), String> {
    let lat = quoted(comment, "Lattice").ok_or("no Lattice=\"…\" (the periodic box) in the comment line")?;
    let m: Vec<f64> = lat.split_whitespace().map(|s| s.parse::<f64>().unwrap_or(f64::NAN)).collect();
    if m.len() != 9 || m.iter().any(|x| !x.is_finite()) {
        return Err(format!("Lattice=\"{lat}\" is not nine numbers"));
    }
    if m[1] != 0.0 || m[2] != 0.0 || m[3] != 0.0 || m[5] != 0.0 || m[6] != 0.0 || m[7] != 0.0 {
        return Err(format!("Lattice=\"{lat}\" is not an orthogonal box"));
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    if !close(m[0], lx) || !close(m[4], ly) {
        return Err(format!("the frame's box is {} × {}σ, the scene's box.lx × box.ly is {lx} × {ly}σ", m[0], m[4]));
    }
    Ok(())
}

/// The value of `key="…"` (or `key=value` up to white space) in an extended-XYZ comment line.
fn quoted<'a>(comment: &'a str, key: &str) -> Option<&'a str> {
    let mut at = 0;
    while let Some(i) = comment[at..].find(key) {
        let s = at + i;
        let before_ok = s == 0 || comment.as_bytes()[s - 1].is_ascii_whitespace();
        let rest = &comment[s + key.len()..];
        if before_ok {
            if let Some(rest) = rest.strip_prefix('=') {
                return match rest.strip_prefix('"') {
                    Some(q) => q.find('"').map(|e| &q[..e]),
                    None => Some(rest.split_whitespace().next().unwrap_or("")),
                };
            }
        }
        at = s + key.len();
    }
    None
}

struct Columns {
    width: usize,
    pos: usize,
    velo: usize,
    omega: usize,
    radius: Option<usize>,
    id: Option<usize>,
}

/// Column positions from `Properties=name:type:count:…`.
fn columns(comment: &str) -> std::result::Result<Columns, String> {
    let p = quoted(comment, "Properties").ok_or("no Properties=… (the column list) in the comment line")?;
    let parts: Vec<&str> = p.split(':').collect();
    if !parts.len().is_multiple_of(3) || parts.is_empty() {
        return Err(format!("Properties={p} is not a list of name:type:count"));
    }
    let (mut width, mut pos, mut velo, mut omega, mut radius, mut id) = (0usize, None, None, None, None, None);
    for c in parts.chunks(3) {
        let count: usize = c[2].parse().map_err(|_| format!("Properties={p}: `{}` is not a column count", c[2]))?;
        let real3 = c[1] == "R" && count == 3;
        match c[0] {
            "pos" if real3 => pos = Some(width),
            "velo" if real3 => velo = Some(width),
            "omega" if real3 => omega = Some(width),
            "radius" if c[1] == "R" && count == 1 => radius = Some(width),
            "id" if c[1] == "I" && count == 1 => id = Some(width),
            "pos" | "velo" | "omega" | "radius" => {
                return Err(format!(
                    "Properties={p}: column `{}` should be of type R with {} values",
                    c[0],
                    if c[0] == "radius" { 1 } else { 3 }
                ))
            }
            _ => {}
        }
        width += count;
    }
    let need = |c: Option<usize>, what: &str| {
        c.ok_or(format!("Properties={p} has no `{what}:R:3` column (needed: pos, velo, omega)"))
    };
    Ok(Columns { width, pos: need(pos, "pos")?, velo: need(velo, "velo")?, omega: need(omega, "omega")?, radius, id })
}

/// The first pair (by the second grain's index) closer than 1 − `TOUCH_TOL`, by cells.
fn first_overlap(r: &[[f64; 3]], lx: f64, ly: f64) -> Option<(usize, usize, f64)> {
    let n = r.len();
    let mut cells = Cells::new(lx, ly, n);
    for (b, p) in r.iter().enumerate() {
        let (cx, cy) = cells.coords_of(p[0], p[1]);
        for c in cells.around(cx, cy) {
            let mut j = cells.head(c);
            while j != NONE {
                let a = j as usize;
                let dx = min_image(p[0] - r[a][0], lx);
                let dy = min_image(p[1] - r[a][1], ly);
                let dz = p[2] - r[a][2];
                let dist = (dx * dx + dy * dy + dz * dz).sqrt();
                if dist < 1.0 - TOUCH_TOL {
                    return Some((a, b, dist));
                }
                j = cells.next(j);
            }
        }
        let c = cells.index(cx, cy);
        cells.insert(b as u32, c);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "Lattice=\"10 0.0 0.0 0.0 5 0.0 0.0 0.0 2.4\" Origin=\"0 0 -1.2\" \
                        Properties=species:S:1:pos:R:3:velo:R:3:omega:R:3:radius:R:1 Time=3 pbc=\"T T F\"";

    fn frame(lines: &[&str]) -> String {
        format!("{}\n{HEAD}\n{}\n", lines.len(), lines.join("\n"))
    }

    fn err(text: &str, n: usize) -> String {
        // box 10 × 5, centres in ±0.4 about 0.2
        parse_frame(text, "f.xyz", 10.0, 5.0, 0.4, 0.2, n).unwrap_err().to_string()
    }

    #[test]
    fn a_written_frame_is_read_back_exactly() {
        let snap = vec![
            ([1.0, 1.0, 0.2 + 0.4], [0.1, -0.2, 0.3], [1.5, 0.0, -2.0]),
            ([2.0 + 1e-13, 1.0, -0.2], [1e-300, 0.0, -7.25], [0.0, 3.0, 0.125]),
            ([9.75, 4.9, 0.1], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ];
        // written in label order (grain 2 is labelled 0, …), read back by id into label order
        let order = [2u32, 0, 1];
        let text = super::super::run::xyz_frame(&snap, &order, 10.0, 5.0, 2.4, 3.0);
        let st = parse_frame(&text, "f", 10.0, 5.0, 0.4, 0.2, 3).unwrap();
        for (k, &i) in order.iter().enumerate() {
            let s = &snap[i as usize];
            assert_eq!(st.r[k], s.0);
            assert_eq!(st.v[k], s.1);
            assert_eq!(st.w[k], s.2);
        }
        // lines in another order, with their ids, read back by id
        let mut lines: Vec<&str> = text.lines().collect();
        lines[2..].reverse();
        let st2 = parse_frame(&lines.join("\n"), "f", 10.0, 5.0, 0.4, 0.2, 3).unwrap();
        assert_eq!((st2.r.clone(), st2.v.clone(), st2.w.clone()), (st.r.clone(), st.v.clone(), st.w.clone()));
        // OVITO may reorder or add columns: names decide, not positions
        let other = "2\nProperties=id:I:1:omega:R:3:pos:R:3:velo:R:3 Lattice=\"10 0 0 0 5 0 0 0 3\"\n\
                     7 1 2 3 4.0 2.5 0.2 -1 -2 -3\n8 0 0 0 1 1 0.2 0 0 0\n";
        let st = parse_frame(other, "f", 10.0, 5.0, 0.4, 0.2, 2).unwrap();
        assert_eq!(st.r[0], [4.0, 2.5, 0.2]);
        assert_eq!(st.v[0], [-1.0, -2.0, -3.0]);
        assert_eq!(st.w[0], [1.0, 2.0, 3.0]);
    }

    #[test]
    fn bad_frames_are_refused_naming_line_and_range() {
        let ok = "G 1 1 0.2 0 0 0 0 0 0 0.5";
        let cases: Vec<(String, usize, &str)> = vec![
            (frame(&[ok]), 2, "holds 1 grains, the scene's grains.n is 2"),
            (format!("3\n{HEAD}\n{ok}\n"), 3, "line 4: the file ends after 1 of 3 grains"),
            (frame(&[ok, "G 1.5 1.2 0.2 0 0 0 0 0 0 0.5"]), 2, "grains 1 and 2 overlap"),
            // periodic images overlap too
            (frame(&["G 0.2 1 0.2 0 0 0 0 0 0 0.5", "G 9.6 1.0 0.2 0 0 0 0 0 0 0.5"]), 2, "grains 1 and 2 overlap"),
            (frame(&["G 10.5 1 0.2 0 0 0 0 0 0 0.5"]), 1, "outside the box [0, 10]σ"),
            (frame(&["G 1 -0.1 0.2 0 0 0 0 0 0 0.5"]), 1, "at y = -0.1: outside the box [0, 5]σ"),
            (frame(&["G 1 1 0.7 0 0 0 0 0 0 0.5"]), 1, "outside the gap [-0.2, 0.6"),
            (frame(&["G 1 1 0.2 0 0 0 0 0 0"]), 1, "10 columns, Properties declares 11"),
            (frame(&["G 1 1 nan 0 0 0 0 0 0 0.5"]), 1, "column 4: `nan` is not a finite number"),
            (frame(&["G 1 1 0.2 0 0 0 0 0 0 0.7"]), 1, "radius 0.7"),
            (frame(&["G 1 1 0.2 1e200 0 0 0 0 0 0.5"]), 1, "grain 1: speed |velo| = 1e200 √(gσ), allowed [0, 1e4]"),
            (frame(&["G 1 1 0.2 8e3 0 -8e3 0 0 0 0.5"]), 1, "speed |velo| = 11313.70849898476 "),
            (frame(&["G 1 1 0.2 0 0 0 0 -2e4 0 0.5"]), 1, "spin |omega| = 20000 √(g/σ)"),
            (
                "1\nLattice=\"10 0 0 0 5 0 0 0 2\" Properties=species:S:1:pos:R:3:velo:R:3\nG 1 1 0.2 0 0 0\n".into(),
                1,
                "no `omega:R:3` column",
            ),
            ("1\nProperties=species:S:1:pos:R:3:velo:R:3:omega:R:3\nG 1 1 0.2 0 0 0 0 0 0\n".into(), 1, "no Lattice"),
            (
                "1\nLattice=\"12 0 0 0 5 0 0 0 2\" Properties=pos:R:3:velo:R:3:omega:R:3\n1 1 0.2 0 0 0 0 0 0\n".into(),
                1,
                "the frame's box is 12 × 5σ",
            ),
            ("x\n".into(), 1, "`x` is not a grain count"),
            (String::new(), 1, "empty file"),
            (format!("{}G 1 1 0.2 0 0 0 0 0 0 0.5\n", frame(&[ok])), 1, "more lines than the 1 grains"),
            // an extra line is quoted by characters, not bytes
            (format!("{}Gééééééééééééééééééééé\n", frame(&[ok])), 1, "`Gééééééééééééééééééé…`: more lines"),
            // extreme coordinates in exponent form
            (frame(&["G 1e300 1 0.2 0 0 0 0 0 0 0.5"]), 1, "at x = 1e300: outside the box"),
            (frame(&["G 1 -1e-300 0.2 0 0 0 0 0 0 0.5"]), 1, "at y = -1e-300: outside the box"),
            (frame(&["G 1 1 2e30 0 0 0 0 0 0 0.5"]), 1, "at z = 2e30: outside the gap"),
        ];
        for (text, n, want) in cases {
            let e = err(&text, n);
            assert!(e.contains("grains.from") && e.contains("f.xyz"), "{e}");
            assert!(e.contains(want), "wanted `{want}` in: {e}");
        }
    }

    #[test]
    fn touching_grains_and_a_grain_on_the_wall_are_accepted() {
        // exactly touching (distance 1) and on the wall (z = off0 + d, and one rounding error out)
        let t = frame(&[
            "G 1 1 0.6 0 0 0 0 0 0 0.5",
            "G 2 1 0.6 0 0 0 0 0 0 0.5",
            "G 3 1 0.6000000000000001 0 0 0 0 0 0 0.5",
        ]);
        let st = parse_frame(&t, "f", 10.0, 5.0, 0.4, 0.2, 3).unwrap();
        assert!(st.r.iter().all(|r| r[2] <= 0.2 + 0.4));
    }
}
