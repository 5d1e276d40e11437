//! A task's termination bound in evaluation: a run that leaves it ends
//! there (its trace stops at the terminal state), counts as not settled
//! and not successful, and the summary counts it.

use rsddpg_controller::Controller;
use rsddpg_eval::task::{run_task_episode, TaskProtocol, TaskSpec};
use rsddpg_harness::{Fmu, FmuEnv};
use rsddpg_task::{Task, TaskEnv};

/// Full command, whatever it sees.
struct Full;

impl Controller for Full {
    fn name(&self) -> &str {
        "full"
    }
    fn act(&mut self, _obs: &[f64], u: &mut [f64]) {
        u.fill(1.0);
    }
}

fn protocol(t: &Task) -> TaskProtocol {
    TaskProtocol {
        x0_range: t.x0_range(),
        nominal: t.nominal_x0(),
        x0_names: vec![],
        floor: t.success.floor,
        success_time: t.success.time,
        episode_steps: t.episode_steps(),
        window: TaskProtocol::last_half(t.episode_time),
        params: vec![],
    }
}

#[test]
fn a_run_that_leaves_a_termination_bound_ends_there_and_fails() {
    let root = rsddpg_fixtures::workspace_root();
    let text = std::fs::read_to_string(root.join("tasks/servo.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["termination"] = serde_json::json!([{"variable": "theta", "range": [-1.5, 1.5]}]);
    let task = Task::parse(&v.to_string(), root.join("tasks")).unwrap();
    let fmu = Fmu::open(rsddpg_fixtures::servo_fmu()).unwrap();
    task.check(fmu.model_description()).unwrap();
    let mut env = TaskEnv::new(&task, FmuEnv::new(&fmu, task.env_spec()).unwrap());
    let p = protocol(&task);
    // From θ = 0 towards r = 1 at full command: θ passes 1.5 rad.
    let spec = TaskSpec {
        label: "nominal".into(),
        x0: task.nominal_x0(),
        params: vec![],
    };
    let (m, trace) = run_task_episode(&mut env, &mut Full, &p, &spec, true).unwrap();
    let tr = trace.unwrap();
    let n = tr.state.len();
    eprintln!(
        "terminated after {} steps, θ = {}",
        n - 1,
        tr.state[n - 1][0] + 1.0
    );
    assert!(m.terminated && !m.success && m.settling_time.is_none());
    assert!(
        n < p.episode_steps + 1,
        "the trace stops at the terminal state"
    );
    assert_eq!((tr.t.len(), tr.obs.len(), tr.u.len()), (n, n, n - 1));
    // The error θ − r: the terminal state is past 1.5 rad, the one before not.
    assert!(tr.state[n - 1][0] + 1.0 > 1.5 && tr.state[n - 2][0] + 1.0 <= 1.5);

    // The same run without the bound goes the whole episode.
    let plain = Task::load(&root.join("tasks/servo.json")).unwrap();
    let mut plain_env = TaskEnv::new(&plain, FmuEnv::new(&fmu, plain.env_spec()).unwrap());
    let (m2, tr2) = run_task_episode(&mut plain_env, &mut Full, &p, &spec, true).unwrap();
    assert!(!m2.terminated);
    assert_eq!(tr2.unwrap().state.len(), p.episode_steps + 1);
    // A non-terminated run's metrics serialise as before (no new key).
    assert!(!serde_json::to_string(&m2).unwrap().contains("terminated"));
}
