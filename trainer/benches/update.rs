//! Criterion benchmarks: one gradient update per preset and kernel backend
//! (batch 128, actor 6→256→128→3, critic 9→256→128→1), and the largest
//! matrix product of an update on each backend.
//!
//! `cargo bench -p rsddpg-trainer`; `rsddpg bench train` prints the same
//! update throughput as one JSON line.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rsddpg_trainer::agent::{Agent, AgentParams};
use rsddpg_trainer::kernel::{Backend, Gemm, Scalar};
use rsddpg_trainer::replay::ReplayBuffer;
use rsddpg_trainer::Preset;

fn filled_buffer(n: usize, rng: &mut impl Rng) -> ReplayBuffer {
    let mut rb = ReplayBuffer::new(n, 6, 3);
    for _ in 0..n {
        let o: [f32; 6] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
        let o2: [f32; 6] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
        let a: [f32; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
        rb.push(&o, &a, rng.gen_range(0.0..2.0), &o2, false);
    }
    rb
}

fn updates(c: &mut Criterion) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let rb = filled_buffer(50_000, &mut rng);
    let mut g = c.benchmark_group("update");
    g.sample_size(20);
    for preset in [Preset::RsDdpg, Preset::Td3] {
        for be in [Backend::Hand, Backend::MatrixMultiply, Backend::Gemm] {
            let cfg = rsddpg_trainer::Config {
                backend: be,
                ..preset.config()
            };
            let mut agent = Agent::<f32>::new(AgentParams::from_config(&cfg, 6, 3), &mut rng);
            g.throughput(Throughput::Elements(1));
            g.bench_function(format!("{}/{}", preset.name(), be.name()), |b| {
                b.iter(|| agent.update(&rb, &mut rng))
            });
        }
    }
    g.finish();
}

fn gemm_256x128(c: &mut Criterion) {
    // The 256→128 layer's forward on a batch of 128: C(128×128) = W(128×256)·X(256×128).
    let (m, n, k) = (128, 128, 256);
    let a = vec![0.5f32; m * k];
    let b = vec![0.25f32; k * n];
    let mut out = vec![0.0f32; m * n];
    let gm = Gemm {
        m,
        n,
        k,
        rsa: k,
        csa: 1,
        ldb: n,
        ldc: n,
        acc: false,
    };
    let mut g = c.benchmark_group("gemm 128x128x256");
    g.throughput(Throughput::Elements((2 * m * n * k) as u64));
    for be in Backend::ALL {
        g.bench_function(be.name(), |bch| {
            bch.iter(|| f32::gemm(be, &gm, &a, &b, &mut out))
        });
    }
    g.finish();
}

/// Criterion's generated entry point, kept private (missing_docs).
mod group {
    use super::*;
    criterion_group!(benches, updates, gemm_256x128);
}
criterion_main!(group::benches);
