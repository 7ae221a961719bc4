//! Every committed spec in `maps/` passes the loaders and the working ranges: maps, scenes and
//! sweeps (both variants, every point) through the library, bifurcation / trace / validation
//! specs by the same corner rule their commands use, continuation specs at their range's ends.
use shallowbox::edmd::sweep::spec as sweep_spec;
use shallowbox::edmd::Scene;
use shallowbox::map::raster::MapSpec;
use shallowbox::map::spec::{check_corners, AxisSpec, Fixed};
use shallowbox::spec_file::read_spec;
use std::path::PathBuf;

fn specs() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    assert!(v.len() >= 17, "maps/ has {} specs", v.len());
    v
}

/// `over`'s keys where set, `base`'s otherwise (as the bifurcation command overlays a curve).
fn overlay(base: &Fixed, over: &Fixed) -> Fixed {
    Fixed {
        profile: over.profile.or(base.profile),
        amp: over.amp.or(base.amp),
        omega: over.omega.or(base.omega),
        gamma: over.gamma.or(base.gamma),
        zeta: over.zeta.or(base.zeta),
        beta: over.beta.or(base.beta),
        rn: over.rn.or(base.rn),
        height: over.height.or(base.height),
        gravity: over.gravity.or(base.gravity),
        v0_wall: over.v0_wall.or(base.v0_wall),
    }
}

fn fixed_of(v: Option<&toml::Value>) -> Fixed {
    v.map(|t| t.clone().try_into::<Fixed>().unwrap()).unwrap_or_default()
}

#[test]
fn every_committed_spec_is_within_the_working_ranges() {
    std::env::set_current_dir(env!("CARGO_MANIFEST_DIR")).unwrap();
    let mut checked = 0;
    for p in specs() {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(&p).unwrap();
        let doc: toml::Table = toml::from_str(&text).unwrap();
        // map specs (two axes, `[x]` and `[y]`), named after their plane: azeta_, ah_, ...
        if doc.contains_key("x") && doc.contains_key("y") {
            let m: MapSpec = read_spec(&p).unwrap();
            m.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        } else if name.starts_with("fig5_") || name.starts_with("scene_") {
            let sc = Scene::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
            shallowbox::edmd::start(&sc).unwrap_or_else(|e| panic!("{name}: {e}"));
        } else if name.starts_with("sweep_") || name.starts_with("study_") {
            let s = sweep_spec::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
            for full in [false, true] {
                if full && !doc.contains_key("full") {
                    continue;
                }
                let r = s.resolve(full).unwrap_or_else(|e| panic!("{name} (full = {full}): {e}"));
                let points: Vec<u64> = (0..r.total()).collect();
                r.validate(&points).unwrap_or_else(|e| panic!("{name} (full = {full}): {e}"));
            }
        } else if name.starts_with("continue_") {
            // continuation specs: the setup at both ends and the start of the continued range
            let base = fixed_of(doc.get("fixed"));
            let p = doc.get("param").and_then(|t| t.as_table()).unwrap();
            let param: shallowbox::map::spec::Param = p["name"].clone().try_into().unwrap();
            for k in ["min", "start", "max"] {
                let v = p[k].as_float().unwrap();
                base.with(param, v).setup().unwrap_or_else(|e| panic!("{name}: param.{k}: {e}"));
            }
        } else {
            // bifurcation, trace and validation specs: each curve over the axis corners
            let base = fixed_of(doc.get("fixed"));
            let curves = doc.get("curves").or(doc.get("cases")).and_then(|c| c.as_array()).unwrap();
            for c in curves {
                let f = overlay(&base, &fixed_of(c.get("fixed")));
                match doc.get("axis") {
                    Some(a) => {
                        let a: AxisSpec = a.clone().try_into().unwrap();
                        check_corners(&f, &[("axis", a)]).unwrap_or_else(|e| panic!("{name}: {e}"));
                    }
                    None => {
                        f.setup().unwrap_or_else(|e| panic!("{name}: {e}"));
                    }
                }
            }
        }
        checked += 1;
    }
    assert_eq!(checked, specs().len());
}
