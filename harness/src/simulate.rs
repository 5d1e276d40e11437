//! Whole-run simulation: an FMU, optional feedback, an input table and
//! start values in; a [`Trace`] (CSV + JSON sidecar) out.
//!
//! # Timing convention (the same as fmpy's `simulate_fmu`)
//! Communication point k is at t_k = k·dt (the last one at t_end, shortened
//! if t_end is off the grid). Row k of the trace holds
//! - the outputs as the FMU reports them at t_k, *before* the inputs for
//!   [t_k, t_k+1) are set — so a direct-feedthrough output such as tau_x
//!   reflects the inputs of the previous step (at row 0, the inputs set
//!   before fmi2ExitInitializationMode: the table's, and the start values
//!   of the inputs the feedback drives);
//! - the inputs applied from t_k on (feedback computed from row k's
//!   observation, table values at t_k).
//!
//! The input table is a zero-order hold in continuous time: a row's values
//! hold from its time to the next row's. A row time strictly inside a
//! communication step splits that step (fmi2DoStep to the edge, new inputs,
//! fmi2DoStep to the grid point), as fmpy does; rows are recorded only on
//! the grid. Times are compared like Python's `math.isclose` (relative
//! 1e-9), so an edge at 0.3 is on the grid point 30·0.01.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result, Status};
use crate::fmu::Fmu;
use crate::instance::Instance;
use crate::model_description::{Causality, Initial, ScalarVariable, Value, VarType, Variability};

/// Python's `math.isclose(a, b)` with its default rel_tol 1e-9.
pub fn time_close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// A zero-order-hold input table: `time` plus one column per variable.
#[derive(Debug, Clone, PartialEq)]
pub struct InputTable {
    names: Vec<String>,
    times: Vec<f64>,
    /// rows × names, row-major.
    values: Vec<f64>,
}

impl InputTable {
    /// A table from columns; `rows[i]` holds one value per name. Times must
    /// be finite and strictly increasing.
    pub fn new(names: Vec<String>, times: Vec<f64>, rows: Vec<Vec<f64>>) -> Result<Self> {
        let bad = |m: String| Error::InvalidArgument(format!("input table: {m}"));
        if times.is_empty() {
            return Err(bad("no rows".into()));
        }
        if times.len() != rows.len() {
            return Err(bad(format!(
                "{} times but {} rows",
                times.len(),
                rows.len()
            )));
        }
        for (i, w) in times.windows(2).enumerate() {
            if w[1] <= w[0] || w[1].is_nan() || time_close(w[0], w[1]) {
                return Err(bad(format!(
                    "times must increase strictly: row {} has t = {} after {}",
                    i + 2,
                    w[1],
                    w[0]
                )));
            }
        }
        if let Some(t) = times.iter().find(|t| !t.is_finite()) {
            return Err(bad(format!("time {t} is not finite")));
        }
        let mut values = Vec::with_capacity(rows.len() * names.len());
        for (i, r) in rows.iter().enumerate() {
            if r.len() != names.len() {
                return Err(bad(format!(
                    "row {} has {} values for {} columns",
                    i + 1,
                    r.len(),
                    names.len()
                )));
            }
            values.extend_from_slice(r);
        }
        Ok(Self {
            names,
            times,
            values,
        })
    }

    /// Reads a CSV with a header `time,NAME,...` (numbers only).
    pub fn from_csv(path: &Path) -> Result<Self> {
        let bad = |m: String| Error::InvalidArgument(format!("{}: {m}", path.display()));
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_path(path)
            .map_err(|e| bad(e.to_string()))?;
        let header = rdr.headers().map_err(|e| bad(e.to_string()))?.clone();
        if header.get(0) != Some("time") {
            return Err(bad("the first column must be named 'time'".into()));
        }
        let names: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
        if names.is_empty() {
            return Err(bad("no input columns besides 'time'".into()));
        }
        let mut times = Vec::new();
        let mut rows = Vec::new();
        for (i, rec) in rdr.records().enumerate() {
            let rec = rec.map_err(|e| bad(e.to_string()))?;
            let mut nums = Vec::with_capacity(rec.len());
            for (j, field) in rec.iter().enumerate() {
                let x: f64 = field.parse().map_err(|_| {
                    bad(format!(
                        "line {}: '{field}' in column '{}' is not a number",
                        i + 2,
                        header.get(j).unwrap_or("?")
                    ))
                })?;
                nums.push(x);
            }
            times.push(nums[0]);
            rows.push(nums[1..].to_vec());
        }
        Self::new(names, times, rows).map_err(|e| bad(e.to_string()))
    }

    /// Column names (without `time`).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Row times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The row in force at `t`: the last one whose time is ≤ t (or close to
    /// it); the first row before the table starts.
    fn row_at(&self, t: f64) -> usize {
        let n = self
            .times
            .partition_point(|&ti| ti < t || time_close(ti, t));
        n.saturating_sub(1)
    }

    /// The values in force at `t` (zero-order hold).
    pub fn values_at(&self, t: f64) -> &[f64] {
        let r = self.row_at(t);
        let w = self.names.len();
        &self.values[r * w..(r + 1) * w]
    }

    /// Row times strictly inside (t0, t1), not close to either end.
    fn edges_between(&self, t0: f64, t1: f64) -> impl Iterator<Item = f64> + '_ {
        self.times
            .iter()
            .copied()
            .filter(move |&e| e > t0 && e < t1 && !time_close(e, t0) && !time_close(e, t1))
    }
}

/// A control law: observation in, command out.
pub type Law<'a> = Box<dyn FnMut(&[f64], &mut [f64]) + 'a>;

/// Closed-loop feedback: reads `obs` (Real variables) at each communication
/// point and writes `act` (Real inputs) for the next step.
pub struct Feedback<'a> {
    /// Observed Real variables.
    pub obs: Vec<String>,
    /// Driven Real inputs.
    pub act: Vec<String>,
    /// The control law: observation in, command out.
    pub law: Law<'a>,
}

impl std::fmt::Debug for Feedback<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Feedback")
            .field("obs", &self.obs)
            .field("act", &self.act)
            .finish_non_exhaustive()
    }
}

/// What to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Stop time, s (start is 0).
    pub t_end: f64,
    /// Communication step, s.
    pub dt: f64,
    /// Start values and parameters by name, set before
    /// fmi2EnterInitializationMode.
    pub start_values: Vec<(String, f64)>,
    /// Start values and parameters of String variables by name, set (after
    /// `start_values`) before fmi2EnterInitializationMode.
    pub start_strings: Vec<(String, String)>,
    /// A zero-order-hold input table.
    pub input: Option<InputTable>,
    /// Relative tolerance passed to fmi2SetupExperiment (None: undefined).
    pub tolerance: Option<f64>,
}

impl SimOptions {
    /// From the FMU's DefaultExperiment (stop 10 s, step 0.01 s where it
    /// says nothing: SPEC's episode).
    pub fn from_default_experiment(fmu: &Fmu) -> Self {
        let de = fmu
            .model_description()
            .default_experiment
            .unwrap_or_default();
        Self {
            t_end: de.stop_time.unwrap_or(10.0),
            dt: de.step_size.unwrap_or(0.01),
            start_values: Vec::new(),
            start_strings: Vec::new(),
            input: None,
            tolerance: None,
        }
    }
}

/// A simulation result: one row per communication point.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// "time", then every output, then every input (FMI names).
    pub columns: Vec<String>,
    /// Unit per column (None: dimensionless or undeclared).
    pub units: Vec<Option<String>>,
    /// Number of output columns (after "time").
    pub n_outputs: usize,
    /// rows × columns, row-major.
    pub data: Vec<f64>,
    /// The String outputs (FMI names): written after the numeric columns in
    /// the CSV.
    pub string_columns: Vec<String>,
    /// rows × string_columns, row-major.
    pub string_data: Vec<String>,
    /// Every parameter's value after initialisation.
    pub parameters: Vec<(String, Value)>,
    /// modelName.
    pub model_name: String,
    /// guid.
    pub guid: String,
    /// The .fmu simulated.
    pub fmu_path: PathBuf,
    /// The options used.
    pub t_end: f64,
    /// Communication step, s.
    pub dt: f64,
    /// Free-form extra metadata for the sidecar (e.g. the controller).
    pub meta: serde_json::Map<String, serde_json::Value>,
    /// Set when the FMU ended the run before `t_end` (fmi2Discard with
    /// fmi2Terminated): the trace's last row is at [`EarlyStop::time`].
    pub stopped_early: Option<EarlyStop>,
}

/// An FMU's request to end the simulation early (FMI 2.0 §4.2.3).
#[derive(Debug, Clone, PartialEq)]
pub struct EarlyStop {
    /// fmi2LastSuccessfulTime, s: the time of the trace's last row.
    pub time: f64,
    /// What happened, with the FMU's log, for the user.
    pub message: String,
}

impl Trace {
    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.data.len() / self.columns.len()
    }

    /// Row i.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.columns.len();
        &self.data[i * w..(i + 1) * w]
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.columns.iter().position(|c| c == name)?;
        Some((0..self.n_rows()).map(|i| self.row(i)[j]).collect())
    }

    /// The String output named `name`, one value per row.
    pub fn string_column(&self, name: &str) -> Option<Vec<&str>> {
        let j = self.string_columns.iter().position(|c| c == name)?;
        let w = self.string_columns.len();
        Some(
            (0..self.n_rows())
                .map(|i| self.string_data[i * w + j].as_str())
                .collect(),
        )
    }

    /// Writes the CSV (header row, then numbers in shortest round-trip form).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        let f = std::fs::File::create(path).map_err(io)?;
        let mut w = std::io::BufWriter::new(f);
        let header: Vec<std::borrow::Cow<'_, str>> = self
            .columns
            .iter()
            .chain(&self.string_columns)
            .map(|c| csv_field(c))
            .collect();
        writeln!(w, "{}", header.join(",")).map_err(io)?;
        let sw = self.string_columns.len();
        let mut line = String::new();
        for i in 0..self.n_rows() {
            line.clear();
            for (j, x) in self.row(i).iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                line.push_str(&format!("{x:?}"));
            }
            for text in &self.string_data[i * sw..(i + 1) * sw] {
                line.push(',');
                line.push_str(&csv_field(text));
            }
            writeln!(w, "{line}").map_err(io)?;
        }
        w.flush().map_err(io)
    }

    /// The sidecar's path for a CSV path: same stem, `.json`.
    pub fn sidecar_path(csv: &Path) -> PathBuf {
        csv.with_extension("json")
    }

    /// The sidecar as JSON: model, GUID, units, parameters, options.
    pub fn sidecar(&self) -> serde_json::Value {
        use serde_json::{json, Map, Value as J};
        let mut units = Map::new();
        for (c, u) in self.columns.iter().zip(&self.units) {
            units.insert(c.clone(), u.clone().map(J::String).unwrap_or(J::Null));
        }
        let mut params = Map::new();
        for (n, v) in &self.parameters {
            let j = match v {
                Value::Real(x) => json!(x),
                Value::Integer(x) => json!(x),
                Value::Boolean(x) => json!(x),
                Value::String(x) => json!(x),
            };
            params.insert(n.clone(), j);
        }
        json!({
            "format": "rsddpg-trace/1",
            "model_name": self.model_name,
            "guid": self.guid,
            "fmu": self.fmu_path.display().to_string(),
            "t_end": self.t_end,
            "dt": self.dt,
            "rows": self.n_rows(),
            "columns": self.columns,
            "outputs": self.columns[1..1 + self.n_outputs],
            "string_outputs": self.string_columns,
            "inputs": self.columns[1 + self.n_outputs..],
            "units": units,
            "parameters": params,
            "meta": self.meta,
            "stopped_early": self.stopped_early.as_ref().map(|s| json!({
                "time": s.time,
                "message": s.message,
            })),
            "convention": "row k: outputs at t_k before the inputs of step k are set; inputs applied on [t_k, t_k+1)",
        })
    }

    /// Writes the CSV and, beside it, the JSON sidecar.
    pub fn write(&self, csv: &Path) -> Result<()> {
        self.write_csv(csv)?;
        let side = Self::sidecar_path(csv);
        let text = serde_json::to_string_pretty(&self.sidecar()).unwrap_or_default();
        std::fs::write(&side, text + "\n").map_err(|source| Error::Io { path: side, source })
    }
}

/// A CSV field: quoted (with doubled quotes) when it holds a comma, a quote
/// or a line break.
fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"")).into()
    } else {
        s.into()
    }
}

fn settable_start(v: &ScalarVariable) -> std::result::Result<(), String> {
    if v.variability == Variability::Constant {
        return Err("it is a constant".into());
    }
    if v.causality == Causality::Independent {
        return Err("it is the independent variable".into());
    }
    if v.causality == Causality::StructuralParameter {
        return Err(
            "it is a structural parameter (it sizes arrays, which stay as declared)".into(),
        );
    }
    let initial = v.initial.or(match v.causality {
        Causality::Parameter | Causality::Input => None,
        Causality::Output | Causality::Local | Causality::CalculatedParameter => {
            Some(Initial::Calculated)
        }
        Causality::Independent | Causality::StructuralParameter => None,
    });
    if initial == Some(Initial::Calculated) {
        return Err("it is calculated by the FMU (initial=\"calculated\")".into());
    }
    Ok(())
}

/// How the communication points are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StepGrid {
    /// t_k = k·dt, each fmi2DoStep of h = t_k+1 − t_k (fmpy's `simulate_fmu`).
    #[default]
    Regular,
    /// Every fmi2DoStep of h = dt exactly, the time accumulated (t_k+1 =
    /// t_k + dt), as co-simulation masters step an SSP (fmpy's
    /// `simulate_ssp`, OSP libcosim's fixed-step algorithm); the last step is
    /// shortened to hit the stop time when it would overshoot.
    Constant,
    /// An integer-nanosecond clock, as OSP libcosim keeps time: t_k =
    /// (k·dt_ns) / 10⁹ with dt_ns = round(dt·10⁹), h = t_k+1 − t_k.
    Nanoseconds,
}

/// Instantiates `fmu` and simulates it (see the module docs).
pub fn simulate(fmu: &Fmu, opts: &SimOptions, feedback: Option<Feedback<'_>>) -> Result<Trace> {
    simulate_on_grid(fmu, opts, feedback, StepGrid::Regular)
}

/// [`simulate`] with a choice of communication grid.
pub fn simulate_on_grid(
    fmu: &Fmu,
    opts: &SimOptions,
    feedback: Option<Feedback<'_>>,
    grid: StepGrid,
) -> Result<Trace> {
    let name = fmu.model_description().model_name.clone();
    let mut inst = Instance::new(fmu, &name)?;
    simulate_instance_on_grid(&mut inst, opts, feedback, grid)
}

/// Simulates a freshly instantiated (or reset) instance; terminates it at
/// the end.
pub fn simulate_instance(
    inst: &mut Instance,
    opts: &SimOptions,
    feedback: Option<Feedback<'_>>,
) -> Result<Trace> {
    simulate_instance_on_grid(inst, opts, feedback, StepGrid::Regular)
}

/// [`simulate_instance`] with a choice of communication grid.
pub fn simulate_instance_on_grid(
    inst: &mut Instance,
    opts: &SimOptions,
    mut feedback: Option<Feedback<'_>>,
    grid: StepGrid,
) -> Result<Trace> {
    let fmu = inst.fmu().clone();
    let md = fmu.model_description();
    if !(opts.dt > 0.0 && opts.dt.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "the communication step must be positive, got {}",
            opts.dt
        )));
    }
    if !(opts.t_end >= 0.0 && opts.t_end.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "the stop time must be finite and >= 0, got {}",
            opts.t_end
        )));
    }
    let variable_step = md.co_simulation.can_handle_variable_communication_step_size;

    // Columns: outputs (numeric types), then inputs.
    let numeric = |v: &&ScalarVariable| v.ty != VarType::String;
    let outputs: Vec<&ScalarVariable> = md
        .with_causality(Causality::Output)
        .filter(numeric)
        .collect();
    let inputs: Vec<&ScalarVariable> = md
        .with_causality(Causality::Input)
        .filter(numeric)
        .collect();
    let input_index: HashMap<&str, usize> = inputs
        .iter()
        .enumerate()
        .map(|(i, v)| (v.name.as_str(), i))
        .collect();

    // The current value of every input, as the harness last set it.
    let mut input_values: Vec<f64> = inputs
        .iter()
        .map(|v| v.start.as_ref().and_then(Value::as_f64).unwrap_or(0.0))
        .collect();

    // Start values: checked, and inputs' values tracked.
    for (name, value) in &opts.start_values {
        let v = md.variable(name)?;
        settable_start(v)
            .map_err(|why| Error::InvalidArgument(format!("cannot set '{name}': {why}")))?;
        if let Some(&i) = input_index.get(name.as_str()) {
            input_values[i] = *value;
        }
    }
    for (name, _) in &opts.start_strings {
        let v = md.variable(name)?;
        if v.ty != VarType::String {
            return Err(Error::WrongType {
                name: name.clone(),
                message: format!("is {:?}; a text start value needs a String variable", v.ty),
            });
        }
        settable_start(v)
            .map_err(|why| Error::InvalidArgument(format!("cannot set '{name}': {why}")))?;
    }
    let string_out: Vec<u32> = md
        .with_causality(Causality::Output)
        .filter(|v| v.ty == VarType::String)
        .map(|v| v.value_reference)
        .collect();

    // Feedback wiring.
    let mut fb_obs_vr = Vec::new();
    let mut fb_act_idx = Vec::new();
    let mut fb_act_vr = Vec::new();
    if let Some(fb) = &feedback {
        for n in &fb.obs {
            let v = md.variable(n)?;
            if v.ty != VarType::Real {
                return Err(Error::WrongType {
                    name: n.clone(),
                    message: "observed variables must be Real".into(),
                });
            }
            fb_obs_vr.push(v.value_reference);
        }
        for n in &fb.act {
            let v = md.variable(n)?;
            let i = *input_index.get(n.as_str()).ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "'{n}' is not an input; feedback can only drive inputs"
                ))
            })?;
            if v.ty != VarType::Real {
                return Err(Error::WrongType {
                    name: n.clone(),
                    message: "driven inputs must be Real".into(),
                });
            }
            fb_act_idx.push(i);
            fb_act_vr.push(v.value_reference);
        }
    }

    // Table wiring: inputs (or tunable parameters), not also driven by feedback.
    struct TableCol {
        name: String,
        vr: u32,
        ty: VarType,
        input_idx: Option<usize>,
    }
    let mut table_cols = Vec::new();
    if let Some(table) = &opts.input {
        for n in table.names() {
            let v = md.variable(n)?;
            let is_input = v.causality == Causality::Input;
            let is_tunable =
                v.causality == Causality::Parameter && v.variability == Variability::Tunable;
            if !is_input && !is_tunable {
                return Err(Error::InvalidArgument(format!(
                    "input table column '{n}' is neither an input nor a tunable parameter"
                )));
            }
            if v.ty == VarType::String {
                return Err(Error::WrongType {
                    name: n.clone(),
                    message: "String variables cannot be driven by the input table".into(),
                });
            }
            if feedback
                .as_ref()
                .is_some_and(|fb| fb.act.iter().any(|a| a == n))
            {
                return Err(Error::InvalidArgument(format!(
                    "input '{n}' is driven by both the controller and the input table"
                )));
            }
            table_cols.push(TableCol {
                name: n.clone(),
                vr: v.value_reference,
                ty: v.ty,
                input_idx: input_index.get(n.as_str()).copied(),
            });
        }
        if !variable_step {
            if let Some(&e) = table.times().iter().find(|&&e| {
                e > 0.0 && e < opts.t_end && !time_close((e / opts.dt).round() * opts.dt, e)
            }) {
                return Err(Error::InvalidArgument(format!(
                    "input edge at t = {e} is off the communication grid and the FMU cannot \
                     vary its step size (canHandleVariableCommunicationStepSize=false)"
                )));
            }
        }
    }

    let apply_table = |inst: &mut Instance, t: f64, input_values: &mut [f64]| -> Result<()> {
        if let Some(table) = &opts.input {
            let vals = table.values_at(t);
            for (c, &x) in table_cols.iter().zip(vals) {
                match c.ty {
                    VarType::Real => inst.set_real(&[c.vr], &[x])?,
                    VarType::Integer | VarType::Enumeration => {
                        let i = crate::instance::number_to_i32(&c.name, x)?;
                        inst.set_integer(&[c.vr], &[i])?
                    }
                    VarType::Boolean => inst.set_boolean(&[c.vr], &[x != 0.0])?,
                    VarType::String => {}
                }
                if let Some(i) = c.input_idx {
                    input_values[i] = x;
                }
            }
        }
        Ok(())
    };

    // Initialisation (the order fmpy uses).
    inst.setup_experiment(opts.tolerance, 0.0, Some(opts.t_end))?;
    for (name, value) in &opts.start_values {
        inst.set_number(name, *value)?;
    }
    for (name, value) in &opts.start_strings {
        let vr = md.variable(name)?.value_reference;
        inst.set_string(&[vr], &[value.as_str()])?;
    }
    inst.enter_initialization_mode()?;
    apply_table(inst, 0.0, &mut input_values)?;
    inst.exit_initialization_mode()?;

    // Parameters after initialisation.
    let mut parameters = Vec::new();
    for v in md.with_causality(Causality::Parameter) {
        let value = match v.ty {
            VarType::Real => Value::Real(inst.get_real_by_name(&v.name)?),
            VarType::Integer | VarType::Enumeration => {
                let mut x = [0];
                inst.get_int64(&[v.value_reference], &mut x)?;
                // An FMI 3.0 64-bit value outside i32 is kept as a number.
                i32::try_from(x[0]).map_or(Value::Real(x[0] as f64), Value::Integer)
            }
            VarType::Boolean => Value::Boolean(inst.get_boolean_by_name(&v.name)?),
            VarType::String => Value::String(
                inst.get_string(&[v.value_reference])?
                    .pop()
                    .unwrap_or_default(),
            ),
        };
        parameters.push((v.name.clone(), value));
    }

    // Output readers grouped by type.
    let real_out: Vec<(usize, u32)> = outputs
        .iter()
        .enumerate()
        .filter(|(_, v)| v.ty == VarType::Real)
        .map(|(i, v)| (i, v.value_reference))
        .collect();
    let int_out: Vec<(usize, u32)> = outputs
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.ty, VarType::Integer | VarType::Enumeration))
        .map(|(i, v)| (i, v.value_reference))
        .collect();
    let bool_out: Vec<(usize, u32)> = outputs
        .iter()
        .enumerate()
        .filter(|(_, v)| v.ty == VarType::Boolean)
        .map(|(i, v)| (i, v.value_reference))
        .collect();
    let real_vr: Vec<u32> = real_out.iter().map(|x| x.1).collect();
    let int_vr: Vec<u32> = int_out.iter().map(|x| x.1).collect();
    let bool_vr: Vec<u32> = bool_out.iter().map(|x| x.1).collect();
    let mut real_buf = vec![0.0; real_vr.len()];
    let mut int_buf = vec![0i64; int_vr.len()];
    let mut bool_buf = vec![false; bool_vr.len()];
    let mut out_row = vec![0.0; outputs.len()];
    let mut fb_obs = vec![0.0; fb_obs_vr.len()];
    let mut fb_u = vec![0.0; fb_act_vr.len()];

    let n_full = (opts.t_end / opts.dt).floor() as u64;
    let width = 1 + outputs.len() + inputs.len();
    let mut data = Vec::with_capacity((n_full as usize + 2) * width);
    let mut string_data = Vec::new();

    let mut k: u64 = 0;
    let mut t = 0.0;
    // Set when the FMU asks to stop (fmi2Discard + fmi2Terminated): one last
    // row at fmi2LastSuccessfulTime, as fmpy records it, then the end.
    let mut stopped: Option<EarlyStop> = None;
    'steps: loop {
        // Outputs at t_k.
        inst.get_real(&real_vr, &mut real_buf)?;
        inst.get_int64(&int_vr, &mut int_buf)?;
        inst.get_boolean(&bool_vr, &mut bool_buf)?;
        for (&(i, _), &x) in real_out.iter().zip(&real_buf) {
            out_row[i] = x;
        }
        for (&(i, _), &x) in int_out.iter().zip(&int_buf) {
            out_row[i] = x as f64;
        }
        for (&(i, _), &x) in bool_out.iter().zip(&bool_buf) {
            out_row[i] = if x { 1.0 } else { 0.0 };
        }
        if !string_out.is_empty() {
            string_data.extend(inst.get_string(&string_out)?);
        }

        // Inputs for [t_k, t_k+1).
        if let (None, Some(fb)) = (&stopped, feedback.as_mut()) {
            inst.get_real(&fb_obs_vr, &mut fb_obs)?;
            (fb.law)(&fb_obs, &mut fb_u);
            inst.set_real(&fb_act_vr, &fb_u)?;
            for (&i, &x) in fb_act_idx.iter().zip(&fb_u) {
                input_values[i] = x;
            }
        }
        if k > 0 && stopped.is_none() {
            apply_table(inst, t, &mut input_values)?;
        }

        data.push(t);
        data.extend_from_slice(&out_row);
        data.extend_from_slice(&input_values);

        if stopped.is_some() || t >= opts.t_end || time_close(t, opts.t_end) {
            break;
        }
        let mut t_next = match grid {
            StepGrid::Regular => (k + 1) as f64 * opts.dt,
            StepGrid::Constant => t + opts.dt,
            StepGrid::Nanoseconds => {
                let dt_ns = (opts.dt * 1e9).round() as i64;
                ((k + 1) as i64 * dt_ns) as f64 / 1e9
            }
        };
        if t_next > opts.t_end && !time_close(t_next, opts.t_end) {
            if !variable_step {
                break;
            }
            t_next = opts.t_end;
        }
        let mut tc = t;
        if variable_step {
            if let Some(table) = &opts.input {
                let edges: Vec<f64> = table.edges_between(t, t_next).collect();
                for e in edges {
                    if let Some(stop) = step_or_stop(inst, tc, e - tc)? {
                        t = stop.time;
                        stopped = Some(stop);
                        continue 'steps;
                    }
                    tc = e;
                    apply_table(inst, tc, &mut input_values)?;
                }
            }
        }
        // On the constant grid an unsplit, unshortened step is h = dt exactly
        // ((t + dt) − t need not be dt in floating point).
        let h = if grid == StepGrid::Constant && tc == t && t_next == t + opts.dt {
            opts.dt
        } else {
            t_next - tc
        };
        if let Some(stop) = step_or_stop(inst, tc, h)? {
            t = stop.time;
            stopped = Some(stop);
            continue;
        }
        t = t_next;
        k += 1;
    }
    match (inst.terminate(), stopped.as_mut()) {
        (Ok(()), _) => {}
        // The FMU already ended the run: keep its trace, say what followed.
        (Err(e), Some(stop)) => stop.message.push_str(&format!("; then {e}")),
        (Err(e), None) => return Err(e),
    }

    let mut columns = vec!["time".to_string()];
    let mut units = vec![Some("s".to_string())];
    for v in outputs.iter().chain(inputs.iter()) {
        columns.push(v.name.clone());
        units.push(v.unit.clone());
    }
    Ok(Trace {
        columns,
        units,
        n_outputs: outputs.len(),
        data,
        string_columns: md
            .with_causality(Causality::Output)
            .filter(|v| v.ty == VarType::String)
            .map(|v| v.name.clone())
            .collect(),
        string_data,
        parameters,
        model_name: md.model_name.clone(),
        guid: md.guid.clone(),
        fmu_path: fmu.source().to_path_buf(),
        t_end: opts.t_end,
        dt: opts.dt,
        meta: serde_json::Map::new(),
        stopped_early: stopped,
    })
}

/// fmi2DoStep from `t` over `h`. `Ok(None)`: the step was done. `Ok(Some)`:
/// the FMU returned fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated)
/// says it wants the simulation to end (FMI 2.0 §4.2.3; the Reference
/// FMUs' Stair does this); the stop time is fmi2LastSuccessfulTime (or `t`
/// when the FMU cannot report it). A Discard without fmi2Terminated (the
/// step could not be completed; retrying with a smaller step is not
/// supported here) and every worse status stay errors.
///
/// FMI 3.0 says it in the step's own outputs: fmi3DoStep sets
/// terminateSimulation. Without early return the step still ends at the
/// communication point, so the run's last row is t + h, as fmpy records it.
fn step_or_stop(inst: &mut Instance, t: f64, h: f64) -> Result<Option<EarlyStop>> {
    let err = match inst.do_step(t, h, true) {
        Ok(()) => {
            return Ok(inst.terminate_requested().map(|last| EarlyStop {
                time: t + h,
                message: format!(
                    "the FMU asked to stop at t = {} (fmi3DoStep from t = {t} set \
                     terminateSimulation; lastSuccessfulTime {last})",
                    t + h
                ),
            }))
        }
        Err(
            e @ Error::Call {
                status: Status::Discard,
                ..
            },
        ) => e,
        Err(e) => return Err(e),
    };
    if !inst.terminated().unwrap_or(false) {
        return Err(err);
    }
    let time = inst
        .last_successful_time()
        .ok()
        .filter(|x| x.is_finite())
        .unwrap_or(t);
    let log = match &err {
        Error::Call { log, .. } if !log.0.is_empty() => format!(": {log}"),
        _ => String::new(),
    };
    Ok(Some(EarlyStop {
        time,
        message: format!(
            "the FMU asked to stop at t = {time} (fmi2DoStep from t = {t} returned \
             fmi2Discard with fmi2Terminated){log}"
        ),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_order_hold_and_edges() {
        let t = InputTable::new(
            vec!["a".into()],
            vec![0.0, 0.123, 0.3],
            vec![vec![1.0], vec![2.0], vec![3.0]],
        )
        .unwrap();
        assert_eq!(t.values_at(-1.0), &[1.0]);
        assert_eq!(t.values_at(0.0), &[1.0]);
        assert_eq!(t.values_at(0.12), &[1.0]);
        assert_eq!(t.values_at(0.123), &[2.0]);
        // 30 * 0.01 = 0.30000000000000004: close to the edge, so the new value.
        assert_eq!(t.values_at(30.0 * 0.01), &[3.0]);
        assert_eq!(t.values_at(29.0 * 0.01), &[2.0]);
        assert_eq!(t.edges_between(0.12, 0.13).collect::<Vec<_>>(), vec![0.123]);
        assert_eq!(t.edges_between(0.29, 30.0 * 0.01).count(), 0);
    }

    #[test]
    fn table_rejects_non_increasing_times() {
        let e = InputTable::new(vec!["a".into()], vec![0.0, 0.0], vec![vec![1.0], vec![2.0]]);
        assert!(e.is_err());
    }
}
