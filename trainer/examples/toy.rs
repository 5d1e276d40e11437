//! Trains the toy double integrator with `--set`-style overrides and prints the curve.
use rsddpg_trainer::toy::DoubleIntegrator;
use rsddpg_trainer::{train, Config, Progress, TrainOptions};
fn main() {
    let mut sets: Vec<String> = vec![
        "obs_scale=[1.0,1.0]".into(),
        "eval_nominal=[0.8,0.0]".into(),
        "eval_states=8".into(),
        "eval_every=5".into(),
        "episode_steps=100".into(),
        "settle_floor_deg=3.0".into(),
    ];
    sets.extend(std::env::args().skip(1));
    let cfg = Config::resolve(None, None, &sets).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    let mut hook = |p: &Progress<'_>| {
        if let Some(e) = p.eval {
            println!(
                "ep {:4} ret {:8.2} eval {:8.2} succ {:.2} ts {:.2} closs {:?} aloss {:?}",
                p.episode,
                p.train_return,
                e.mean_return,
                e.success,
                e.median_settling_time,
                p.critic_loss,
                p.actor_loss
            );
        }
    };
    let s = train(
        &cfg,
        &mut DoubleIntegrator::default(),
        dir.path(),
        TrainOptions {
            stop: None,
            progress: Some(&mut hook),
        },
    )
    .unwrap();
    println!(
        "best {:?} at {:?} in {:.1}s",
        s.best_eval.map(|e| e.mean_return),
        s.best_episode,
        t0.elapsed().as_secs_f64()
    );
}
