//! The generic task evaluation ([`rsddpg_eval::task`]) on the quadrotor
//! agrees with the quadrotor's own scenarios: the same starts, settling
//! times, success and smoothness, bit for bit (tested on the pure-Rust
//! stand-in plant).

#[cfg(test)]
mod tests {
    use rsddpg_controller::Controller;
    use rsddpg_eval::task::{evaluate_task, TaskProtocol};

    use crate::scenario::{monte_carlo_states, NOMINAL_X0, STATE_SCALE};
    use crate::testenv::ToyPlant;

    fn quadrotor_protocol() -> TaskProtocol {
        TaskProtocol {
            x0_range: STATE_SCALE.iter().map(|c| [-c, *c]).collect(),
            nominal: NOMINAL_X0.to_vec(),
            x0_names: vec![],
            floor: rsddpg_task::FLOOR_NOMINAL,
            success_time: rsddpg_task::SUCCESS_TIME,
            episode_steps: 1000,
            window: TaskProtocol::last_half(10.0),
            params: vec![],
        }
    }

    #[test]
    fn the_task_draws_are_the_quadrotor_scenarios_states_for_its_ranges() {
        let quad = quadrotor_protocol();
        let mc = quad.monte_carlo_x0(2027, 200);
        for (a, b) in mc.iter().zip(monte_carlo_states(2027, 200)) {
            assert_eq!(a[..], b[..]);
        }
    }

    #[test]
    fn on_the_quadrotor_stand_in_the_task_metrics_are_the_scenarios() {
        // The quadrotor as a task (x0 = phi0..r0 in ±c, η the first three
        // state values): the same starts, settling times, success and
        // smoothness as the monte-carlo and nominal scenarios, bit for bit.
        use crate::runner::run_all;
        use crate::scenario::{Scenario, ScenarioOptions};
        use rsddpg_controller::quadrotor::Pd;
        let p = quadrotor_protocol();
        let pd = || Ok(Box::new(Pd::default()) as Box<dyn Controller + Send>);
        let ev =
            evaluate_task(&p, 2027, 12, 2, &|_| false, || Ok(ToyPlant::default()), pd).unwrap();
        let opts = ScenarioOptions {
            runs: Some(12),
            seed: 2027,
            ..Default::default()
        };
        let mut quad = Vec::new();
        for sc in [Scenario::Nominal, Scenario::MonteCarlo] {
            let plan = sc.plan(&opts).unwrap();
            quad.extend(
                run_all(
                    &plan.specs,
                    &plan.episode,
                    2,
                    &|_| false,
                    || Ok(ToyPlant::default()),
                    pd,
                )
                .unwrap(),
            );
        }
        assert_eq!(quad.len(), ev.runs.len());
        for (a, b) in ev.runs.iter().zip(&quad) {
            let m = &a.metrics;
            assert_eq!(a.spec.x0[..], b.spec.x0[..], "{}", a.spec.label);
            assert_eq!(m.settling_time, b.metrics.settling_time, "{}", a.spec.label);
            assert_eq!(m.success, b.metrics.success());
            assert_eq!(m.u_mean_abs, b.metrics.u_mean_abs);
            assert_eq!(m.u_tv, b.metrics.u_tv);
            assert!(m.settling_time.is_some());
        }
    }
}
