use shallowbox::math::trig::sin_cos;
use std::hint::black_box;
use std::time::Instant;
fn main() {
    let n = 20_000_000;
    let mut res = vec![];
    for round in 0..5 {
        // latency: each argument depends on the previous result
        let t0 = Instant::now();
        let mut x = 0.3f64;
        for _ in 0..n {
            let (s, c) = black_box(x).sin_cos();
            x = 0.5 + 0.25 * (s + c);
        }
        let std_lat = t0.elapsed().as_secs_f64() / n as f64 * 1e9;
        black_box(x);
        let t0 = Instant::now();
        let mut x = 0.3f64;
        for _ in 0..n {
            let (s, c) = sin_cos(black_box(x));
            x = 0.5 + 0.25 * (s + c);
        }
        let my_lat = t0.elapsed().as_secs_f64() / n as f64 * 1e9;
        black_box(x);
        res.push((std_lat, my_lat));
        println!("round {round}: std {std_lat:.1} ns, own {my_lat:.1} ns");
    }
}
