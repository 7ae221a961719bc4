//! `shallowbox map` with `[[curves]]`: the exact boundaries it draws and writes lie on their
//! closed forms (the bouncing ball's period doubling and birth in the (Γ, r_n) plane, derived
//! in tests/continuation.rs), and a bad entry is refused with one line naming it.
use std::f64::consts::PI;
use std::process::Command;

mod support;
use support::Tmp;

const SPEC: &str = r#"
ics = 2
seed = 1
[x]
param = "gamma"
min = 0.2
max = 1.6
n = 14
[y]
param = "rn"
min = 0.5
max = 0.9
n = 8
[fixed]
profile = "sine"
omega = 8.0
height = 4.0

[[curves]]
kind = "period_doubling"
label = "bouncing ball doubles"
start = [0.7, 0.8]
regime = "bottom_T"
impacts = 1

[[curves]]
kind = "fold"
label = "bouncing ball born"
start = [0.7, 0.8]
regime = "bottom_T"
impacts = 1
"#;

/// `shallowbox map` of `spec` into `t`'s `m.*`.
fn map(t: &Tmp, spec: &str) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shallowbox"))
        .args(["map"])
        .arg(t.spec(spec))
        .arg("--out")
        .arg(t.path("m"))
        .output()
        .unwrap()
}

#[test]
fn curves_over_a_map_lie_on_their_closed_forms() {
    let t = Tmp::new("map_curves");
    let out = map(&t, SPEC);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(t.path("m.curves.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("label,kind,segment,gamma,rn"));
    let (mut pd, mut fold, mut on_edge) = (0, 0, 0);
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let (g, r): (f64, f64) = (f[3].parse().unwrap(), f[4].parse().unwrap());
        // inside the map's box, the curves' ends on its edge (located there, not a step beyond)
        let near = |x: f64, e: f64| (x - e).abs() <= 1e-12;
        assert!((0.2..=1.6).contains(&g) || near(g, 0.2) || near(g, 1.6), "{l}: outside the map");
        assert!((0.5..=0.9).contains(&r) || near(r, 0.5) || near(r, 0.9), "{l}: outside the map");
        on_edge += usize::from(near(g, 0.2) || near(g, 1.6) || near(r, 0.5) || near(r, 0.9));
        let born = PI * (1.0 - r) / (1.0 + r);
        let want = if f[1] == "fold" {
            fold += 1;
            born
        } else {
            pd += 1;
            (born * born + (2.0 * (1.0 + r * r) / (1.0 + r).powi(2)).powi(2)).sqrt()
        };
        assert!((g - want).abs() < 1e-9, "{l}: closed form {want}");
    }
    assert!(pd > 20 && fold > 20, "{pd} and {fold} points");
    assert_eq!(on_edge, 4, "each curve's two ends on the box's edge");
    let png = std::fs::read(t.path("m.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
}

/// Entries may share a label (one legend entry for curves of one kind from several starts):
/// the segments of a label are numbered on from one entry to the next, so that the CSV still
/// tells each polyline apart.
#[test]
fn entries_that_share_a_label_have_distinct_segments() {
    let t = Tmp::new("map_curves_shared");
    let spec = SPEC.replace("label = \"bouncing ball born\"", "label = \"bouncing ball doubles\"");
    let out = map(&t, &spec);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(t.path("m.curves.csv")).unwrap();
    let mut segments: [std::collections::BTreeSet<&str>; 2] = Default::default();
    for l in csv.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[0], "bouncing ball doubles");
        segments[usize::from(f[1] == "fold")].insert(f[2]);
    }
    assert!(!segments[0].is_empty() && !segments[1].is_empty(), "{segments:?}");
    assert!(segments[0].is_disjoint(&segments[1]), "one segment number for two polylines: {segments:?}");
}

#[test]
fn a_bad_curve_entry_is_one_line() {
    let t = Tmp::new("map_curves_bad");
    // the second entry's kind, and its start outside the y axis
    let bad_kind = SPEC.replacen("kind = \"fold\"", "kind = \"cusp\"", 1);
    let (head, tail) = SPEC.rsplit_once("start = [0.7, 0.8]").unwrap();
    let bad_start = format!("{head}start = [0.7, 1.8]{tail}");
    // filters no orbit can pass, a start on the edge of the model's domain (A = 0 at a fixed ζ:
    // ω = ζ/A is infinite) and a border where the sine's wall motion has no joints: each refused
    // before the map runs, not noted after it
    let hits = SPEC.replacen("impacts = 1", "impacts = 1\ntop_hits = 2", 1);
    let edge = SPEC
        .replace("param = \"gamma\"\nmin = 0.2\nmax = 1.6", "param = \"amp\"\nmin = 0.0\nmax = 0.5")
        .replace("omega = 8.0", "zeta = 2.0")
        .replacen("start = [0.7, 0.8]", "start = [0.0, 0.8]", 1)
        .replacen("start = [0.7, 0.8]", "start = [0.3, 0.8]", 1);
    let border = SPEC.replacen("kind = \"fold\"", "kind = \"border\"", 1);
    for (spec, key) in [
        (bad_kind, "curves[1].kind"),
        (bad_start, "curves[1].start[1]"),
        (hits, "curves[0].top_hits = 2 is out of range: allowed [0, curves[0].impacts]"),
        (edge, "curves[0].start: (0, 0.8) is outside the model's domain"),
        (border, "curves[1].kind: border"),
    ] {
        let out = map(&t, &spec);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(2), "{key}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(key), "{key}: {err}");
        assert!(!t.path("m.csv").exists() && !t.path("m.csv.partial").exists(), "{key}: the map ran");
    }
}

/// Without gravity only A/d and r_n shape the motion (d = h − σ; ω sets the time scale alone),
/// so every boundary of the symmetric period-T orbit in the (A, h) plane is a line A = c·(h − σ):
/// its birth in a fold at c = 1/√(π²K² + 4), K = (1 + r)/(1 − r) (tests/continuation.rs), and
/// its symmetry breaking at a branch point (a multiplier +1 where the branch passes on), whose
/// c has no closed form but is one number along the whole curve.
#[test]
fn a_branch_point_curve_without_gravity_is_a_line_through_contact() {
    let t = Tmp::new("map_curves_branch_point");
    let spec = r#"
ics = 2
seed = 1
[x]
param = "amp"
min = 0.02
max = 0.4
n = 8
[y]
param = "height"
min = 1.4
max = 2.2
n = 8
[fixed]
profile = "sine"
omega = 8.0
rn = 0.8
gravity = 0.0

[[curves]]
kind = "fold"
label = "symmetric period T born"
start = [0.1, 1.8]
regime = "both_T"
impacts = 2

[[curves]]
kind = "branch_point"
label = "symmetric period T breaks its symmetry"
start = [0.1, 1.8]
regime = "both_T"
impacts = 2
"#;
    let out = map(&t, spec);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(t.path("m.curves.csv")).unwrap();
    let (mut fold, mut bp) = (vec![], vec![]);
    for l in csv.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let (a, h): (f64, f64) = (f[3].parse().unwrap(), f[4].parse().unwrap());
        match f[1] {
            "fold" => fold.push(a / (h - 1.0)),
            "branch_point" => bp.push(a / (h - 1.0)),
            k => panic!("{k}"),
        }
    }
    let k = 1.8f64 / 0.2;
    let c_fold = 1.0 / (PI * PI * k * k + 4.0).sqrt();
    assert!(fold.len() > 20 && fold.iter().all(|c| (c / c_fold - 1.0).abs() < 1e-10), "{fold:?} against {c_fold}");
    // the branch points, located row by row, on one line to 1e-7, nine in ten to 1e-8; the point
    // on the 1-parameter branch at h = 1.8σ lies near A = 0.2767σ (tests/cli_continue.rs)
    assert!(bp.len() > 100, "{} points", bp.len());
    bp.sort_by(f64::total_cmp);
    let c = bp[bp.len() / 2];
    assert!((0.2754 / 0.8..0.2774 / 0.8).contains(&c), "{c}");
    assert!(bp.iter().all(|x| (x / c - 1.0).abs() < 1e-7), "off the line A = {c}(h − σ): {bp:?}");
    let off = bp.iter().filter(|x| (*x / c - 1.0).abs() > 1e-8).count();
    assert!(off * 10 <= bp.len(), "{off} of {} points off the line by over 1e-8", bp.len());
}
