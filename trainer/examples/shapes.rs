//! GFLOP/s of each backend on each matrix-product shape of an rs-ddpg update
//! (best of 9 timings): `cargo run --release -p rsddpg-trainer --example shapes [BACKEND]`.
use rsddpg_trainer::kernel::{Backend, Gemm, Scalar};
fn main() {
    let b = 128;
    // (name, m, n, k, rsa, csa, ldb)
    let shapes: Vec<(&str, usize, usize, usize, usize, usize, usize)> = vec![
        ("fwd c1 256x9", 256, b, 9, 9, 1, b),
        ("fwd l2 128x256", 128, b, 256, 256, 1, b),
        ("fwd c3 1x128", 1, b, 128, 128, 1, b),
        ("fwd a3 3x128", 3, b, 128, 128, 1, b),
        ("dW l2 128x256", 128, 256, b, b, 1, 256),
        ("dW c1 256x9", 256, 9, b, b, 1, 9),
        ("dW c3 1x128", 1, 128, b, b, 1, 128),
        ("dX l2 256<-128", 256, b, 128, 1, 256, b),
        ("dX c3 128<-1", 128, b, 1, 1, 128, b),
        ("dX c1 9<-256", 9, b, 256, 1, 9, b),
    ];
    let only = std::env::args().nth(1);
    for be in Backend::ALL {
        if only.as_deref().is_some_and(|o| o != be.name()) {
            continue;
        }
        for &(name, m, n, k, rsa, csa, ldb) in &shapes {
            let a = vec![0.5f32; (m - 1) * rsa + (k - 1) * csa + 1];
            let bb = vec![0.25f32; (k - 1) * ldb + n];
            let mut c = vec![0.0f32; m * n];
            let g = Gemm {
                m,
                n,
                k,
                rsa,
                csa,
                ldb,
                ldc: n,
                acc: false,
            };
            let reps = (2e8 / (2.0 * (m * n * k) as f64)) as usize + 10;
            for _ in 0..10 {
                f32::gemm(be, &g, &a, &bb, &mut c);
            }
            let mut best = f64::INFINITY;
            for _ in 0..9 {
                let t0 = std::time::Instant::now();
                for _ in 0..reps {
                    f32::gemm(be, &g, &a, &bb, &mut c);
                }
                best = best.min(t0.elapsed().as_secs_f64());
            }
            let dt = best;
            let gf = 2.0 * (m * n * k) as f64 * reps as f64 / dt / 1e9;
            println!(
                "{:>15} {:<16} {:7.1} GFLOP/s  {:8.2} us",
                be.name(),
                name,
                gf,
                dt / reps as f64 * 1e6
            );
        }
    }
}
