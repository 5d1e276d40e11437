//! `rsddpg simulate`: one run of an FMU with an optional controller, a
//! zero-order-hold input table and parameter/start-value overrides; writes
//! a trace CSV (`time`, every output, every input) and a JSON sidecar
//! (units, parameter values, GUID) beside it.
//!
//! Without `--controller` the run is open loop: inputs keep their start
//! values unless the input table drives them. Without `--task` too it is a
//! plain simulation of any FMU (`--fmu`), as fmpy's `simulate_fmu`. With a
//! controller the run is a task's closed loop (`--task`, else the built-in
//! quadrotor task): the controller's commands drive the task's actions at
//! every communication point; the table may drive the other inputs (d_x,
//! …) — a table column for an input the controller drives is an error.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use rsddpg_controller::Controller;
use rsddpg_harness::{
    simulate_on_grid, DelayLine, Exchange, Feedback, InputTable, SimOptions, StepGrid,
};

/// Arguments of `rsddpg simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The .fmu to simulate [default: target/fmu/QuadrotorAttitude.fmu, built if missing]
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    /// Feedback controller: zero, pd, cascade, or a policy JSON file
    /// [default: none, open loop]
    #[arg(long, value_name = "zero|pd|cascade|POLICY.json")]
    pub controller: Option<String>,
    /// Input table: a CSV with a `time` column and FMU input names, each row
    /// held until the next (zero-order hold)
    #[arg(long, value_name = "IN.csv")]
    pub input: Option<PathBuf>,
    /// Set a parameter or start value by FMI name (repeatable), e.g.
    /// --set phi0=0.5236 --set disturbance_mode=1
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Stop time, s [default: the FMU's DefaultExperiment stopTime, else 10]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Communication step, s [default: with --task the task's step, else the
    /// FMU's DefaultExperiment stepSize, else 0.01]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Delay the controller by N communication steps: u_k = law(y_(k-N)),
    /// held on [t_k, t_k+1). 0 applies law(y_k) at once (a Gauss-Seidel
    /// master); 1 reproduces a Jacobi master (fmpy's simulate_ssp, OSP
    /// libcosim) running the plant with the RsddpgController FMU
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub controller_delay: usize,
    /// With --controller-delay N: the commands before the first delayed
    /// sample. `initial`: law(y_0), as a master that exchanges the initial
    /// values in initialization mode (libcosim; a read without a step: a
    /// policy's action history does not advance); `zero`: the start values,
    /// u = 0 and the law first sees zero inputs instead of y_0 (fmpy's
    /// simulate_ssp, whose connections all start at 0.0)
    #[arg(
        long,
        value_enum,
        value_name = "initial|zero",
        default_value = "initial"
    )]
    pub controller_delay_fill: DelayFill,
    /// Communication grid. `regular`: t_k = k·dt, h = t_k+1 − t_k (as
    /// fmpy's simulate_fmu); `constant`: every step h = dt exactly, the time
    /// accumulated (as fmpy's simulate_ssp); `nanoseconds`: an integer
    /// nanosecond clock, t_k = k·dt_ns/1e9 (as OSP libcosim). With the
    /// master's grid and --controller-delay 1 the traces equal the master's
    /// run of `rsddpg export-ssp`'s archive bit for bit
    #[arg(
        long,
        value_enum,
        value_name = "regular|constant|nanoseconds",
        default_value = "regular"
    )]
    pub step_grid: Grid,
    /// The trace CSV to write (the sidecar goes beside it, .json)
    #[arg(long, value_name = "TRACE.csv")]
    pub out: PathBuf,
    /// With --task: a setpoint by the task's target name (repeatable), e.g.
    /// --setpoint theta_ref=0.5 [default: the task's nominal setpoints]
    #[arg(long = "setpoint", value_name = "NAME=VALUE")]
    pub setpoint: Vec<String>,
    #[command(flatten)]
    pub task: crate::task::TaskArg,
}

/// `--step-grid` (harness [`StepGrid`]).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grid {
    Regular,
    Constant,
    Nanoseconds,
}

/// What a delayed controller outputs before N samples exist (the
/// harness's [`rsddpg_harness::DelayFill`], the one definition).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum DelayFill {
    /// u_k = law(y_0) for k < N.
    Initial,
    /// u_k = 0 for k < N, and y_0 reads as zeros.
    Zero,
}

impl From<DelayFill> for rsddpg_harness::DelayFill {
    fn from(f: DelayFill) -> Self {
        match f {
            DelayFill::Initial => rsddpg_harness::DelayFill::Initial,
            DelayFill::Zero => rsddpg_harness::DelayFill::Zero,
        }
    }
}

/// A controller delayed by `n` communication steps (see [`Args`]): call k
/// receives y_k and returns u_k = law(y_(k-n)), the controller acting
/// ([`Controller::act`]: its state, a policy's action history, advances)
/// once per step from k = n on, as the controller FMU does in a Jacobi
/// master (one `fmi2DoStep` per step, the outputs read after it). The fill
/// commands before (`initial`: law(y_0), the master's initial exchange,
/// which reads the FMU's outputs without a step) are [`Controller::peek`]s
/// and leave the state alone. For a controller without state this is
/// u_k = law(y_(k-n)) throughout. Which sample, and act or peek, is the
/// harness's [`DelayLine`] (shared with the evaluation's
/// `EpisodeOptions::controller_delay`).
struct Delayed {
    line: DelayLine,
}

impl Delayed {
    fn new(n: usize, fill: DelayFill) -> Self {
        Delayed {
            line: DelayLine::new(n, fill.into()),
        }
    }

    fn act(&mut self, c: &mut dyn Controller, obs: &[f64], u: &mut [f64]) {
        match self.line.exchange(obs) {
            Exchange::Zero => u.fill(0.0),
            Exchange::Peek(y) => c.peek(y, u),
            Exchange::Act(y) => c.act(y, u),
        }
    }
}

/// Parses `NAME=VALUE` (VALUE a number, or true/false).
pub(crate) fn parse_set(s: &str) -> Result<(String, f64)> {
    let Some((name, value)) = s.split_once('=') else {
        bail!("--set {s:?}: expected NAME=VALUE");
    };
    let name = name.trim();
    if name.is_empty() {
        bail!("--set {s:?}: empty name");
    }
    let value = value.trim();
    let v = match value {
        "true" => 1.0,
        "false" => 0.0,
        _ => value
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .with_context(|| format!("--set {name}: {value:?} is not a finite number"))?,
    };
    Ok((name.to_string(), v))
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let input = args
        .input
        .as_deref()
        .map(InputTable::from_csv)
        .transpose()?;
    // Open loop without a task is a plain FMU simulation: any FMU, no task
    // checked against it (the importer's own use). A controller or a
    // setpoint needs a task: `--task`, else the built-in quadrotor task.
    let plain = args.task.task.is_none() && args.controller.is_none() && args.setpoint.is_empty();
    let loaded = if plain {
        None
    } else {
        Some(crate::task::load(
            args.task.task.as_deref(),
            args.fmu.as_deref(),
        )?)
    };
    // A task's controllers see its io; an extension's read the plant's
    // outputs as they are.
    let plant_io = loaded
        .as_ref()
        .and_then(|l| l.extension)
        .map(|e| e.plant_io());
    let io = loaded
        .as_ref()
        .filter(|_| plant_io.is_none())
        .map(|l| l.task.io());
    if io.is_none() && !args.setpoint.is_empty() {
        bail!("--setpoint needs a --task with setpoints (the quadrotor's are 0)");
    }
    let (path, fmu) = match &loaded {
        Some(l) => (l.fmu_path.clone(), l.fmu.clone()),
        None => {
            let path = crate::fmu_path::resolve(args.fmu.as_deref())?;
            let fmu = crate::fmu_path::open(&path)?;
            (path, fmu)
        }
    };
    // `--set NAME=TEXT` sets a String variable as text; everything else is a number.
    let (mut start_values, mut start_strings) = (Vec::new(), Vec::new());
    for s in &args.set {
        let md = fmu.model_description();
        match s.split_once('=') {
            Some((name, text))
                if md
                    .variable(name.trim())
                    .is_ok_and(|v| v.ty == rsddpg_harness::model_description::VarType::String) =>
            {
                start_strings.push((name.trim().to_string(), text.to_string()))
            }
            _ => start_values.push(parse_set(s)?),
        }
    }

    let mut opts = SimOptions::from_default_experiment(&fmu);
    // A task file's run steps at the task's step (its controller's sample
    // time), not the FMU's DefaultExperiment.
    if let Some(l) = loaded.as_ref().filter(|l| l.file.is_some()) {
        opts.dt = l.task.step;
    }
    if let Some(t) = args.t_end {
        opts.t_end = t;
    }
    if let Some(dt) = args.dt {
        opts.dt = dt;
    }
    if !(opts.dt > 0.0 && opts.dt.is_finite()) {
        bail!("--dt must be a positive number of seconds, got {}", opts.dt);
    }
    if !(opts.t_end >= 0.0 && opts.t_end.is_finite()) {
        bail!(
            "--t-end must be a non-negative number of seconds, got {}",
            opts.t_end
        );
    }
    // A task's run starts from its nominal initial state unless --set
    // says otherwise.
    if let Some(loaded) = loaded.as_ref().filter(|_| io.is_some()) {
        for i in &loaded.task.initial {
            if !start_values.iter().any(|(n, _)| n == &i.parameter) {
                start_values.insert(0, (i.parameter.clone(), i.nominal));
            }
        }
    }
    opts.start_values = start_values;
    opts.start_strings = start_strings;
    opts.input = input;

    let mut controller = args
        .controller
        .as_deref()
        .map(|spec| {
            loaded
                .as_ref()
                .expect("a controller loads a task")
                .controller(spec)
                .with_context(|| format!("--controller {spec}"))
        })
        .transpose()?;
    let controller_name = controller.as_ref().map(|c| c.name().to_string());
    let mut setpoints: Vec<f64> = io
        .as_ref()
        .map(|io| io.setpoints.iter().map(|s| s.start).collect())
        .unwrap_or_default();
    for s in &args.setpoint {
        let (name, v) = parse_set(s)?;
        let io = io.as_ref().expect("checked above");
        let Some(i) = io.setpoints.iter().position(|sp| sp.name == name) else {
            let names: Vec<&str> = io.setpoints.iter().map(|s| s.name.as_str()).collect();
            bail!(
                "--setpoint {name}: the task's setpoints are {}",
                names.join(", ")
            );
        };
        setpoints[i] = v;
    }
    if controller.is_none() && args.controller_delay > 0 {
        bail!("--controller-delay needs --controller");
    }
    let setpoints_meta = setpoints.clone();
    let (delay, fill) = (args.controller_delay, args.controller_delay_fill);
    let feedback = controller.as_mut().map(|c| {
        // A fresh episode: a policy's action history starts at zero.
        c.reset();
        let mut delayed = Delayed::new(delay, fill);
        match io.clone() {
            None => {
                let (obs, act) = plant_io
                    .clone()
                    .expect("a task without io has an extension");
                Feedback {
                    obs,
                    act,
                    law: Box::new(move |obs: &[f64], u: &mut [f64]| delayed.act(&mut **c, obs, u)),
                }
            }
            // A task: the controller sees TaskIo::observe of the plant's
            // outputs and the setpoints, its command is actuated onto the
            // inputs' ranges (as in training and in the controller FMU).
            Some(io) => {
                // The observation's integrals advance with the command
                // applied (as TaskEnv's and the controller FMU's).
                let mut x = vec![0.0; io.obs_dim()];
                let mut a = vec![0.0; io.outputs.len()];
                let mut integral = rsddpg_controller::io::IntegralState::new(&io);
                Feedback {
                    obs: io.inputs.iter().map(|i| i.plant.clone()).collect(),
                    act: io.outputs.iter().map(|o| o.name.clone()).collect(),
                    law: Box::new(move |raw: &[f64], u: &mut [f64]| {
                        io.observe_full(&mut integral, raw, &setpoints, &mut x);
                        delayed.act(&mut **c, &x, &mut a);
                        integral.commit(&a);
                        io.actuate(&a, u);
                    }),
                }
            }
        }
    });

    let grid = match args.step_grid {
        Grid::Regular => StepGrid::Regular,
        Grid::Constant => StepGrid::Constant,
        Grid::Nanoseconds => StepGrid::Nanoseconds,
    };
    let mut trace = simulate_on_grid(&fmu, &opts, feedback, grid)
        .with_context(|| format!("simulating {}", path.display()))?;
    trace.meta.insert(
        "controller".into(),
        controller_name
            .map(Into::into)
            .unwrap_or(serde_json::Value::Null),
    );
    trace.meta.insert(
        "input".into(),
        args.input
            .as_ref()
            .map(|p| p.display().to_string().into())
            .unwrap_or(serde_json::Value::Null),
    );
    trace.meta.insert("set".into(), args.set.clone().into());
    if let Some((io, loaded)) = io.as_ref().zip(loaded.as_ref()) {
        trace
            .meta
            .insert("task".into(), loaded.task.name.clone().into());
        let sp: serde_json::Map<String, serde_json::Value> = io
            .setpoints
            .iter()
            .zip(&setpoints_meta)
            .map(|(s, v)| (s.name.clone(), (*v).into()))
            .collect();
        trace.meta.insert("setpoints".into(), sp.into());
    }
    if args.step_grid != Grid::Regular {
        let grid = format!("{:?}", args.step_grid).to_lowercase();
        trace.meta.insert("step_grid".into(), grid.into());
    }
    if args.controller.is_some() {
        trace
            .meta
            .insert("controller_delay".into(), args.controller_delay.into());
        if args.controller_delay > 0 {
            let fill = format!("{:?}", args.controller_delay_fill).to_lowercase();
            trace
                .meta
                .insert("controller_delay_fill".into(), fill.into());
        }
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    trace.write(&args.out)?;
    if let Some(stop) = &trace.stopped_early {
        eprintln!("simulate: stopped early: {}", stop.message);
    }
    eprintln!(
        "wrote {} ({} rows) and {}",
        args.out.display(),
        trace.n_rows(),
        rsddpg_harness::Trace::sidecar_path(&args.out).display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{parse_set, DelayFill, Delayed};
    use rsddpg_controller::Controller;

    /// law(y) = 10·y + 1 (so law(0) ≠ 0 shows where zeros were read), plus
    /// 100 per earlier `act` when `stateful` (a state that `peek` reads and
    /// does not advance, as a policy's action history).
    struct Law {
        stateful: bool,
        acts: f64,
    }

    impl Controller for Law {
        fn name(&self) -> &str {
            "law"
        }
        fn act(&mut self, y: &[f64], u: &mut [f64]) {
            self.peek(y, u);
            self.acts += 1.0;
        }
        fn peek(&mut self, y: &[f64], u: &mut [f64]) {
            u[0] = 10.0 * y[0]
                + 1.0
                + if self.stateful {
                    100.0 * self.acts
                } else {
                    0.0
                };
        }
    }

    fn run_law(n: usize, fill: DelayFill, stateful: bool) -> Vec<f64> {
        let mut d = Delayed::new(n, fill);
        let mut c = Law {
            stateful,
            acts: 0.0,
        };
        (0..5)
            .map(|k| {
                let mut u = [f64::NAN];
                d.act(&mut c, &[k as f64 + 1.0], &mut u);
                u[0]
            })
            .collect()
    }

    fn run(n: usize, fill: DelayFill) -> Vec<f64> {
        run_law(n, fill, false)
    }

    #[test]
    fn a_stateful_controller_acts_once_per_step_and_the_fill_only_peeks() {
        // y_k = k + 1; the state adds 100 per earlier act.
        assert_eq!(
            run_law(0, DelayFill::Initial, true),
            [11.0, 121.0, 231.0, 341.0, 451.0]
        );
        // libcosim: u_0 = the initial exchange's read (no step), then one
        // act per step on y_(k-1).
        assert_eq!(
            run_law(1, DelayFill::Initial, true),
            [11.0, 11.0, 121.0, 231.0, 341.0]
        );
        // fmpy simulate_ssp: u_0 = 0, u_1 = act(0), u_k = act(y_(k-1)).
        assert_eq!(
            run_law(1, DelayFill::Zero, true),
            [0.0, 1.0, 121.0, 231.0, 341.0]
        );
        assert_eq!(
            run_law(2, DelayFill::Initial, true),
            [11.0, 11.0, 11.0, 121.0, 231.0]
        );
    }

    #[test]
    fn delayed_law_reproduces_the_masters_exchanges() {
        // y_k = k + 1.
        assert_eq!(run(0, DelayFill::Initial), [11.0, 21.0, 31.0, 41.0, 51.0]);
        // libcosim: u_0 = law(y_0), u_k = law(y_(k-1)).
        assert_eq!(run(1, DelayFill::Initial), [11.0, 11.0, 21.0, 31.0, 41.0]);
        // fmpy simulate_ssp: u_0 = 0, u_1 = law(0), u_k = law(y_(k-1)).
        assert_eq!(run(1, DelayFill::Zero), [0.0, 1.0, 21.0, 31.0, 41.0]);
        assert_eq!(run(2, DelayFill::Initial), [11.0, 11.0, 11.0, 21.0, 31.0]);
    }

    #[test]
    fn set_parses_numbers_and_booleans() {
        assert_eq!(parse_set("Ixx=0.01").unwrap(), ("Ixx".into(), 0.01));
        assert_eq!(parse_set(" phi0 = -0.5 ").unwrap(), ("phi0".into(), -0.5));
        assert_eq!(parse_set("flag=true").unwrap().1, 1.0);
        assert!(parse_set("Ixx").is_err());
        assert!(parse_set("=1").is_err());
        assert!(parse_set("Ixx=abc").is_err());
        assert!(parse_set("Ixx=nan").is_err());
    }
}
