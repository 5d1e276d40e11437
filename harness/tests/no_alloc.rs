//! `FmuEnv::step` (set the action, fmi2DoStep, read the observation)
//! allocates nothing on the importer's side, counted by a global allocator
//! in this test binary. (The FMU is a separate shared library with its own
//! allocator; the plant's side is proven in fmu/tests/no_alloc.rs.)

use rsddpg_fixtures::{allocations, plant_fmu, CountingAlloc};
use rsddpg_harness::{Env, Fmu, FmuEnv};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn fmu_env_step_does_not_allocate() {
    let fmu = Fmu::open(plant_fmu()).unwrap();
    let mut env = FmuEnv::new(&fmu, rsddpg_quadrotor::plant::env_spec()).unwrap();
    let mut obs = [0.0; 6];
    env.reset(&[0.3, -0.2, 0.1, 0.0, 0.0, 0.0], &[], &mut obs)
        .unwrap();
    env.step(&[0.0; 3], &mut obs).unwrap();
    let ((), n) = allocations(|| {
        for k in 0..500 {
            let u = [0.2, -0.1, if k % 2 == 0 { 0.05 } else { -0.05 }];
            env.step(&u, &mut obs).unwrap();
        }
    });
    assert_eq!(n, 0, "500 FmuEnv::step calls allocated {n} times");
    assert!(obs.iter().all(|v| v.is_finite()));
    // The counter works.
    let (v, n) = allocations(|| vec![0u8; 16]);
    assert!(n > 0 && v.len() == 16, "the counting allocator counts");
}
