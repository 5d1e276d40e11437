//! `Agent::update` (sample a minibatch, critic and actor passes, Adam,
//! Polyak) allocates nothing once the agent is built, counted by a global
//! allocator in this test binary, for every preset.

use rand::{Rng, SeedableRng};
use rsddpg_fixtures::{allocations, CountingAlloc};
use rsddpg_trainer::agent::{Agent, AgentParams};
use rsddpg_trainer::replay::ReplayBuffer;
use rsddpg_trainer::Preset;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn agent_update_does_not_allocate() {
    // Every preset, and the default one with the action history and both
    // CAPS terms (the wider actor pass and its noise draws).
    let mut configs: Vec<_> = Preset::ALL.iter().map(|p| p.config()).collect();
    configs.push(rsddpg_trainer::Config {
        action_history: 2,
        caps_temporal: 0.5,
        caps_spatial: 0.5,
        ..Preset::RsDdpg.config()
    });
    for mut cfg in configs {
        // Six observations, three commands (the quadrotor's widths).
        cfg.obs_scale = vec![1.0; 6];
        let preset = cfg.preset;
        let (od, ad) = (cfg.input_dim(cfg.obs_scale.len(), 3), 3);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut agent = Agent::<f32>::new(
            AgentParams::from_config(&cfg, cfg.obs_scale.len(), ad),
            &mut rng,
        );
        let fill = 4 * cfg.batch_size;
        let mut rb = ReplayBuffer::new(fill, od, ad);
        for _ in 0..fill {
            let o: Vec<f32> = (0..od).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let o2: Vec<f32> = (0..od).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let a: Vec<f32> = (0..ad).map(|_| rng.gen_range(-1.0..1.0)).collect();
            rb.push(&o, &a, rng.gen_range(0.0..2.0), &o2, false);
        }
        // One update first: anything sized lazily on first use is not the
        // hot loop's business.
        agent.update(&rb, &mut rng);
        // Enough updates to pass several delayed actor updates.
        let n_updates = 2 * cfg.policy_delay.max(1) + 3;
        let ((), n) = allocations(|| {
            for _ in 0..n_updates {
                agent.update(&rb, &mut rng);
            }
        });
        assert_eq!(
            n,
            0,
            "{}: {n_updates} Agent::update calls allocated {n} times",
            preset.name()
        );
    }
}
