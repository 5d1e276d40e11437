//! The plant's input dead time, measured: how many control steps pass
//! before a change of a command first shows in what the controller
//! observes. A policy that sees only the present observation cannot know
//! the commands still in flight through such a delay; one that also sees
//! its last d commands can (the trainer's `action_history`). A task that
//! does not set `action_history` gets the measured d (docs/tasks.md).

use rsddpg_harness::Env;

/// The dead time of `env` in control steps from the initial state `x0`
/// with the parameter overrides `params`:
/// for each command in turn, the run with that command at 0.5 (the others
/// at 0) against the run with every command at 0, both from the same
/// reset. The first step whose observation differs (bit for bit: both
/// runs are the same deterministic simulation, sensor noise included)
/// is step k; the command's dead time is k − 1 (0: the first step already
/// shows it). The plant's is the largest over the commands; None when no
/// command shows within `max_steps` + 1 steps (or the environment fails).
pub fn input_dead_time<E: Env>(
    env: &mut E,
    x0: &[f64],
    params: &[(&str, f64)],
    max_steps: usize,
) -> Option<usize> {
    let (od, ad) = (env.obs_dim(), env.act_dim());
    let steps = max_steps + 1;
    let mut run = |action: &[f64]| -> Option<Vec<f64>> {
        let mut obs = vec![0.0; od];
        env.reset(x0, params, &mut obs).ok()?;
        let mut trace = Vec::with_capacity(steps * od);
        for _ in 0..steps {
            env.step(action, &mut obs).ok()?;
            trace.extend_from_slice(&obs);
        }
        Some(trace)
    };
    let reference = run(&vec![0.0; ad])?;
    let mut dead = None;
    for j in 0..ad {
        let mut a = vec![0.0; ad];
        a[j] = 0.5;
        let Some(trace) = run(&a) else { continue };
        let first = trace
            .chunks(od)
            .zip(reference.chunks(od))
            .position(|(x, r)| x.iter().zip(r).any(|(p, q)| p.to_bits() != q.to_bits()));
        // None < Some: the largest dead time of the commands that show.
        dead = dead.max(first);
    }
    dead
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order lag behind a pure delay of `delay` steps on its one
    /// input, observed directly.
    struct Delayed {
        delay: usize,
        queue: Vec<f64>,
        y: f64,
    }

    impl Env for Delayed {
        type Error = std::io::Error;
        fn obs_dim(&self) -> usize {
            1
        }
        fn act_dim(&self) -> usize {
            1
        }
        fn dt(&self) -> f64 {
            1.0
        }
        fn reset(
            &mut self,
            x0: &[f64],
            _: &[(&str, f64)],
            obs: &mut [f64],
        ) -> Result<(), Self::Error> {
            self.queue = vec![0.0; self.delay];
            self.y = x0[0];
            obs[0] = self.y;
            Ok(())
        }
        fn step(&mut self, a: &[f64], obs: &mut [f64]) -> Result<(), Self::Error> {
            self.queue.push(a[0]);
            let u = self.queue.remove(0);
            self.y += 0.1 * (u - self.y);
            obs[0] = self.y;
            Ok(())
        }
        fn state(&mut self, out: &mut [f64]) -> Result<(), Self::Error> {
            out[0] = self.y;
            Ok(())
        }
    }

    #[test]
    fn measures_a_pure_delay_in_steps() {
        for delay in [0, 1, 3, 7] {
            let mut env = Delayed {
                delay,
                queue: Vec::new(),
                y: 0.0,
            };
            assert_eq!(
                input_dead_time(&mut env, &[0.3], &[], 10),
                Some(delay),
                "{delay}"
            );
        }
        let mut slow = Delayed {
            delay: 12,
            queue: Vec::new(),
            y: 0.0,
        };
        assert_eq!(
            input_dead_time(&mut slow, &[0.0], &[], 10),
            None,
            "longer than the probe"
        );
    }
}
