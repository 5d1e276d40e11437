use rsddpg_trainer::optim::{Adam, AdamConfig};
use std::time::Instant;
fn main() {
    let n = 35_000;
    let mut p = vec![0.1f32; n];
    let g = vec![0.01f32; n];
    let mut a = Adam::<f32>::new(AdamConfig::default(), n);
    let mb: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let mut junk = vec![1.0f32; mb * 262144];
    let reps = 5000;
    let mut tot = 0.0;
    for r in 0..reps {
        for x in junk.iter_mut() {
            *x += 1.0;
        }
        let t0 = Instant::now();
        a.step(&mut p, &g);
        tot += t0.elapsed().as_secs_f64();
        if r == 0 {
            tot = 0.0;
        }
    }
    println!(
        "adam {n} after touching {mb} MB: {:.2} us/step",
        tot / (reps - 1) as f64 * 1e6
    );
}
