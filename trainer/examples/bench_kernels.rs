//! Update throughput of every kernel backend (rs-ddpg and td3 presets).
use rsddpg_trainer::kernel::Backend;
use rsddpg_trainer::{bench, Preset};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let only = std::env::args().nth(2);
    for preset in [Preset::RsDdpg, Preset::Td3] {
        for be in Backend::ALL {
            if only.as_deref().is_some_and(|o| o != be.name()) {
                continue;
            }
            let mut cfg = preset.config();
            cfg.backend = be;
            let r = bench::bench_updates(&cfg, 6, 3, n, 100_000);
            println!("{}", serde_json::to_string(&r).unwrap());
        }
    }
}
