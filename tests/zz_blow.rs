use shallowbox::edmd::state::{Mode, Next, WallKind};
use shallowbox::edmd::{start, Scene, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;
#[test]
fn dbg() {
    let text = std::fs::read_to_string(std::env::var("SCENE").unwrap()).unwrap();
    let sc = Scene::from_toml(&text, "t").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let n = sys.n() as f64;
        for k in 1..300 {
            let c0 = sys.counts;
            sys.run_until(PhaseTime { n: k, tau: 0.0 }, 50_000_000);
            let c = sys.counts;
            let epp = (c.events - c0.events) as f64 / n;
            if k % 10 == 0 || epp > 150.0 { println!("T {k}: {epp:.0} events/grain; pair {} tc {} press {} riding {} wall {} settle {} ride {} wedge {} release {} stale {} cross {}", c.pair-c0.pair, c.pair_tc-c0.pair_tc, c.pair_pressed-c0.pair_pressed, c.pair_riding-c0.pair_riding, c.wall_bottom+c.wall_top-c0.wall_bottom-c0.wall_top, c.wall_settle-c0.wall_settle, c.ride-c0.ride, c.wedge-c0.wedge, c.release-c0.release, c.stale-c0.stale, c.cross-c0.cross); }
            if epp > 150.0 {
                let mut per = std::collections::HashMap::<u32,u64>::new();
                let mut kinds = std::collections::HashMap::<String,u64>::new();
                for _ in 0..200_000 {
                    let (i, _) = sys.queue.peek();
                    let p = sys.preds[i as usize];
                    *per.entry(i).or_default() += 1;
                    let kind = match p.next { Next::Pair => format!("pair/{:?}", sys.grains[i as usize].mode), Next::Wall => format!("{:?}/{:?}", p.wall_kind, sys.grains[i as usize].mode), Next::Cross(..) => "cross".into() };
                    *kinds.entry(kind).or_default() += 1;
                    sys.step(PhaseTime::NEVER);
                }
                let mut v: Vec<_> = per.into_iter().collect(); v.sort_by_key(|x| std::cmp::Reverse(x.1));
                println!("top grains {:?}", &v[..10.min(v.len())]);
                println!("kinds {:?}", kinds);
                for &(g, _) in &v[..4] { let gr = sys.grains[g as usize]; let (r, vv) = sys.pos_at(g as usize, sys.now); println!(" g{g} mode {:?} contact {} pressed {} r {:?} v {:?} wall {:?}", gr.mode, gr.contact, gr.pressed, r, vv, sys.preds[g as usize].wall_kind); }
                println!("t = {} T, wall offset {}", sys.now.periods(period), sys.wall_offset(sys.now));
                break;
            }
        }
        let _ = WallKind::Never; let _ = Mode::Free;
    })
}
