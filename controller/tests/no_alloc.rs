//! `Policy::act`, `peek` and `act_batch` allocate nothing in the steady
//! state, with and without action history (counted by a global allocator
//! in this test binary): a policy's per-lane histories are sized on the
//! first call with more lanes, or zeroed by reset, never regrown.

use rsddpg_controller::{Activation, ActorZero, Controller, Layer, Policy, PolicyFile, ZeroForm};
use rsddpg_fixtures::{allocations, CountingAlloc};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

fn file(k: usize, form: ZeroForm) -> PolicyFile {
    let dims = [6 + 3 * k, 24, 3];
    let layers = dims
        .windows(2)
        .enumerate()
        .map(|(i, d)| Layer {
            inputs: d[0],
            outputs: d[1],
            activation: if i == 1 {
                Activation::Linear
            } else {
                Activation::Relu
            },
            weights: (0..d[0] * d[1])
                .map(|j| ((j * 37 % 19) as f32 / 9.5 - 1.0) * 0.5)
                .collect(),
            bias: (0..d[1]).map(|j| (j as f32 * 0.1).sin() * 0.1).collect(),
        })
        .collect();
    PolicyFile {
        format: rsddpg_controller::policy::FORMAT.into(),
        obs_scale: vec![0.52, 0.52, 0.79, 1.0, 1.0, 1.0],
        layers,
        actor_zero: Some(ActorZero {
            form,
            x_ref: vec![0.0; 6 + 3 * k],
            activation: Activation::Tanh,
        }),
        base: None,
        history: k,
        io: None,
        meta: serde_json::json!({}),
    }
}

#[test]
fn acting_does_not_allocate_with_or_without_history() {
    for k in [0, 2] {
        for form in [ZeroForm::Subtract, ZeroForm::Odd] {
            let mut p = Policy::new(file(k, form)).unwrap();
            let n = 37;
            let obs: Vec<f64> = (0..n * 6).map(|i| (i as f64 * 0.3).sin()).collect();
            let mut u = vec![0.0; n * 3];
            // The first batch sizes the lanes.
            p.act_batch(n, &obs, &mut u);
            let ((), count) = allocations(|| {
                for step in 0..5 {
                    if step == 3 {
                        p.reset();
                    }
                    p.act_batch(n, &obs, &mut u);
                    p.act_batch(5, &obs[..30], &mut u[..15]);
                    let mut one = [0.0; 3];
                    p.act(&obs[..6], &mut one);
                    p.peek(&obs[6..12], &mut one);
                }
            });
            assert_eq!(count, 0, "k {k} {form:?}: {count} allocations");
        }
    }
}
