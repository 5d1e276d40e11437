//! The QuadrotorAttitude plant as the MDP of SPEC §2 sees it: which FMU
//! variables are observed, actuated and initialised, and the control step;
//! and the built-in quadrotor task ([`task`], `tasks/quadrotor.json`).
//! (The generic layers — the importer, the task crate, the trainer, the
//! evaluation — know no quadrotor: this is where its [`EnvSpec`] is made.)

use std::path::Path;

use rsddpg_harness::EnvSpec;
use rsddpg_task::Task;

/// The quadrotor's task file (`tasks/quadrotor.json`), built into the
/// binaries: the task of every command run without `--task`.
pub const TASK_JSON: &str = include_str!("../../tasks/quadrotor.json");

/// The built-in quadrotor task ([`TASK_JSON`]), its paths relative to
/// `tasks/` under `workspace` (where the repository keeps it).
pub fn task(workspace: &Path) -> Task {
    Task::parse(TASK_JSON, workspace.join("tasks")).expect("the built-in quadrotor task parses")
}

/// 1° in rad.
pub const DEG: f64 = std::f64::consts::PI / 180.0;

/// Observed outputs, in observation order: the plant's measured attitude
/// η = (φ, θ, ψ) rad and rates ω = (p, q, r) rad/s — the true values plus
/// the sensor noise (`sensor_noise_angle`, `sensor_noise_rate`; at the
/// defaults, σ = 0, they equal [`STATE`] bit for bit). What a controller sees.
pub const OBS: [&str; 6] = [
    "phi_meas",
    "theta_meas",
    "psi_meas",
    "p_meas",
    "q_meas",
    "r_meas",
];
/// The true state, in observation order: what the reward and every metric
/// score ([`OBS`] without the sensor noise).
pub const STATE: [&str; 6] = ["phi", "theta", "psi", "p", "q", "r"];
/// Actuated inputs, in action order (dimensionless, [−1, 1]).
pub const ACT: [&str; 3] = ["u_x", "u_y", "u_z"];
/// The parameters that receive the initial state x0, in x0 (= observation) order.
pub const X0_PARAMS: [&str; 6] = ["phi0", "theta0", "psi0", "p0", "q0", "r0"];
/// The applied-torque outputs τ (N·m), in axis order.
pub const TORQUE: [&str; 3] = ["tau_x", "tau_y", "tau_z"];
/// The inertia parameters (kg·m²), in axis order.
pub const INERTIA: [&str; 3] = ["Ixx", "Iyy", "Izz"];
/// The plant's default inertia (Ixx, Iyy, Izz), kg·m² (SPEC §1).
pub const DEFAULT_INERTIA: [f64; 3] = [7.5e-3, 7.5e-3, 1.3e-2];
/// The default torque limits `tau_max_x/y/z` (SPEC §1), N·m.
pub const DEFAULT_TAU_MAX: [f64; 3] = [0.2, 0.2, 0.1];
/// The control (communication) step of the MDP, s.
pub const DT: f64 = 0.01;
/// The episode length, s (1000 control steps; no early termination).
pub const EPISODE_TIME: f64 = 10.0;

/// The nominal initial state (30°, −20°, 45°, 0, 0, 0) of SPEC §4.
pub const NOMINAL_X0: [f64; 6] = [30.0 * DEG, -20.0 * DEG, 45.0 * DEG, 0.0, 0.0, 0.0];
/// The initial-state scale c = (30°, 30°, 45°, 1, 1, 1 rad/s) of SPEC §2:
/// x0 = λ · c ⊙ U(−1, 1)⁶, and the network input is obs / c.
pub const STATE_SCALE: [f64; 6] = [30.0 * DEG, 30.0 * DEG, 45.0 * DEG, 1.0, 1.0, 1.0];

/// The name a task file declares (`"extension": "quadrotor"`) to have the
/// quadrotor's scenarios, baselines, figures and report.
pub const EXTENSION: &str = "quadrotor";

/// Whether `t` poses the built-in task's control problem, so that the
/// quadrotor's scenarios, baselines and figures apply to it: equal to the
/// built-in task but for its name, description, FMU path (checked against
/// its own FMU) and training layers (`reward`, `randomize`, `config`: how
/// a policy is trained, not the plant's interface or the metric; e.g.
/// `tasks/quadrotor-ideal.json`). Err: what differs, one field per line.
pub fn serves(t: &Task) -> Result<(), String> {
    let builtin = task(Path::new("."));
    let mut other = t.clone();
    other.dir = builtin.dir.clone();
    other.fmu = builtin.fmu.clone();
    other.name = builtin.name.clone();
    other.description = builtin.description.clone();
    other.reward = builtin.reward.clone();
    other.randomize = builtin.randomize.clone();
    other.config = builtin.config.clone();
    if other == builtin {
        return Ok(());
    }
    let (a, b) = (
        serde_json::to_value(&other).expect("a task serialises"),
        serde_json::to_value(&builtin).expect("a task serialises"),
    );
    let keys: Vec<String> = match (a, b) {
        (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
            let mut k: Vec<String> = a
                .iter()
                .filter(|(k, v)| b.get(*k) != Some(v))
                .map(|(k, _)| k.clone())
                .chain(b.keys().filter(|k| !a.contains_key(*k)).cloned())
                .collect();
            k.sort();
            k.dedup();
            k
        }
        _ => Vec::new(),
    };
    Err(format!(
        "its {} differ from the built-in quadrotor task's (tasks/quadrotor.json); only the name, \
         description, fmu and the training layers (reward, randomize, config) may",
        keys.join(", ")
    ))
}

/// The quadrotor's MDP as trainer config keys (`--set` form), for a run on
/// the bare FMU environment ([`env_spec`]) without the task's layer: the
/// observation scale c and the nominal evaluation state. (A run through the
/// task gets them from the task file.)
pub fn config_sets() -> Vec<String> {
    let json = |v: &[f64]| serde_json::to_string(v).expect("numbers serialise");
    vec![
        format!("obs_scale={}", json(&STATE_SCALE)),
        format!("eval_nominal={}", json(&NOMINAL_X0)),
    ]
}

/// SPEC §2 on QuadrotorAttitude as an [`EnvSpec`]: observe [`OBS`],
/// actuate [`ACT`], start from [`X0_PARAMS`], step [`DT`].
pub fn env_spec() -> EnvSpec {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    EnvSpec {
        obs: s(&OBS),
        state: s(&STATE),
        act: s(&ACT),
        x0_params: s(&X0_PARAMS),
        dt: DT,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rsddpg_harness::Fmu;

    #[test]
    fn the_built_in_task_is_the_file_and_fits_the_plant() {
        let root = rsddpg_fixtures::workspace_root();
        let t = task(&root);
        let file = Task::load(&root.join("tasks/quadrotor.json")).unwrap();
        assert_eq!(file, t);
        let fmu = Fmu::open(rsddpg_fixtures::plant_fmu()).expect("the plant FMU opens");
        assert_eq!(t.check(fmu.model_description()), Ok(()));
    }

    #[test]
    fn the_extension_serves_the_quadrotor_tasks_and_names_what_differs() {
        let root = rsddpg_fixtures::workspace_root();
        for f in ["tasks/quadrotor.json", "tasks/quadrotor-ideal.json"] {
            let t = Task::load(&root.join(f)).unwrap();
            assert_eq!(t.extension.as_deref(), Some(EXTENSION), "{f}");
            assert_eq!(serves(&t), Ok(()), "{f}");
        }
        let mut t = task(&root);
        t.observations[0].scale = 1.0;
        t.success.time = 2.0;
        let e = serves(&t).unwrap_err();
        assert!(e.starts_with("its observations, success differ"), "{e}");
    }

    #[test]
    fn the_task_is_the_spec_tables() {
        let t = task(&rsddpg_fixtures::workspace_root());
        assert_eq!(
            t.env_spec(),
            env_spec(),
            "observe OBS, score STATE, drive ACT, start X0_PARAMS"
        );
        assert_eq!(t.episode_steps(), 1000);
        // Bit for bit the constants the scenarios use.
        let scales: Vec<f64> = t.observations.iter().map(|o| o.scale).collect();
        assert_eq!(scales, STATE_SCALE);
        assert_eq!(t.nominal_x0(), NOMINAL_X0);
        for ([lo, hi], c) in t.x0_range().into_iter().zip(STATE_SCALE) {
            assert_eq!((lo, hi), (-c, c));
            assert_eq!((0.5 * (lo + hi), 0.5 * (hi - lo)), (0.0, c));
        }
        assert_eq!(t.success.floor, 0.5f64.to_radians());
        // The controller FMU keeps today's input names.
        let io = t.io();
        let names: Vec<&str> = io.inputs.iter().map(|i| i.name.as_str()).collect();
        assert_eq!(names, STATE);
    }

    #[test]
    fn the_spec_is_the_tables() {
        let s = env_spec();
        assert_eq!(s.obs, OBS);
        assert_eq!(s.state, STATE);
        for (o, x) in OBS.iter().zip(STATE) {
            assert_eq!(*o, format!("{x}_meas"), "the measured value of each state");
        }
        assert_eq!(s.act, ACT);
        assert_eq!(s.x0_params.len(), s.obs.len());
        assert_eq!(s.dt, 0.01);
        assert!((EPISODE_TIME / DT - 1000.0).abs() < 1e-9);
    }
}
