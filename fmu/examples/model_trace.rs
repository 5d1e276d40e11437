//! Reference traces: drives [`Model`] directly, exactly as fmpy's
//! `simulate_fmu` drives the packaged FMU, and writes the outputs as CSV.
//! `tests/fmpy` compares the two (they must agree to ≤ 1e-12; in practice
//! they are bit-identical).
//!
//! ```text
//! model_trace [--set NAME=VALUE]... [--input FILE.csv] [--t-start T0]
//!             [--t-end T1] [--dt H] [--out FILE.csv]
//! ```
//! - `--set`: a start value by FMI variable name (parameters and inputs).
//! - `--input`: CSV with header `time,<input names...>`, the same table that
//!   is given to fmpy as `input=`: values are interpolated linearly, a
//!   repeated time stamp is a step, held before the first and after the last
//!   row (fmpy 0.3.x `Input` semantics, reproduced below operation by
//!   operation so the floating-point values agree bit for bit).
//! - The communication grid is fmpy's: regular points `t0 + (n+1)·dt`,
//!   steps split at input events, the last step shortened to hit `t1`
//!   (the FMU declares canHandleVariableCommunicationStepSize).
//! - Output: `time` and every output in the FMU's order (`phi … tau_z,
//!   phi_meas … r_meas`), one row at `t0` and one after every step, floats
//!   in shortest round-trip form.

use std::fmt::Write as _;
use std::process::ExitCode;

use quadrotor_attitude::model::{Model, Params, OUTPUT_IDS};
use quadrotor_attitude::variables::{self, Causality, VarId, VarType};

/// Python's `math.isclose(a, b)` with its defaults (rel_tol 1e-9, abs_tol 0).
fn isclose(a: f64, b: f64) -> bool {
    if a == b {
        return true;
    }
    if a.is_infinite() || b.is_infinite() {
        return false;
    }
    let diff = (b - a).abs();
    diff <= 1e-9 * b.abs() || diff <= 1e-9 * a.abs()
}

/// An input table: time column and one column per input variable.
struct Input {
    t: Vec<f64>,
    vars: Vec<VarId>,
    /// `table[j][i]`: variable j at row i.
    table: Vec<Vec<f64>>,
    /// Sorted event times (repeated time stamps) plus +inf.
    events: Vec<f64>,
}

impl Input {
    fn parse(text: &str) -> Result<Input, String> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header: Vec<&str> = lines
            .next()
            .ok_or("empty input file")?
            .split(',')
            .map(str::trim)
            .collect();
        if header.first() != Some(&"time") {
            return Err("the first input column must be `time`".into());
        }
        let mut vars = Vec::new();
        for name in &header[1..] {
            let v = variables::by_name(name).ok_or_else(|| format!("unknown variable {name}"))?;
            if v.causality != Causality::Input {
                return Err(format!("{name} is not an input"));
            }
            vars.push(v.id);
        }
        let mut t = Vec::new();
        let mut table = vec![Vec::new(); vars.len()];
        for line in lines {
            let cells: Vec<f64> = line
                .split(',')
                .map(|c| c.trim().parse::<f64>().map_err(|e| format!("{c:?}: {e}")))
                .collect::<Result<_, _>>()?;
            if cells.len() != header.len() {
                return Err(format!(
                    "row {line:?} has {} cells, header has {}",
                    cells.len(),
                    header.len()
                ));
            }
            t.push(cells[0]);
            for (j, col) in table.iter_mut().enumerate() {
                col.push(cells[j + 1]);
            }
        }
        // fmpy: t_event = {inf} ∪ t[where(diff(t) == 0)], sorted
        let mut events: Vec<f64> = t
            .windows(2)
            .filter(|w| w[1] - w[0] == 0.0)
            .map(|w| w[0])
            .collect();
        events.push(f64::INFINITY);
        events.sort_by(f64::total_cmp);
        events.dedup();
        Ok(Input {
            t,
            vars,
            table,
            events,
        })
    }

    /// fmpy `Input.nextEvent`.
    fn next_event(&self, time: f64) -> f64 {
        self.events
            .iter()
            .copied()
            .find(|&e| e > time && !isclose(e, time))
            .unwrap_or(f64::INFINITY)
    }

    /// fmpy `Input.interpolate` for continuous inputs, value of column j.
    fn interpolate(&self, time: f64, after_event: bool) -> Vec<f64> {
        let t = &self.t;
        let n = t.len();
        let row = |i: usize| self.table.iter().map(|c| c[i]).collect::<Vec<f64>>();
        if n < 2 {
            return row(0);
        }
        let mut i0 = t.partition_point(|&x| x < time); // numpy searchsorted, side='left'
        if i0 == 0 {
            return row(0);
        }
        if i0 == n {
            return row(n - 1);
        }
        if isclose(time, t[i0]) && i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
            if after_event {
                while i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
                    i0 += 1;
                }
            }
            return row(i0);
        }
        i0 -= 1;
        let i1 = i0 + 1;
        let (t0, t1) = (t[i0], t[i1]);
        let w0 = (t1 - time) / (t1 - t0);
        let w1 = 1.0 - w0;
        self.table.iter().map(|c| w0 * c[i0] + w1 * c[i1]).collect()
    }

    fn apply(&self, m: &mut Model, time: f64, after_event: bool) -> Result<(), String> {
        if self.t.is_empty() {
            return Ok(());
        }
        for (id, v) in self.vars.iter().zip(self.interpolate(time, after_event)) {
            m.set_real(*id, v).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

struct Args {
    sets: Vec<(String, String)>,
    input: Option<String>,
    t_start: f64,
    t_end: f64,
    dt: f64,
    out: Option<String>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        sets: Vec::new(),
        input: None,
        t_start: 0.0,
        t_end: 10.0,
        dt: 0.01,
        out: None,
    };
    let mut it = std::env::args().skip(1);
    let num = |v: Option<String>, flag: &str| -> Result<f64, String> {
        v.ok_or(format!("{flag} needs a value"))?
            .parse()
            .map_err(|e| format!("{flag}: {e}"))
    };
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--set" => {
                let kv = it.next().ok_or("--set needs NAME=VALUE")?;
                let (k, v) = kv.split_once('=').ok_or("--set needs NAME=VALUE")?;
                a.sets.push((k.to_string(), v.to_string()));
            }
            "--input" => a.input = Some(it.next().ok_or("--input needs a file")?),
            "--out" => a.out = Some(it.next().ok_or("--out needs a file")?),
            "--t-start" => a.t_start = num(it.next(), "--t-start")?,
            "--t-end" => a.t_end = num(it.next(), "--t-end")?,
            "--dt" => a.dt = num(it.next(), "--dt")?,
            "-h" | "--help" => {
                return Err("usage: model_trace [--set NAME=VALUE]... [--input FILE] [--t-start T0] [--t-end T1] [--dt H] [--out FILE]".into())
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    Ok(a)
}

fn run() -> Result<(), String> {
    let args = parse_args()?;
    let mut params = Params::default();
    let mut input_starts = Vec::new();
    for (name, value) in &args.sets {
        let v = variables::by_name(name).ok_or_else(|| format!("unknown variable {name}"))?;
        match (v.causality, v.ty) {
            (Causality::Input, _) => input_starts.push((
                v.id,
                value.parse::<f64>().map_err(|e| format!("{name}: {e}"))?,
            )),
            (Causality::Parameter, VarType::Real) => params
                .set_real(v.id, value.parse().map_err(|e| format!("{name}: {e}"))?)
                .map_err(|e| e.to_string())?,
            (Causality::Parameter, VarType::Integer) => params
                .set_integer(v.id, value.parse().map_err(|e| format!("{name}: {e}"))?)
                .map_err(|e| e.to_string())?,
            (Causality::Output, _) => return Err(format!("{name} is an output")),
        }
    }
    let input = match &args.input {
        Some(path) => {
            Input::parse(&std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?)?
        }
        None => Input {
            t: Vec::new(),
            vars: Vec::new(),
            table: Vec::new(),
            events: vec![f64::INFINITY],
        },
    };

    // fmpy: setupExperiment, start values, enterInitializationMode,
    // input.apply(time) (after_event=False), exitInitializationMode.
    let (start, stop, interval) = (args.t_start, args.t_end, args.dt);
    let mut m = Model::with_start_time(params, start).map_err(|e| e.to_string())?;
    for (id, v) in input_starts {
        m.set_real(id, v).map_err(|e| e.to_string())?;
    }
    let mut time = start;
    input.apply(&mut m, time, false)?;

    let mut out = String::from("time");
    for id in OUTPUT_IDS {
        out.push(',');
        out.push_str(id.name());
    }
    out.push('\n');
    let mut sample = |time: f64, m: &Model| {
        let _ = write!(out, "{time:?}");
        for y in m.outputs() {
            let _ = write!(out, ",{y:?}");
        }
        out.push('\n');
    };
    sample(time, &m);
    let mut n_steps: u64 = 0;
    loop {
        if time > stop || isclose(time, stop) {
            break;
        }
        let next_regular = start + (n_steps + 1) as f64 * interval;
        let mut next_cp = next_regular;
        let next_event = input.next_event(time);
        if next_cp > next_event && !isclose(next_cp, next_event) {
            next_cp = next_event;
        }
        if next_cp > stop && !isclose(next_cp, stop) {
            next_cp = stop;
        }
        let step = next_cp - time;
        input.apply(&mut m, time, true)?;
        m.do_step(step).map_err(|e| e.to_string())?;
        time = next_cp;
        sample(time, &m);
        if isclose(time, next_regular) {
            n_steps += 1;
        }
    }
    match &args.out {
        Some(path) => std::fs::write(path, out).map_err(|e| format!("{path}: {e}")),
        None => {
            print!("{out}");
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("model_trace: {e}");
            ExitCode::FAILURE
        }
    }
}
