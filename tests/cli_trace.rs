//! `shallowbox trace` through the real binary: CSV shape, the grain stays between the walls'
//! contact levels and touches them at impacts, a period-T orbit repeats, bad specs rejected
//! before any work with one line naming the key.
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

mod support;
use support::Tmp;

fn run(spec: &Path, out: &Path) -> Output {
    Command::new(BIN).arg("trace").arg(spec).arg("--out").arg(out).output().expect("run shallowbox")
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

// Fig. 3's drive (Γ = 18.56, ζ = 2.32): sine and β = ½ are period-T, β = 0.7 period-2T
const SPEC: &str = r#"
transient = 100
periods = 3
samples = 200
[fixed]
gamma = 18.56
zeta = 2.32
[[cases]]
label = "sine"
color = [215, 25, 28]
fixed = { profile = "sine" }
[[cases]]
label = "b 0.5"
fixed = { profile = "parabolic", beta = 0.5 }
[[cases]]
label = "b 0.7"
fixed = { profile = "parabolic", beta = 0.7 }
"#;

#[derive(Debug)]
struct Row {
    case: String,
    t: f64,
    z: f64,
    zb: f64,
    zt: f64,
    kind: String,
}

fn rows(csv: &str) -> Vec<Row> {
    let mut l = csv.lines();
    assert_eq!(l.next(), Some("case,t,z,z_bottom,z_top,kind"));
    l.map(|line| {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 6, "{line}");
        let n = |i: usize| -> f64 { f[i].parse().unwrap() };
        Row { case: f[0].into(), t: n(1), z: n(2), zb: n(3), zt: n(4), kind: f[5].into() }
    })
    .collect()
}

#[test]
fn trace_stays_in_the_box_and_touches_the_walls_at_impacts() {
    let t = Tmp::new("good");
    let out = run(&t.spec(SPEC), &t.path("tr"));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let all = rows(&std::fs::read_to_string(t.path("tr.csv")).unwrap());
    let (a, d) = (2.32f64 * 2.32 / 18.56, 0.5 * (1.82 - 1.0));
    for case in ["sine", "b 0.5", "b 0.7"] {
        let r: Vec<&Row> = all.iter().filter(|r| r.case == case).collect();
        let samples: Vec<&&Row> = r.iter().filter(|r| r.kind == "sample").collect();
        assert_eq!(samples.len(), 3 * 200 + 1, "{case}");
        assert!(samples[0].t == 0.0 && (samples.last().unwrap().t - 3.0).abs() < 1e-12);
        assert!(r.windows(2).all(|w| w[1].t >= w[0].t - 1e-12), "{case}: time ordered");
        for x in &r {
            // 1e-9: the flight parabola evaluated at a sample next to an impact
            assert!(x.z >= x.zb - 1e-9 && x.z <= x.zt + 1e-9, "{case}: inside the box {x:?}");
            assert!(((x.zt - x.zb) - 2.0 * d).abs() < 1e-12);
            assert!((0.5 * (x.zt + x.zb)).abs() <= a + 1e-12, "walls move by ±A");
        }
        // sine walls at t = 0 (a whole period): A α(0) = A
        if case == "sine" {
            assert!((0.5 * (samples[0].zt + samples[0].zb) - a).abs() < 1e-12);
            let x = samples[50]; // quarter period: cos(π/2) = 0
            assert!((0.5 * (x.zt + x.zb)).abs() < 1e-12 && (x.t - 0.25).abs() < 1e-12);
        }
        let hits: Vec<&&Row> = r.iter().filter(|r| r.kind.starts_with("impact_")).collect();
        for h in &hits {
            let wall = if h.kind == "impact_top" { h.zt } else { h.zb };
            assert!((h.z - wall).abs() < 1e-12, "{case}: impact on the wall {h:?}");
        }
        // period nT: the impact phases repeat after n periods (n = 1 for sine and β = ½, 2 for 0.7)
        let n = if case == "b 0.7" { 2.0 } else { 1.0 };
        let k = hits.iter().filter(|h| h.t < n).count(); // impacts per cycle
        assert!(k >= 2 && hits.len() > k, "{case}: {} hits", hits.len());
        for i in 0..hits.len().saturating_sub(k) {
            let (p, q) = (hits[i], hits[i + k]);
            assert_eq!(p.kind, q.kind, "{case}");
            assert!((q.t - p.t - n).abs() < 1e-7, "{case}: {p:?} → {q:?}");
        }
    }
    assert!(std::fs::metadata(t.path("tr.png")).unwrap().len() > 10_000);
}

fn rejected(name: &str, spec: &str, key: &str) {
    let t = Tmp::new(&format!("bad-{name}"));
    let start = std::time::Instant::now();
    let out = run(&t.spec(spec), &t.path("x"));
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert_eq!(err.lines().count(), 1, "{name}: {err}");
    assert!(err.starts_with("error: ") && err.contains(key), "{name}: names {key}: {err}");
    assert!(!t.path("x.csv").exists() && !t.path("x.png").exists(), "{name}: no output");
    assert!(start.elapsed().as_secs_f64() < 2.0, "{name}: before any work");
}

fn replace(from: &str, to: &str) -> String {
    assert!(SPEC.contains(from), "{from}");
    SPEC.replacen(from, to, 1)
}

#[test]
fn bad_specs_are_rejected_naming_the_key() {
    rejected("unknown-top", &replace("periods = 3", "period = 3"), "period");
    rejected("unknown-case", &replace("label = \"sine\"", "label = \"sine\"\nbeta = 0.5"), "beta");
    rejected("unknown-fixed", &replace("zeta = 2.32", "zeta = 2.32\nrestitution = 0.8"), "restitution");
    rejected("periods", &replace("periods = 3", "periods = 0"), "periods");
    rejected("samples", &replace("samples = 200", "samples = 2"), "samples");
    rejected("z0", &replace("samples = 200", "samples = 200\nz0 = 0.5"), "z0");
    rejected("beta", &replace("beta = 0.7", "beta = 1.0"), "beta");
    rejected("drive", &replace("zeta = 2.32", "zeta = 2.32\namp = 0.3"), "amp");
    rejected("sawtooth", &replace("fixed = { profile = \"sine\" }", "fixed = { profile = \"sawtooth\" }"), "amp");
    rejected("no-cases", &SPEC[..SPEC.find("[[cases]]").unwrap()], "cases");
}

#[test]
fn a_grain_riding_the_bottom_sits_on_its_contact_level_until_release() {
    // r_n = 0.2, Γ = 2: chattering collapses each period, the grain rides the bottom wall and
    // leaves where the wall's acceleration first drops below −g (MODEL.md)
    let spec = "transient = 50\nperiods = 3\n[fixed]\ngamma = 2.0\nzeta = 0.5\nrn = 0.2\n\
                [[cases]]\nlabel = \"sine\"\nfixed = { profile = \"sine\" }\n";
    let t = Tmp::new("ride");
    let out = run(&t.spec(spec), &t.path("r"));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let r = rows(&std::fs::read_to_string(t.path("r.csv")).unwrap());
    let sticks: Vec<&Row> = r.iter().filter(|x| x.kind == "stick_bottom").collect();
    let releases: Vec<&Row> = r.iter().filter(|x| x.kind == "release_bottom").collect();
    assert!(sticks.len() >= 2 && releases.len() >= 2, "{} sticks, {} releases", sticks.len(), releases.len());
    // wall acceleration −Aω² cos ωt first drops below −g where Γ cos ωt = 1 on the way up: phase 1 − acos(1/Γ)/2π
    let take_off = 1.0 - (0.5f64).acos() / (2.0 * std::f64::consts::PI);
    for rel in &releases {
        assert!((rel.t.fract() - take_off).abs() < 1e-9, "release at phase {}", rel.t.fract());
    }
    // every sample between a stick and the next release is on the wall
    let mut riding = false;
    let mut on_wall = 0;
    for x in &r {
        match x.kind.as_str() {
            "stick_bottom" => riding = true,
            "release_bottom" => riding = false,
            "sample" if riding => {
                assert!((x.z - x.zb).abs() < 1e-12, "{x:?}");
                on_wall += 1;
            }
            _ => {}
        }
    }
    assert!(on_wall > 100, "{on_wall} samples riding");
}

/// Cases without a colour take their profile's, so that the legend's entries for two profiles
/// ("grain centre (sine)", "grain centre (parabolic)") are told apart in the figure.
#[test]
fn profiles_without_a_colour_are_drawn_in_colours_of_their_own() {
    let t = Tmp::new("trace_colours");
    let spec = t.spec(
        r#"
transient = 100
periods = 3
samples = 200
[fixed]
gamma = 18.56
zeta = 2.32
[[cases]]
label = "sine"
fixed = { profile = "sine" }
[[cases]]
label = "b 0.5"
fixed = { profile = "parabolic", beta = 0.5 }
"#,
    );
    let out = run(&spec, &t.path("tr"));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let f = std::fs::File::open(t.path("tr.png")).unwrap();
    let mut r = png::Decoder::new(std::io::BufReader::new(f)).read_info().unwrap();
    let mut rgb = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut rgb).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let count = |c: [u8; 3]| rgb[..info.buffer_size()].chunks(3).filter(|p| *p == c).count();
    // sine red, parabolic blue (each its curve and its legend swatch)
    let (red, blue) = (count([210, 40, 40]), count([30, 80, 220]));
    assert!(red > 100 && blue > 100, "{red} red and {blue} blue pixels");
}
