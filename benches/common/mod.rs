//! The EDMD benchmark scenes, shared by `benches/edmd.rs` and `examples/edmd_profile.rs` so both
//! measure the same states: the Fig. 5 scene (N = 410, 90.01σ × 4.65σ, parabolic β = 0.1 or
//! sine, ω = 10, A = 0.29) and square boxes of 10⁴ and 10⁵ grains at the same areal density.
use shallowbox::edmd::Scene;

/// (short key, bench name) of each case, in bench order.
pub const CASES: [(&str, &str); 7] = [
    ("fig5", "fig5_parabolic_beta0.1_N410"),
    ("sine", "fig5_box_sine_N410"),
    ("n1e4", "square_parabolic_beta0.1_N10000"),
    ("n1e5", "square_parabolic_beta0.1_N100000"),
    ("anchor0.1", "anchor_elastic_phi0.1_N4000"),
    ("anchor0.3", "anchor_elastic_phi0.3_N4000"),
    ("crystal", "fig5_parabolic_beta0.1_crystal"),
];

/// The Fig. 5 β = 0.1 scene (`maps/fig5_beta01.toml`) started from a compact two-level crystal
/// (`benches/common/crystal_frame.xyz`: the t = 10⁴ T frame of that scene's run with the earlier
/// pressed-contact speed 0.01 √(gσ), whose seed ordered into the crystal), the dense state
/// whose events are the costliest.
fn crystal() -> Scene {
    crystal_at("0.1")
}

/// The crystal of [`crystal`] with the pressed-contact speed `press` (√(gσ)); at "0.0" its
/// contacts are the enduring ones of `src/edmd/lean.rs`.
fn crystal_at(press: &str) -> Scene {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/maps/fig5_beta01.toml")).expect("maps/fig5_beta01.toml");
    let frame = format!("{root}/benches/common/crystal_frame.xyz");
    let text = text.replace("[grains]\n", &format!("[grains]\nfrom = \"{frame}\"\n"));
    assert!(text.contains("press_speed = 0.1\n"), "maps/fig5_beta01.toml sets press_speed = 0.1");
    let text = text.replace("press_speed = 0.1\n", &format!("press_speed = {press}\n"));
    Scene::from_toml(&text, "crystal").unwrap()
}

/// The speed anchor's scene (`../shared/anchors/smallenburg-edmd/compare`): N = 4000 elastic
/// smooth spheres, no gravity, static walls (sine, A = 0, T = 10 time units), h = 1.8σ, in a
/// square periodic box of side `l` (107.8681σ for volume fraction 0.1, 62.2777σ for 0.3).
fn anchor(l: f64) -> Scene {
    let text = format!(
        "[box]\nlx = {l}\nly = {l}\nheight = 1.8\ngravity = 0.0\n\
         [drive]\nprofile = \"sine\"\namp = 0.0\nomega = 0.6283185307179586\n\
         [grains]\nn = 4000\nseed = 1\ninit_speed = 1.0\ninit_spin = 0.0\n\
         [grain_grain]\nrn = 1.0\nrt = -1.0\nmu_s = 0.0\nmu_d = 0.0\n\
         [grain_wall]\nrn = 1.0\nrt = -1.0\nmu_s = 0.0\nmu_d = 0.0\n[run]\nperiods = 1.0\nwarmup = 0.0\nsamples_per_period = 1\nsnapshot_every = 0\n\
         xyz_every = 0\ncheckpoint_every = 0\nstrip_width = 1.0\ntc = 0.0\nchatter_window = 1e-9\n"
    );
    Scene::from_toml(&text, "anchor").unwrap()
}

fn scene(n: usize, lx: f64, ly: f64, profile: &str) -> Scene {
    let drive = if profile == "sine" {
        "profile = \"sine\"\nomega = 10.0\namp = 0.29".to_string()
    } else {
        "profile = \"parabolic\"\nbeta = 0.1\nomega = 10.0\namp = 0.29".to_string()
    };
    let text = format!(
        "[box]\nlx = {lx}\nly = {ly}\nheight = 1.8\n[drive]\n{drive}\n[grains]\nn = {n}\nseed = 1\n\
         [grain_grain]\nrn = 0.91\nrt = 0.91\nmu_s = 0.17\nmu_d = 0.10\n\
         [grain_wall]\nrn = 0.91\nrt = 0.91\nmu_s = 0.17\nmu_d = 0.10\n"
    );
    Scene::from_toml(&text, "bench").unwrap()
}

/// The scene of case `key` and its warm-up in periods; `None` for an unknown key.
pub fn case(key: &str) -> Option<(Scene, i64)> {
    let rho = 410.0 / (90.01 * 4.65);
    let square = |n: usize| scene(n, (n as f64 / rho).sqrt(), (n as f64 / rho).sqrt(), "parabolic");
    Some(match key {
        "fig5" => (scene(410, 90.01, 4.65, "parabolic"), 20),
        "sine" => (scene(410, 90.01, 4.65, "sine"), 20),
        "n1e4" => (square(10_000), 3),
        "n1e5" => (square(100_000), 1),
        "anchor0.1" => (anchor(107.8681), 1),
        "anchor0.3" => (anchor(62.2777), 1),
        "crystal" => (crystal(), 1),
        // not benched (it is ~5× slower per event): for profiling the enduring contacts
        "crystal0" => (crystal_at("0.0"), 0),
        _ => return None,
    })
}
