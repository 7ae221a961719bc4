//! `shallowbox continue` through the real binary: the CSV's columns and the located events of the
//! bouncing ball (closed forms in tests/continuation.rs), the PNG, and bad specs rejected with
//! one line naming the key.
use std::f64::consts::PI;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

mod support;
use support::Tmp;

fn run(t: &Tmp, spec: &str) -> Output {
    Command::new(BIN).arg("continue").arg(t.spec(spec)).arg("--out").arg(t.path("out")).output().expect("run")
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

/// The branch.csv a run wrote into `t`.
fn branch_csv(t: &Tmp) -> String {
    std::fs::read_to_string(t.path("out").join("branch.csv")).unwrap()
}

/// A CSV's header and rows, split on commas.
fn table(csv: &str) -> (Vec<&str>, Vec<Vec<&str>>) {
    let mut lines = csv.lines();
    let head = lines.next().unwrap().split(',').collect();
    (head, lines.map(|l| l.split(',').collect()).collect())
}

/// The index of column `name` in `head`.
fn col(head: &[&str], name: &str) -> usize {
    head.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"))
}

/// The period-1 bouncing ball on a sine, found by the classifier, followed in Γ.
const BALL: &str = r#"
[fixed]
profile = "sine"
omega = 8.0
rn = 0.8
height = 4.0
[param]
name = "gamma"
start = 0.7
min = 0.2
max = 1.3
[start]
from = "classify"
regime = "bottom_T"
impacts = 1
[steps]
switch_depth = 1
"#;

#[test]
fn bouncing_ball_branch_csv_and_png() {
    let t = Tmp::new("cont_ball");
    let out = run(&t, BALL);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = branch_csv(&t);
    let (head, rows) = table(&csv);
    // the doubled branch has two impacts per cycle
    assert_eq!(
        head,
        [
            "gamma", "phase_1", "side_1", "v_out_1", "phase_2", "side_2", "v_out_2", "mu1_re", "mu1_im", "mu2_re",
            "mu2_im", "stable", "event", "min_gap", "min_u_in", "branch", "parent", "period", "impacts"
        ]
    );
    assert!(rows.iter().all(|r| r.len() == head.len()));
    // an undefined value is an empty field, never inf or NaN (min_gap where no flight turns)
    assert!(rows.iter().flatten().all(|f| f.is_empty() || !f.parse::<f64>().is_ok_and(|x| !x.is_finite())));
    let col = |k: &str| col(&head, k);
    let at = |ev: &str, branch: &str| -> Vec<f64> {
        rows.iter()
            .filter(|r| r[col("event")] == ev && r[col("branch")] == branch)
            .map(|r| r[0].parse().unwrap())
            .collect()
    };
    let (r, n) = (0.8f64, 1.0);
    let g_fold = n * PI * (1.0 - r) / (1.0 + r);
    let g_pd = (g_fold.powi(2) + (2.0 * (1.0 + r * r) / (1.0 + r).powi(2)).powi(2)).sqrt();
    assert!(at("fold", "0").iter().any(|g| (g - g_fold).abs() < 1e-10), "{:?}", at("fold", "0"));
    assert!(at("period_doubling", "0").iter().any(|g| (g - g_pd).abs() < 1e-10));
    // branch 1 is the doubled orbit, switched onto at that period doubling
    let b1: Vec<&Vec<&str>> = rows.iter().filter(|r| r[col("branch")] == "1").collect();
    assert!(b1.len() > 10 && b1.iter().all(|r| r[col("parent")] == "0" && r[col("period")] == "2"));
    assert!(b1.iter().all(|r| r[col("side_2")] == "bottom"));
    // a genuine doubled orbit: away from the doubling its two bounces differ, and it is stable
    // just past the doubling (the bouncing ball's doubling is supercritical)
    let v = |r: &Vec<&str>, k: &str| r[col(k)].parse::<f64>().unwrap();
    let far: Vec<&&Vec<&str>> = b1.iter().filter(|r| (v(r, "gamma") - g_pd).abs() > 1e-3).collect();
    assert!(!far.is_empty() && far.iter().all(|r| (v(r, "v_out_1") - v(r, "v_out_2")).abs() > 1e-6));
    assert!(b1.iter().any(|r| r[col("stable")] == "1" && v(r, "gamma") > g_pd && v(r, "gamma") < g_pd + 0.05));
    // stable rows of branch 0 lie between the fold and the doubling; the others are flagged 0
    for r0 in rows.iter().filter(|r| r[col("branch")] == "0" && r[col("event")].is_empty()) {
        let g: f64 = r0[0].parse().unwrap();
        if r0[col("stable")] == "1" {
            assert!(g > g_fold && g < g_pd, "stable at {g}");
        }
    }
    let png = std::fs::read(t.path("out").join("branch.png")).unwrap();
    assert!(png.len() > 10_000 && png.starts_with(b"\x89PNG"));
}

#[test]
fn bad_specs_are_one_line_naming_the_key() {
    let t = Tmp::new("cont_bad");
    let cases: [(&str, &str, &str); 10] = [
        ("start = 0.7", "start = 1.5", "param.start"),
        // the steps' order: the value written is named, with the defaults it is held against
        ("[steps]", "[steps]\nmax_step = 1e-6", "steps.max_step: need min_step ≤ step ≤ max_step, got min_step = 1e-5"),
        (
            "[steps]",
            "[steps]\nstep = 0.5",
            "steps.step: need min_step ≤ step ≤ max_step, got min_step = 1e-5, step = 0.5",
        ),
        // a fixed key bad whatever the continued parameter is named as such, with its range
        ("rn = 0.8", "rn = nan", "fixed: rn = NaN is out of range: allowed [0, 1]"),
        ("height = 4.0", "height = 0.5", "fixed: "),
        ("from = \"classify\"", "from = \"guess\"", "start.from"),
        ("regime = \"bottom_T\"", "regime = \"chaotic\"", "start.regime"),
        ("[steps]", "[steps]\nmax_step = 2.0", "steps.max_step"),
        ("omega = 8.0", "omega = 8.0\ngamma = 0.5", "fixed.gamma"),
        ("height = 4.0", "height = 4.0\nheigth = 2.0", "heigth"),
    ];
    for (from, to, key) in cases {
        let out = run(&t, &BALL.replace(from, to));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{key}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{key}: {err}");
        assert!(err.contains(key), "{key}: {err}");
        assert!(!err.contains("panicked"));
    }
    // the allowed range is named
    let out = run(&t, &BALL.replace("start = 0.7", "start = 1.5"));
    assert!(text(&out.stderr).contains("[0.2, 1.3]"), "{}", text(&out.stderr));
}

/// The same orbit reached from a given state: a grain released at rest 0.3σ above the box's
/// mid-plane settles on the period-1 bounce, and the branch locates the same two points.
#[test]
fn start_from_a_given_state() {
    let t = Tmp::new("cont_state");
    let spec = BALL.replace(
        "from = \"classify\"\nregime = \"bottom_T\"\nimpacts = 1",
        "from = \"state\"\nphase = 0.0\nz = 0.3\nv = 0.0",
    );
    let out = run(&t, &spec);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = branch_csv(&t);
    let r = 0.8f64;
    let g_fold = PI * (1.0 - r) / (1.0 + r);
    let g_pd = (g_fold.powi(2) + (2.0 * (1.0 + r * r) / (1.0 + r).powi(2)).powi(2)).sqrt();
    let found = |ev: &str, want: f64| {
        csv.lines().any(|l| {
            l.contains(&format!(",{ev},"))
                && (l.split(',').next().unwrap().parse::<f64>().unwrap() - want).abs() < 1e-10
        })
    };
    assert!(found("fold", g_fold) && found("period_doubling", g_pd), "{csv}");
}

/// A branch on which, at most of its points, no flight of the cycle turns between impacts (a
/// top–bottom cycle at β = 0.4): there min_gap is undefined, an empty field, never `inf`.
#[test]
fn an_undefined_min_gap_is_an_empty_field() {
    let t = Tmp::new("cont_gap");
    let spec =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/continue_parabolic_beta04.toml")).unwrap();
    let out = run(&t, &spec);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = branch_csv(&t);
    let (head, rows) = table(&csv);
    let gap = col(&head, "min_gap");
    assert!(rows.iter().any(|r| r[gap].is_empty()), "the branch has no flight without a turning point");
    assert!(rows.iter().flatten().all(|f| f.is_empty() || !f.parse::<f64>().is_ok_and(|x| !x.is_finite())));
}

/// A start from a state takes phase, z and v; the classifier's keys are refused, not ignored.
#[test]
fn a_state_start_refuses_the_classifiers_keys() {
    let t = Tmp::new("cont_state_keys");
    let spec = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/continue_sine_fig2.toml")).unwrap();
    let start = spec.find("[start]").unwrap();
    let steps = spec.find("[steps]").unwrap();
    let with = |keys: &str| {
        format!(
            "{}[start]\nfrom = \"state\"\nphase = 0.25\nz = 0.0\nv = 1.0\n{keys}\n{}",
            &spec[..start],
            &spec[steps..]
        )
        .replace("maps/", concat!(env!("CARGO_MANIFEST_DIR"), "/maps/"))
    };
    for (key, line) in [("start.ics", "ics = 4"), ("start.seed", "seed = 3"), ("start.regime", "regime = \"both_T\"")] {
        let out = run(&t, &with(line));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{line}: {err}");
        assert!(err.contains(key) && err.contains("from = \"classify\""), "{line}: {err}");
    }
    let out = run(&t, &with(""));
    assert!(out.status.success(), "{}", text(&out.stderr));
    // at phase 0.25 the walls stand at their mean positions, at phase 0 they are raised by A:
    // a centre 0.8σ below the mid-plane is inside the box at neither (d = 0.41σ)
    for phase in ["0.25", "0.0"] {
        let out = run(&t, &with("").replace("phase = 0.25\nz = 0.0", &format!("phase = {phase}\nz = -0.8")));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "phase {phase}: {err}");
        assert!(err.contains("start.z = -0.8"), "{err}");
    }
    // classifier filters within what the classifier can find
    let classify = |keys: &str| {
        format!("{}[start]\nfrom = \"classify\"\n{keys}\n{}", &spec[..start], &spec[steps..])
            .replace("maps/", concat!(env!("CARGO_MANIFEST_DIR"), "/maps/"))
    };
    for (line, key) in [
        ("period = 0", "start.period = 0"),
        ("impacts = 1000", "start.impacts = 1000"),
        ("impacts = 2\ntop_hits = 5", "start.top_hits = 5"),
    ] {
        let out = run(&t, &classify(line));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{line}: {err}");
        assert!(err.contains(key) && err.contains("out of range"), "{line}: {err}");
    }
}

/// The overlay's cloud must be of the same box and drive over an overlapping range: a cloud at
/// another r_n, or beside the branch, is refused instead of drawn under it.
#[test]
fn an_overlay_of_another_setup_or_range_is_refused() {
    let t = Tmp::new("cont_overlay");
    let root = env!("CARGO_MANIFEST_DIR");
    let cont = std::fs::read_to_string(format!("{root}/maps/continue_sine_fig2.toml")).unwrap();
    let bif = std::fs::read_to_string(format!("{root}/maps/fig2_left.toml")).unwrap();
    for (edit, words) in [
        (bif.replacen("rn = 0.8", "rn = 0.5", 1), "rn = 0.5, the continuation at rn = 0.8"),
        (bif.replacen("min = 0.02\nmax = 0.6", "min = 5.0\nmax = 6.0", 1), "does not overlap"),
        // the overlay's own errors name the key and the overlay's file
        (bif.replacen("\nn = ", "\nn = 0 #", 1), "other.toml: axis.n = 0 is out of range"),
    ] {
        let other = t.path("other.toml");
        std::fs::write(&other, edit).unwrap();
        let spec = cont
            .replace("spec = \"maps/fig2_left.toml\"", &format!("spec = \"{}\"", other.display()))
            .replace("maps/", &format!("{root}/maps/"));
        let out = run(&t, &spec);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{words}: {err}");
        assert!(err.contains("overlay.spec") && err.contains(words), "{err}");
    }
    for (path, words) in [("", "empty path"), ("nowhere/fig.toml", "nowhere/fig.toml: No such file")] {
        let spec = cont.replace("spec = \"maps/fig2_left.toml\"", &format!("spec = \"{path}\""));
        let out = run(&t, &spec);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.starts_with("error: overlay.spec: ") && err.contains(words), "{err}");
    }
}

/// A branch is followed only inside [min, max]: a step that leaves the range ends the branch at
/// the range's end, and the events that step met beyond it (here a period doubling at
/// A ≈ 0.6031σ, and the doubled branch it would start) are not reported.
#[test]
fn no_point_or_event_lies_beyond_the_parameter_range() {
    let t = Tmp::new("cont_range");
    let spec = r#"
[fixed]
profile = "sine"
omega = 8.0
rn = 0.8
height = 1.82
[param]
name = "amp"
start = 0.42
min = 0.30
max = 0.60
[start]
from = "classify"
[steps]
max_points = 200
max_step = 0.05
switch_depth = 1
"#;
    let out = run(&t, spec);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = branch_csv(&t);
    let (head, rows) = table(&csv);
    let (amp, event) = (0, col(&head, "event"));
    for r in &rows {
        let a: f64 = r[amp].parse().unwrap();
        // the range end is located to round-off
        assert!((0.30 - 1e-12..=0.60 + 1e-12).contains(&a), "a point at A = {a}: {r:?}");
    }
    assert!(rows.iter().any(|r| r[event] == "range_end"), "the branch ends at the range's end");
    assert!(!rows.iter().any(|r| r[event] == "period_doubling"), "no period doubling inside [0.30, 0.60]");
    assert!(!text(&out.stdout).contains("period_doubling"), "{}", text(&out.stdout));
}

/// Without gravity the period-T orbit of two hits loses stability to a pair of mirror-image
/// orbits (a symmetry-breaking pitchfork: a multiplier through +1 while the branch goes on in
/// A). That is a branch point, not a fold, and it is reported: no change of stability along a
/// branch passes without an event. The existence fold stays a fold, at its closed form.
#[test]
fn a_stability_change_at_plus_one_without_a_turn_is_a_branch_point() {
    let t = Tmp::new("cont_pitchfork");
    let spec = r#"
[fixed]
profile = "sine"
omega = 8.0
rn = 0.8
height = 1.8
gravity = 0.0
[param]
name = "amp"
start = 0.1
min = 0.01
max = 0.3
[start]
from = "classify"
regime = "both_T"
[steps]
max_step = 0.02
"#;
    let out = run(&t, spec);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = branch_csv(&t);
    let (head, rows) = table(&csv);
    let col = |k: &str| col(&head, k);
    let events: Vec<(&str, f64)> =
        rows.iter().filter(|r| !r[col("event")].is_empty()).map(|r| (r[col("event")], r[0].parse().unwrap())).collect();
    // the fold: A = d/√(π²K²+4), K = (1 + r)/(1 − r), d = h − σ (tests/continuation.rs)
    let k = 1.8 / 0.2;
    let fold = 0.8 / (PI * PI * k * k + 4.0).sqrt();
    let folds: Vec<f64> = events.iter().filter(|e| e.0 == "fold").map(|e| e.1).collect();
    assert_eq!(folds.len(), 1, "{events:?}");
    assert!((folds[0] - fold).abs() < 1e-12, "{} against {fold}", folds[0]);
    let bps: Vec<&Vec<&str>> = rows.iter().filter(|r| r[col("event")] == "branch_point").collect();
    assert_eq!(bps.len(), 1, "{events:?}");
    let (a_bp, mu1): (f64, f64) = (bps[0][0].parse().unwrap(), bps[0][col("mu1_re")].parse().unwrap());
    assert!((0.2754..0.2774).contains(&a_bp) && (mu1 - 1.0).abs() < 1e-3, "A = {a_bp}, μ₁ = {mu1}");
    // along the branch the stability flag changes only next to an event
    let pts: Vec<&Vec<&str>> = rows.iter().filter(|r| r[col("branch")] == "0").collect();
    for w in pts.windows(2) {
        if w[0][col("stable")] != w[1][col("stable")] {
            assert!(
                !w[0][col("event")].is_empty() || !w[1][col("event")].is_empty(),
                "stability changes between A = {} and {} with no event",
                w[0][0],
                w[1][0]
            );
        }
    }
    // without gravity only A/d shapes the motion (d = h − σ): the branch point of a box of
    // another height lies at the same A/d, to the precision it is located with (1e-8)
    let other = Tmp::new("cont_pitchfork_h15");
    let out = run(&other, &spec.replace("height = 1.8", "height = 1.5").replace("start = 0.1", "start = 0.0625"));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = branch_csv(&other);
    let bp15: Vec<f64> =
        table(&csv).1.iter().filter(|r| r[col("event")] == "branch_point").map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(bp15.len(), 1, "{bp15:?}");
    let (c18, c15) = (a_bp / 0.8, bp15[0] / 0.5);
    assert!((c15 / c18 - 1.0).abs() < 1e-8, "A/d = {c18} at h = 1.8σ against {c15} at 1.5σ");
}

/// β = 0.4, ζ = 3: the branch born at the period doubling of the top–bottom cycle at
/// A = 0.08206σ meets a border 2·10⁻⁴σ on (a top impact reaches the joint at phase 0, and the
/// multipliers jump from real to a complex pair), crosses it and goes on to A = 0.13399σ, where
/// it ends on its parent's border: there its cycle is the parent's traversed twice. Beyond the
/// first border the pair has |μ| = r_n⁴ = 0.4096 (the cycle map's determinant is r_n⁸ over four
/// impacts), and every point on it is a stable 2T cycle. β = 0.3, 0.6 and 0.7 have the same
/// bubble between their parent's doubling and its border.
#[test]
fn a_doubled_branch_crosses_a_border_and_ends_on_its_parents() {
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/continue_parabolic_beta04.toml")).unwrap();
    for beta in ["0.4", "0.3", "0.6", "0.7"] {
        let t = Tmp::new(&format!("cont_doubled_border_{beta}"));
        let out = run(&t, &base.replace("beta = 0.4", &format!("beta = {beta}")));
        assert!(out.status.success(), "{}", text(&out.stderr));
        let csv = branch_csv(&t);
        let (head, rows) = table(&csv);
        let col = |name: &str| col(&head, name);
        let (amp, ev, br, re, im) = (col("amp"), col("event"), col("branch"), col("mu1_re"), col("mu1_im"));
        let num = |r: &Vec<&str>, k: usize| r[k].parse::<f64>().unwrap();
        let doubled: Vec<&Vec<&str>> = rows.iter().filter(|r| r[br] == "1").collect();
        let events: Vec<(&str, f64)> =
            doubled.iter().filter(|r| !r[ev].is_empty()).map(|r| (r[ev], num(r, amp))).collect();
        let (first, near, last) = (events[0], events[1], events[events.len() - 1]);
        assert_eq!(first.0, "period_doubling", "β = {beta}: {events:?}");
        assert!(near.0 == "border" && near.1 > first.1 && near.1 - first.1 < 4e-4, "β = {beta}: {events:?}");
        // the parent's border after its doubling, where the doubled branch must end
        let parent_border = rows
            .iter()
            .filter(|r| r[br] == "0" && r[ev] == "border")
            .map(|r| num(r, amp))
            .find(|a| *a > first.1)
            .expect("the parent's border after its doubling");
        assert_eq!(last.0, "border", "β = {beta}: {events:?}");
        assert!((last.1 - parent_border).abs() < 1e-7, "β = {beta}: {events:?} against the parent's {parent_border}");
        if beta == "0.4" {
            assert_eq!(events.len(), 3, "{events:?}");
            assert!((first.1 - 0.0820555).abs() < 1e-6 && (near.1 - 0.0822586).abs() < 1e-6, "{events:?}");
        }
        // past the first border: a complex pair of modulus r_n⁴, a stable cycle
        let beyond: Vec<&&Vec<&str>> =
            doubled.iter().filter(|r| num(r, amp) > near.1 + 1e-4 && num(r, amp) < parent_border - 1e-3).collect();
        assert!(beyond.len() > 10, "β = {beta}: {} points between the borders", beyond.len());
        for r in &beyond {
            if num(r, im) != 0.0 {
                let m = num(r, re).hypot(num(r, im));
                assert!((m - 0.8f64.powi(4)).abs() < 1e-9, "β = {beta}: |μ| = {m} at A = {}", num(r, amp));
            }
        }
        assert!(beyond.iter().any(|r| num(r, im) != 0.0), "β = {beta}");
        if beta == "0.4" {
            assert!(beyond.iter().all(|r| r[col("stable")] == "1"));
        }
    }
}
