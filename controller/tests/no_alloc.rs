//! `Policy::act`, `peek`, `act_batch` and `act_raw` / `peek_raw` (through
//! a task io) allocate nothing in the steady
//! state, with and without action history (counted by a global allocator
//! in this test binary): a policy's per-lane histories are sized on the
//! first call with more lanes, or zeroed by reset, never regrown.

use rsddpg_controller::{
    Activation, ActorZero, Controller, IoInput, IoOutput, IoSetpoint, Layer, Policy, PolicyFile,
    TaskIo, ZeroForm,
};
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
        residual_bound: 1.0,
        residual_gate: None,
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

#[test]
fn acting_from_raw_values_does_not_allocate() {
    let mut f = file(2, ZeroForm::Subtract);
    f.io = Some(TaskIo {
        integral: None,
        inputs: (0..6)
            .map(|i| IoInput {
                name: format!("y{i}"),
                plant: format!("y{i}_meas"),
                setpoint: (i < 3).then_some(i),
                wrap: i == 2,
            })
            .collect(),
        setpoints: (0..3)
            .map(|j| IoSetpoint {
                name: format!("r{j}"),
                start: 0.1,
            })
            .collect(),
        outputs: (0..3)
            .map(|k| IoOutput {
                name: format!("u{k}"),
                range: [-2.0, 5.0],
                trim: 0.5,
            })
            .collect(),
    });
    for io in [f.io.clone(), None] {
        let mut p = Policy::new(PolicyFile { io, ..f.clone() }).unwrap();
        let sp = vec![0.2; p.setpoint_dim()];
        let raw = [0.3, -0.2, 3.0, 0.1, 0.0, -0.4];
        let (mut a, mut u) = ([0.0; 3], [0.0; 3]);
        let ((), count) = allocations(|| {
            for _ in 0..5 {
                p.act_raw(&raw, &sp, &mut u);
                p.peek_raw(&raw, &sp, &mut a, &mut u);
            }
        });
        assert_eq!(count, 0, "{count} allocations");
    }
}
