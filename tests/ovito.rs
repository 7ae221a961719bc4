//! The EDMD's extended-XYZ frames read by OVITO itself (its Python module, `pip install ovito`):
//! OVITO finds every grain with its position, velocity, spin and radius as the file holds them,
//! the periodic cell of the scene, and a particle identifier per grain that stays the grain's
//! through the engine's relabellings in spatial order: a run that relabels its grains at every
//! other sample writes the same frames, byte for byte, as one that never does, and a run started
//! from one of its frames keeps the grains' ids. The Python interpreter is `OVITO_PYTHON`, else
//! `python3`; without the module the test is skipped, unless CI is set.
mod support;

use std::path::Path;
use std::process::Command;
use support::Tmp;

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

/// 80 grains in a 12σ × 6σ box under the parabolic drive: a few thousand events a period.
fn scene(checkpoint_every: u32, from: Option<&str>) -> String {
    let grains = match from {
        Some(f) => format!("n = 80\nfrom = \"{f}\""),
        None => "n = 80\nseed = 4\ninit_speed = 1.0\ninit_spin = 0.5".to_string(),
    };
    format!(
        r#"title = "ovito"
[box]
lx = 12.0
ly = 6.0
height = 1.8
[drive]
profile = "parabolic"
beta = 0.3
omega = 10.0
amp = 0.29
[grains]
{grains}
[grain_grain]
rn = 0.91
rt = 0.91
mu_s = 0.17
mu_d = 0.10
[grain_wall]
rn = 0.91
rt = 0.91
mu_s = 0.17
mu_d = 0.10
[run]
periods = 6.0
warmup = 1.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 1
checkpoint_every = {checkpoint_every}
strip_width = 1.0
tc = 1e-5
chatter_window = 1e-9
"#
    )
}

fn run(t: &Tmp, name: &str, text: &str) -> std::path::PathBuf {
    let spec = t.path(&format!("{name}.toml"));
    std::fs::write(&spec, text).unwrap();
    let out = t.path(name);
    let o = Command::new(BIN).arg("edmd").arg(&spec).arg("--out").arg(&out).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// The interpreter with OVITO's module, or None (skipped) where it is missing outside CI.
fn ovito_python() -> Option<String> {
    let py = std::env::var("OVITO_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py).args(["-c", "import ovito"]).output().is_ok_and(|o| o.status.success());
    if !ok {
        assert!(std::env::var_os("CI").is_none(), "CI is set but `{py}` cannot import ovito (pip install ovito)");
        eprintln!("skipped: `{py}` cannot import ovito (set OVITO_PYTHON, or pip install ovito)");
        return None;
    }
    Some(py)
}

/// OVITO's reading of `frame`, printed one grain a line as `id x y z vx vy vz wx wy wz radius`
/// after the cell's diagonal and the count.
const READ: &str = r#"
import sys
from ovito.io import import_file
data = import_file(sys.argv[1]).compute()
p = data.particles
cell = data.cell
print(cell[0][0], cell[1][1], cell[2][2], cell.pbc[0], cell.pbc[1], cell.pbc[2])
print(p.count)
ids, pos, vel, rad = p.identifiers, p.positions, p.velocities, p["Radius"]
omega = p["omega"] if "omega" in p else p["Angular Velocity"]
for k in range(p.count):
    print(int(ids[k]), *(repr(float(x)) for x in pos[k]), *(repr(float(x)) for x in vel[k]),
          *(repr(float(x)) for x in omega[k]), repr(float(rad[k])))
"#;

/// The frame's own numbers, `id x y z vx vy vz wx wy wz radius` per grain line.
fn file_rows(frame: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(frame).unwrap();
    text.lines().skip(2).map(|l| l.split_whitespace().skip(1).map(|f| f.parse().unwrap()).collect()).collect()
}

#[test]
fn ovito_reads_every_grain_and_keeps_its_id_through_relabellings() {
    let Some(py) = ovito_python() else { return };
    let t = Tmp::new("ovito");
    let script = t.path("read.py");
    std::fs::write(&script, READ).unwrap();
    // relabelled in spatial order at every second sample, and never
    let a = run(&t, "a", &scene(2, None));
    let b = run(&t, "b", &scene(0, None));
    for k in 0..=6 {
        let name = format!("xyz/frame_{k:06}.xyz");
        let (fa, fb) = (a.join(&name), b.join(&name));
        assert_eq!(std::fs::read(&fa).unwrap(), std::fs::read(&fb).unwrap(), "{name}: the relabelled run differs");
        let o = Command::new(&py).arg(&script).arg(&fa).output().unwrap();
        assert!(o.status.success(), "OVITO: {}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8(o.stdout).unwrap();
        let mut lines = text.lines();
        let cell: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
        assert_eq!(&cell[..2], ["12.0", "6.0"], "{name}: cell");
        assert_eq!(&cell[3..], ["True", "True", "False"], "{name}: periodic in x and y only");
        assert_eq!(lines.next(), Some("80"), "{name}: count");
        let rows = file_rows(&fa);
        for (k, (l, row)) in lines.zip(&rows).enumerate() {
            let got: Vec<f64> = l.split_whitespace().map(|f| f.parse().unwrap()).collect();
            // ids 1..N in line order, and every value as the file writes it (to the ulp or two
            // by which OVITO's number parser, not correctly rounded, may miss it)
            assert_eq!(got[0], (k + 1) as f64, "{name}: line {k}");
            assert_eq!(got.len(), row.len(), "{name}: grain {}", k + 1);
            for (x, y) in got.iter().zip(row) {
                assert!(
                    (x - y).abs() <= 4.0 * f64::EPSILON * y.abs(),
                    "{name}: grain {}: {got:?} against {row:?}",
                    k + 1
                );
            }
            assert_eq!(got[10], 0.5, "radius");
        }
    }
    // a run from frame 3 starts with the grains of that frame, id for id
    let from = a.join("xyz/frame_000003.xyz");
    let c = run(&t, "c", &scene(2, Some(from.to_str().unwrap())));
    let (start, was) = (file_rows(&c.join("xyz/frame_000000.xyz")), file_rows(&from));
    for (k, (s, w)) in start.iter().zip(&was).enumerate() {
        assert_eq!(s[0], w[0], "grain {k}: id");
        assert_eq!(&s[1..3], &w[1..3], "grain {}: position", k + 1);
    }
}
