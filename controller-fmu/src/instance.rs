//! The RsddpgController as an FMI 2.0 slave: [`RsddpgController`]
//! implements [`rsddpg_fmi2::Model`] — the control law, the resources
//! (`controller.json`, `policy.json`) read at fmi2Instantiate, what a set
//! stores and a get reads, and the FMU-state payload. The state machine,
//! argument checks, logging and the C boundary are the shared crate's
//! ([`rsddpg_fmi2::Instance`], [`rsddpg_fmi2::export`]); its
//! refused-argument and logging policy applies (see [`rsddpg_fmi2`]).
//!
//! # Sampling semantics
//! The controller is a sampled law with direct feedthrough: the outputs are
//! `u = law(y, h)` for the inputs `y` last set and the action history `h`
//! of a policy with history (none for a named law and a policy without
//! history), recomputed on every accepted fmi2SetReal (and on a change of
//! law or gains). fmi2DoStep advances the time and pushes the output held
//! over that step into the history (newest first, `Policy::record`); the
//! outputs keep holding that command until the next fmi2SetReal. A master
//! that sets `y_k` at `t_k` and reads `u` before stepping the plant gets
//! `u_k = law(y_k, h_k)` held on `[t_k, t_k+1)`, and the FMU acts exactly
//! as `Controller::act` called once per step (what `rsddpg simulate
//! --controller` does); a Jacobi master reads `u` after the step and feeds
//! the plant that same held command on `[t_k+1, t_k+2)`: one step late, and
//! the history holds exactly the commands the plant received (`rsddpg
//! simulate --controller-delay 1`). fmi2Reset clears the history; the FMU
//! state (get/set/serialise) holds it with the held outputs.
//!
//! # A policy with a task's io
//! When `policy.json` carries a task's io (issue #18), the instance's table
//! is the io's ([`IoTable`]) and its law `Policy::peek_raw`: the outputs
//! are `u = actuate(a)` with `a` the policy's command for `observe(inputs,
//! setpoints)`, recomputed on every accepted fmi2SetReal (an input or a
//! setpoint); fmi2DoStep pushes the held `a` (not the physical `u`) into
//! the history, so the FMU acts exactly as `Policy::act_raw` called once
//! per step. Sampling, history, reset and FMU-state semantics are the
//! fixed table's above; the GUID and the FMU-state hash are the io
//! table's. The setpoints are tunable parameters (start: the io's), so a
//! master may change them between steps (fmpy applies them from its
//! `input=` signals too).
//!
//! # What the controller adds to the policy
//! A NaN/±inf value, a gain out of range (< 0, `rate_max` ≤ 0), `law = 0`
//! when the FMU holds no policy: **fmi2Error**, nothing is changed and the
//! instance stays usable: after a refused NaN input the outputs still hold
//! the last good command, and the next good fmi2SetReal updates them. A
//! missing or malformed resource makes fmi2Instantiate return NULL, the
//! reason logged.

use std::ffi::CStr;
use std::path::{Path, PathBuf};

use rsddpg_controller::{Controller, Policy};
use rsddpg_fmi2::refuse;
use rsddpg_fmi2::snapshot::stop_flag;

use crate::variables::{Causality, FixedTable, IoTable, Law, Variable};

pub use rsddpg_fmi2::{FmiResult, LogSink, MachineState, Refused, Status, LOG_CATEGORIES};

/// One RsddpgController FMU instance with the fixed table `F`.
pub type Instance<F> = rsddpg_fmi2::Instance<RsddpgController<F>>;
/// A saved RsddpgController FMU state (an `fmi2FMUstate`).
pub type Snapshot<F> = rsddpg_fmi2::Snapshot<RsddpgController<F>>;

/// The resource file naming the exported law (`{"law": WORD}`, a [`Law::word`]).
pub const MANIFEST: &str = "controller.json";
/// The policy file inside `resources/`.
pub const POLICY_FILE: &str = "policy.json";

/// What the FMU's `resources/` provide: the law the export selected and,
/// for a policy export, the loaded policy.
#[derive(Debug, Clone)]
pub struct Resources {
    /// The `law` default of this export (the fixed table's
    /// [`FixedTable::DEFAULT_LAW`] when there is no manifest).
    pub law: Law,
    /// The policy from `resources/policy.json`, if the FMU carries one.
    pub policy: Option<Policy>,
}

impl Resources {
    /// No resources: the fixed table `F`'s default law, no policy.
    pub fn none<F: FixedTable>() -> Self {
        Resources {
            law: F::DEFAULT_LAW,
            policy: None,
        }
    }

    /// Reads `dir/controller.json` (if present) and `dir/policy.json` (if
    /// present, or required by the manifest). A policy with a task io makes
    /// the law the policy (a manifest naming another law is an error).
    /// Errors say which file and why; a policy without an io must fit the
    /// fixed table `F`.
    pub fn load<F: FixedTable>(dir: &Path) -> Result<Self, String> {
        let mut law = F::DEFAULT_LAW;
        let manifest = dir.join(MANIFEST);
        let has_manifest = manifest.is_file();
        if has_manifest {
            let text = std::fs::read_to_string(&manifest)
                .map_err(|e| format!("cannot read {}: {e}", manifest.display()))?;
            let json: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| format!("{} is not JSON: {e}", manifest.display()))?;
            let word = json["law"]
                .as_str()
                .ok_or_else(|| format!("{}: no \"law\" string", manifest.display()))?;
            law = Law::from_word(word).ok_or_else(|| {
                format!(
                    "{}: unknown law {word:?} ({})",
                    manifest.display(),
                    Law::words()
                )
            })?;
        }
        let policy_path = dir.join(POLICY_FILE);
        let policy = if policy_path.is_file() || law == Law::Policy {
            let p = Policy::load(&policy_path).map_err(|e| {
                let mut msg = e.to_string();
                let mut src = std::error::Error::source(&e);
                while let Some(s) = src {
                    msg.push_str(&format!(": {s}"));
                    src = s.source();
                }
                msg
            })?;
            if p.io().is_some() {
                if has_manifest && law != Law::Policy {
                    return Err(format!(
                        "{}: the policy has a task io, so the FMU's law is the policy, not {}",
                        manifest.display(),
                        law.word()
                    ));
                }
                law = Law::Policy;
            } else if (p.obs_dim(), p.act_dim()) != F::DIMS {
                return Err(format!(
                    "{}: the policy maps {} observations to {} actions; this FMU needs {} → {}",
                    policy_path.display(),
                    p.obs_dim(),
                    p.act_dim(),
                    F::DIMS.0,
                    F::DIMS.1
                ));
            }
            Some(p)
        } else {
            None
        };
        Ok(Resources { law, policy })
    }
}

/// `fmuResourceLocation` (a `file://` URI) → a directory path.
pub fn resource_dir(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("fmuResourceLocation {uri:?} is not a file:// URI"))?;
    // file://host/path is not supported; file:///path and file:/path are.
    let path = if rest.starts_with('/') {
        rest.to_string()
    } else if let Some(i) = rest.find('/') {
        let host = &rest[..i];
        if !host.is_empty() && host != "localhost" {
            return Err(format!("fmuResourceLocation {uri:?}: remote host {host:?}"));
        }
        rest[i..].to_string()
    } else {
        return Err(format!("fmuResourceLocation {uri:?} has no path"));
    };
    Ok(PathBuf::from(percent_decode(&path)?))
}

fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s
                .get(i + 1..i + 3)
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent escape in {s:?}"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("{s:?} is not UTF-8 after decoding"))
}

/// The model part of an FMU state (the policy's weights are not part of
/// it: they come from the resources and never change; its action history
/// is).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerState<F> {
    time: f64,
    /// The fixed table's values (its held command: after a step, the one
    /// pushed into the history).
    fixed: F,
    /// The policy's action history (k·3 values, newest first; empty
    /// without a policy or without history; k·act_dim with io).
    history: Vec<f64>,
    /// With a task io: its values (the fixed table then holds its
    /// defaults and is not serialised).
    io: Option<IoValues>,
}

/// The values of an instance with a task io ([`IoTable`]).
#[derive(Debug, Clone, PartialEq)]
pub struct IoValues {
    /// The inputs as set (raw plant values, the io's input order).
    inputs: Vec<f64>,
    /// The setpoints as set (start: the io's).
    setpoints: Vec<f64>,
    /// The policy's held command a ∈ [−1, 1] (what the history records).
    command: Vec<f64>,
    /// The outputs u = actuate(a), plant units.
    outputs: Vec<f64>,
    /// The policy's integral-of-error state (`Policy::integral_values`;
    /// empty without integrals), filled when a state is saved.
    integral: Vec<f64>,
}

impl IoValues {
    /// Zero inputs, the io's setpoint starts, zero commands.
    fn start(policy: &Policy) -> IoValues {
        let io = policy.io().expect("an io policy");
        IoValues {
            inputs: vec![0.0; io.inputs.len()],
            setpoints: io.setpoints.iter().map(|s| s.start).collect(),
            command: vec![0.0; io.outputs.len()],
            outputs: vec![0.0; io.outputs.len()],
            integral: Vec::new(),
        }
    }
}

/// The part of an instance with a task io: its table and values.
#[derive(Debug, Clone)]
struct IoPart {
    table: IoTable,
    values: IoValues,
}

/// The controller behind one instance, its own table `F`.
pub struct RsddpgController<F> {
    resources: Resources,
    time: f64,
    /// The fixed table: inputs, law, gains and `law(inputs)`, kept current
    /// by every accepted write.
    fixed: F,
    /// With a task io (the policy's): the table and values that replace
    /// the fixed table.
    io: Option<IoPart>,
}

impl<F: FixedTable> std::fmt::Debug for RsddpgController<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RsddpgController")
            .field("fixed", &self.fixed)
            .finish_non_exhaustive()
    }
}

impl<F: FixedTable> RsddpgController<F> {
    /// At t = 0 with zero inputs, the export's law and the default gains.
    /// With a policy that has a task io: zero inputs, the io's setpoint
    /// starts, the io's table.
    pub fn new(resources: Resources) -> Self {
        let io = resources
            .policy
            .as_ref()
            .and_then(|p| Some((p.io()?, p)))
            .map(|(io, p)| IoPart {
                table: IoTable::new(io),
                values: IoValues::start(p),
            });
        let mut c = RsddpgController {
            fixed: F::new(if io.is_some() {
                Law::Policy
            } else {
                resources.law
            }),
            resources,
            time: 0.0,
            io,
        };
        c.recompute();
        c
    }

    /// The io table, for an instance whose policy has a task io.
    pub fn io_table(&self) -> Option<&IoTable> {
        self.io.as_ref().map(|io| &io.table)
    }

    /// The io outputs u (plant units), for an instance with a task io.
    pub fn io_outputs(&self) -> Option<&[f64]> {
        self.io.as_ref().map(|io| &io.values.outputs[..])
    }

    /// The current law.
    pub fn law(&self) -> Law {
        self.fixed.law()
    }

    /// The fixed table's current outputs `law(inputs)`.
    pub fn outputs(&self) -> &[f64] {
        self.fixed.outputs()
    }

    /// The width of the policy's integral state (0 without integrals).
    fn integral_width(&self) -> usize {
        self.resources
            .policy
            .as_ref()
            .map_or(0, Policy::integral_width)
    }

    /// The policy's action history (empty without a policy).
    pub fn history(&self) -> &[f64] {
        self.resources.policy.as_ref().map_or(&[], |p| p.history())
    }

    /// Re-evaluates the law for the current inputs (and history: `peek`,
    /// the history advances only in fmi2DoStep).
    fn recompute(&mut self) {
        if let Some(io) = self.io.as_mut() {
            let v = &mut io.values;
            let p = self.resources.policy.as_mut().expect("an io has a policy");
            p.peek_raw(&v.inputs, &v.setpoints, &mut v.command, &mut v.outputs);
            return;
        }
        self.fixed.act(self.resources.policy.as_mut());
    }
}

impl<F: FixedTable> rsddpg_fmi2::Model for RsddpgController<F> {
    const MODEL_IDENTIFIER: &'static str = crate::model_description::MODEL_IDENTIFIER;
    const STATE_MAGIC: [u8; 8] = *b"ACTL-FMU";
    /// 2: the held outputs and the action history joined the payload.
    const STATE_FORMAT_VERSION: u32 = 2;
    const NO_INPUT_DERIVATIVES: &'static str = "canInterpolateInputs is false: a sampled law";
    type Var = Variable;
    type State = ControllerState<F>;

    fn guid() -> &'static str {
        F::guid()
    }

    fn table_hash() -> u64 {
        F::table_hash()
    }

    fn variable(vr: u32) -> Option<&'static Variable> {
        F::variables().get(vr as usize)
    }

    /// The io table's row with an io, else the fixed table's.
    fn instance_variable(&self, vr: u32) -> Option<&Variable> {
        match &self.io {
            Some(io) => io.table.by_vr(vr),
            None => Self::variable(vr),
        }
    }

    fn instance_guid(&self) -> &str {
        self.io.as_ref().map_or(F::guid(), |io| io.table.guid())
    }

    fn instance_table_hash(&self) -> u64 {
        self.io
            .as_ref()
            .map_or(F::table_hash(), |io| io.table.hash())
    }

    /// With an io: `read_io_state` for its table's widths.
    fn instance_read_state(&self, payload: &[u8]) -> Result<Snapshot<F>, String> {
        match &self.io {
            Some(io) => read_io_state(
                &io.table,
                self.history().len(),
                self.integral_width(),
                payload,
            ),
            None => Self::read_state(payload),
        }
    }

    /// Reads the resources: none (NULL location) is the template's law.
    fn instantiate(resource_location: Option<&CStr>) -> Result<Self, String> {
        let res = match resource_location {
            None => Ok(Resources::none::<F>()),
            Some(uri) => match uri.to_str() {
                Ok(uri) => resource_dir(uri).and_then(|dir| Resources::load::<F>(&dir)),
                Err(_) => Err("fmi2Instantiate: fmuResourceLocation is not valid UTF-8".into()),
            },
        };
        res.map(RsddpgController::new)
            .map_err(|m| format!("fmi2Instantiate: {m}"))
    }

    fn instantiated_event(&self) -> String {
        match &self.io {
            Some(io) => format!(
                "instantiated (law policy, task io: {} inputs, {} setpoints, {} outputs)",
                io.table.inputs().len(),
                io.table.setpoints().len(),
                io.table.outputs().len()
            ),
            None => format!("instantiated (law {})", self.fixed.law().word()),
        }
    }

    fn reset(&mut self) {
        if let Some(io) = self.io.as_mut() {
            let p = self.resources.policy.as_mut().expect("an io has a policy");
            io.values = IoValues::start(p);
            p.reset();
            self.time = 0.0;
            self.recompute();
            return;
        }
        self.time = 0.0;
        self.fixed = F::new(self.resources.law);
        if let Some(p) = self.resources.policy.as_mut() {
            p.reset();
        }
        self.recompute();
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn setup_experiment(&mut self, start_time: f64) {
        self.time = start_time;
    }

    /// Every value was checked when it was set.
    fn exit_initialization_mode(&mut self) -> FmiResult {
        Ok(())
    }

    /// Advances the time and records the command held over the step in the
    /// policy's history; the outputs keep holding it.
    fn do_step(&mut self, h: f64) -> FmiResult {
        self.time += h;
        if let (Some(io), Some(p)) = (&self.io, self.resources.policy.as_mut()) {
            p.record(&io.values.command);
            return Ok(());
        }
        if let (Law::Policy, Some(p)) = (self.fixed.law(), self.resources.policy.as_mut()) {
            p.record(self.fixed.outputs());
        }
        Ok(())
    }

    fn check_real(&self, v: &Variable, x: f64) -> FmiResult {
        if !x.is_finite() {
            return refuse(format!(
                "fmi2SetReal: {} = {x} is not finite; nothing was set (the outputs keep law(last good inputs))",
                v.name
            ));
        }
        if v.causality != Causality::Input && self.io.is_none() {
            return self.fixed.check_parameter(v, x).or_else(refuse);
        }
        Ok(())
    }

    /// Inputs and parameters; the outputs are recomputed.
    fn set_real(&mut self, _state: MachineState, vrs: &[u32], values: &[f64]) -> FmiResult {
        if let Some(io) = self.io.as_mut() {
            // Every value passed check_real: nothing below can refuse.
            let (inputs, setpoints) = (io.table.inputs(), io.table.setpoints());
            for (&r, &x) in vrs.iter().zip(values) {
                if inputs.contains(&r) {
                    io.values.inputs[(r - inputs.start) as usize] = x;
                } else if setpoints.contains(&r) {
                    io.values.setpoints[(r - setpoints.start) as usize] = x;
                }
            }
            self.recompute();
            return Ok(());
        }
        self.fixed.set_real(vrs, values);
        self.recompute();
        Ok(())
    }

    /// The `law` parameter: 0 needs a policy.
    fn check_integer(&self, _v: &Variable, x: i32) -> FmiResult {
        match Law::from_i32(x) {
            None => refuse(format!("fmi2SetInteger: law = {x} is not one of {}", Law::listed())),
            Some(Law::Policy) if self.resources.policy.is_none() => refuse(format!(
                "fmi2SetInteger: law = 0 (policy) needs resources/{POLICY_FILE}, which this FMU does not carry (export one with `rsddpg export-fmu --controller POLICY.json`)"
            )),
            Some(_) => Ok(()),
        }
    }

    fn set_integer(&mut self, _state: MachineState, _vrs: &[u32], values: &[i32]) -> FmiResult {
        for &x in values {
            self.fixed
                .set_law(Law::from_i32(x).expect("checked by check_integer"));
        }
        self.recompute();
        Ok(())
    }

    fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        if let Some(io) = &self.io {
            let t = &io.table;
            for (&r, o) in vrs.iter().zip(out.iter_mut()) {
                *o = if t.inputs().contains(&r) {
                    io.values.inputs[(r - t.inputs().start) as usize]
                } else if t.outputs().contains(&r) {
                    io.values.outputs[(r - t.outputs().start) as usize]
                } else {
                    io.values.setpoints[(r - t.setpoints().start) as usize]
                };
            }
            return Ok(());
        }
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            *o = self.fixed.get_real(r);
        }
        Ok(())
    }

    fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> FmiResult {
        for o in out.iter_mut().take(vrs.len()) {
            *o = self.fixed.law().as_i32();
        }
        Ok(())
    }

    fn save_state(&self) -> ControllerState<F> {
        ControllerState {
            time: self.time,
            fixed: self.fixed.clone(),
            history: self.history().to_vec(),
            io: self.io.as_ref().map(|io| IoValues {
                integral: self
                    .resources
                    .policy
                    .as_ref()
                    .map_or(Vec::new(), |p| p.integral_values()),
                ..io.values.clone()
            }),
        }
    }

    fn restore_state(&mut self, s: &ControllerState<F>) -> FmiResult {
        if s.fixed.law() == Law::Policy && self.resources.policy.is_none() {
            return refuse(
                "fmi2SetFMUstate: the state uses law 0 (policy) but this FMU carries no policy",
            );
        }
        if s.history.len() != self.history().len() {
            return refuse(format!(
                "fmi2SetFMUstate: the state holds {} history values but this FMU's policy keeps {}",
                s.history.len(),
                self.history().len()
            ));
        }
        let n_integral = self.integral_width();
        match (self.io.as_mut(), &s.io) {
            (None, None) => {}
            (Some(io), Some(v)) => {
                let widths = |v: &IoValues| {
                    [
                        v.inputs.len(),
                        v.setpoints.len(),
                        v.command.len(),
                        v.outputs.len(),
                    ]
                };
                if widths(v) != widths(&io.values) || v.integral.len() != n_integral {
                    return refuse(
                        "fmi2SetFMUstate: the state is of another task io (its widths differ)",
                    );
                }
                io.values = v.clone();
                self.time = s.time;
                if let Some(p) = self.resources.policy.as_mut() {
                    p.set_history(&s.history);
                    if let Err(e) = p.set_integral_values(&v.integral) {
                        return refuse(format!("fmi2SetFMUstate: {e}"));
                    }
                }
                return Ok(());
            }
            _ => {
                return refuse(
                    "fmi2SetFMUstate: the state is of a controller FMU with another table (task io or not)",
                )
            }
        }
        self.time = s.time;
        // The held command as saved (after a step it is no longer
        // law(inputs, history)).
        self.fixed = s.fixed.clone();
        if let Some(p) = self.resources.policy.as_mut() {
            p.set_history(&s.history);
        }
        Ok(())
    }

    /// `state u8 | law u8 | stop flag u8 | time, stop time, the fixed
    /// table's floats (f64 each) | history length u32 | history (f64
    /// each)`. With an io: `write_io_state`.
    fn write_state(snap: &Snapshot<F>, p: &mut Vec<u8>) {
        let s = &snap.model;
        if let Some(v) = &s.io {
            return write_io_state(snap, v, p);
        }
        p.push(snap.state as u8);
        p.push(u8::try_from(s.fixed.law().as_i32()).expect("a few laws"));
        p.push(u8::from(snap.stop_time.is_some()));
        for x in [s.time, snap.stop_time.unwrap_or(0.0)]
            .into_iter()
            .chain(s.fixed.floats())
        {
            p.extend_from_slice(&x.to_le_bytes());
        }
        let n = u32::try_from(s.history.len()).expect("a history of fewer than 2³² values");
        p.extend_from_slice(&n.to_le_bytes());
        for x in &s.history {
            p.extend_from_slice(&x.to_le_bytes());
        }
    }

    fn read_state(p: &[u8]) -> Result<Snapshot<F>, String> {
        // Three bytes, the floats (time, stop time, the table's), the
        // history length.
        let n_floats = 2 + F::FLOATS;
        let fixed_len = 3 + 8 * n_floats + 4;
        let n_hist = p
            .get(fixed_len - 4..fixed_len)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize);
        let want = n_hist
            .and_then(|n| n.checked_mul(8))
            .and_then(|n| n.checked_add(fixed_len));
        if want != Some(p.len()) {
            return Err("payload has the wrong length".into());
        }
        let f64_at = |o: usize| f64::from_le_bytes(p[o..o + 8].try_into().expect("8 bytes"));
        let history: Vec<f64> = (fixed_len..p.len()).step_by(8).map(f64_at).collect();
        if history.iter().any(|h| !(h.is_finite() && h.abs() <= 1.0)) {
            return Err("history value out of range in payload".into());
        }
        let state = MachineState::from_byte(p[0])?;
        let law = Law::from_i32(i32::from(p[1])).ok_or("invalid law")?;
        let stop_defined = stop_flag(p[2])?;
        let x: Vec<f64> = (0..n_floats).map(|i| f64_at(3 + 8 * i)).collect();
        if x.iter().any(|xi| !xi.is_finite()) {
            return Err("non-finite value in payload".into());
        }
        Ok(Snapshot {
            state,
            stop_time: stop_defined.then_some(x[1]),
            model: ControllerState {
                time: x[0],
                fixed: F::from_floats(law, &x[2..])?,
                history,
                io: None,
            },
        })
    }
}

/// The payload of an instance with a task io: `state u8 | stop flag u8 |
/// time, stop time | then, each as a u32 count and f64 values: inputs,
/// setpoints, commands a, outputs u, history`, and the integral state when
/// the policy has integrals (little endian).
fn write_io_state<F: FixedTable>(snap: &Snapshot<F>, v: &IoValues, p: &mut Vec<u8>) {
    let s = &snap.model;
    p.push(snap.state as u8);
    p.push(u8::from(snap.stop_time.is_some()));
    for x in [s.time, snap.stop_time.unwrap_or(0.0)] {
        p.extend_from_slice(&x.to_le_bytes());
    }
    let parts = [&v.inputs, &v.setpoints, &v.command, &v.outputs, &s.history];
    let integral = (!v.integral.is_empty()).then_some(&v.integral);
    for part in parts.into_iter().chain(integral) {
        let n = u32::try_from(part.len()).expect("fewer than 2³² values");
        p.extend_from_slice(&n.to_le_bytes());
        for x in part.iter() {
            p.extend_from_slice(&x.to_le_bytes());
        }
    }
}

/// Parses [`write_io_state`]'s payload for the io table `t` and a history
/// of `n_hist` values: every width must be this table's, every value
/// finite, the commands and the history in [−1, 1], the outputs in their
/// ranges.
fn read_io_state<F: FixedTable>(
    t: &IoTable,
    n_hist: usize,
    n_integral: usize,
    p: &[u8],
) -> Result<Snapshot<F>, String> {
    let mut widths = vec![
        t.inputs().len(),
        t.setpoints().len(),
        t.outputs().len(),
        t.outputs().len(),
        n_hist,
    ];
    if n_integral > 0 {
        widths.push(n_integral);
    }
    let want = widths.iter().map(|n| 4 + 8 * n).sum::<usize>() + 2 + 16;
    if p.len() != want {
        return Err("payload has the wrong length for this task io".into());
    }
    let f64_at = |o: usize| f64::from_le_bytes(p[o..o + 8].try_into().expect("8 bytes"));
    let state = MachineState::from_byte(p[0])?;
    let stop_defined = stop_flag(p[1])?;
    let (time, stop) = (f64_at(2), f64_at(10));
    let mut at = 18;
    let mut parts = Vec::with_capacity(6);
    for &n in &widths {
        let got = u32::from_le_bytes(p[at..at + 4].try_into().expect("4 bytes")) as usize;
        if got != n {
            return Err("payload widths differ from this task io".into());
        }
        at += 4;
        parts.push((0..n).map(|i| f64_at(at + 8 * i)).collect::<Vec<f64>>());
        at += 8 * n;
    }
    if [time, stop]
        .iter()
        .chain(parts.iter().flatten())
        .any(|x| !x.is_finite())
    {
        return Err("non-finite value in payload".into());
    }
    let integral = if n_integral > 0 {
        parts.pop().expect("the integral part")
    } else {
        Vec::new()
    };
    let [inputs, setpoints, command, outputs, history]: [Vec<f64>; 5] =
        parts.try_into().expect("five parts");
    if command.iter().chain(&history).any(|a| a.abs() > 1.0) {
        return Err("command or history value out of range in payload".into());
    }
    let ranges = t.variables()[t.outputs().start as usize..t.outputs().end as usize].iter();
    if outputs
        .iter()
        .zip(ranges)
        .any(|(u, v)| v.min.is_some_and(|lo| *u < lo) || v.max.is_some_and(|hi| *u > hi))
    {
        return Err("output out of range in payload".into());
    }
    Ok(Snapshot {
        state,
        stop_time: stop_defined.then_some(stop),
        model: ControllerState {
            time,
            fixed: F::new(Law::Policy),
            history,
            io: Some(IoValues {
                inputs,
                setpoints,
                command,
                outputs,
                integral,
            }),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::FixedTable;
    use rsddpg_controller::NamedLaw;
    use std::cell::RefCell;
    use std::rc::Rc;

    #[derive(Default, Clone)]
    struct Rec(Rc<RefCell<Vec<String>>>);
    impl LogSink for Rec {
        fn log(&self, _n: &CStr, _s: Status, _c: &CStr, m: &CStr) {
            self.0.borrow_mut().push(m.to_string_lossy().into_owned());
        }
    }

    /// An initialised instance of the binary's fixed table, law `law`.
    fn fixed_inst(law: Law) -> crate::Instance {
        let mut i = crate::Instance::new(
            c"t",
            false,
            Box::new(Rec::default()),
            RsddpgController::new(Resources { law, policy: None }),
        );
        i.enter_initialization_mode().unwrap();
        assert_eq!(i.model().outputs().len(), crate::Table::DIMS.1);
        i
    }

    /// An initialised instance of the servo io fixture (`range`, `trim`,
    /// history `k`) and a second copy of its policy.
    fn io_inst(range: [f64; 2], trim: f64, k: usize) -> (crate::Instance, Policy) {
        io_inst_with(range, trim, k, false)
    }

    /// [`io_inst`], with the fixture's integral when `integral`.
    fn io_inst_with(
        range: [f64; 2],
        trim: f64,
        k: usize,
        integral: bool,
    ) -> (crate::Instance, Policy) {
        let text = rsddpg_fixtures::servo_io_policy_with(range, trim, k, integral);
        let policy = Policy::new(serde_json::from_str(&text).unwrap()).unwrap();
        let r = Resources {
            law: Law::Policy,
            policy: Some(policy.clone()),
        };
        let mut i = crate::Instance::new(
            c"io",
            false,
            Box::new(Rec::default()),
            RsddpgController::new(r),
        );
        i.enter_initialization_mode().unwrap();
        (i, policy)
    }

    /// The integral state of an instance's policy.
    fn integral_of(i: &crate::Instance) -> Vec<f64> {
        i.model()
            .resources
            .policy
            .as_ref()
            .unwrap()
            .integral_values()
    }

    #[test]
    fn an_io_instance_acts_as_act_raw_once_per_step() {
        for (range, trim, k, integral) in [
            ([-1.0, 1.0], 0.0, 0, false),
            ([-2.0, 6.0], 0.5, 2, false),
            ([-2.0, 6.0], 0.5, 1, true),
        ] {
            let (mut i, mut p) = io_inst_with(range, trim, k, integral);
            let t = i.model().io_table().unwrap().clone();
            assert_eq!(rsddpg_fmi2::Model::instance_guid(i.model()), t.guid());
            let (y, sp) = (t.inputs().start, t.setpoints().start);
            // At rest on the setpoint start (1): the trim.
            i.set_real(&[y], &[1.0]).unwrap();
            assert_eq!(i.model().io_outputs().unwrap(), [trim]);
            i.exit_initialization_mode().unwrap();
            for step in 0..30 {
                let raw = [
                    ((step * 7) as f64 * 0.37).sin() * 2.0,
                    (step as f64 * 0.9).cos(),
                ];
                let r = 0.1 * step as f64 - 1.0;
                i.set_real(&[y, y + 1, sp], &[raw[0], raw[1], r]).unwrap();
                let mut want = [0.0];
                p.act_raw(&raw, &[r], &mut want);
                let mut got = [f64::NAN; 4];
                i.get_real(&[0, 1, 2, 3], &mut got).unwrap();
                assert_eq!(got[2].to_bits(), want[0].to_bits(), "step {step}");
                assert_eq!([got[0], got[1], got[3]], [raw[0], raw[1], r]);
                i.do_step(0.01 * step as f64, 0.01).unwrap();
                assert_eq!(i.model().history(), p.history());
                assert_eq!(integral_of(&i), p.integral_values());
            }
            if integral {
                // The integral moved, and an FMU state holds it.
                let v = p.integral_values();
                assert!(v[0] != 0.0 && v[2] == 1.0, "{v:?}");
                let s = i.get_state().unwrap();
                let b = i.serialize_state(&s);
                assert_eq!(i.deserialize_state(&b).unwrap(), s);
                i.do_step(0.3, 0.01).unwrap();
                i.set_real(&[y], &[0.9]).unwrap();
                i.do_step(0.31, 0.01).unwrap();
                let moved = integral_of(&i);
                assert_ne!(moved, v);
                i.set_state(&s).unwrap();
                let back = integral_of(&i);
                assert_eq!(back, v);
                // A payload without the integral part is refused.
                assert!(i
                    .deserialize_state(&b[..b.len() - 4 - 8 * v.len()])
                    .is_err());
            }
        }
    }

    #[test]
    fn an_io_instance_refuses_non_finite_values_and_keeps_its_state_bytes() {
        let (mut i, _) = io_inst([-2.0, 6.0], 0.5, 2);
        i.set_real(&[0, 3], &[0.2, 0.7]).unwrap();
        let before = i.model().io_outputs().unwrap().to_vec();
        let e = i.set_real(&[0, 3], &[0.1, f64::NAN]).unwrap_err();
        assert!(e.0.contains("theta_ref = NaN is not finite"), "{e:?}");
        assert_eq!(i.model().io_outputs().unwrap(), before);
        // The output and unknown references are refused; no Integer law.
        assert!(i.set_real(&[2], &[0.0]).is_err());
        assert!(i.set_real(&[4], &[0.0]).is_err());
        assert!(i.set_integer(&[0], &[0]).is_err());
        i.exit_initialization_mode().unwrap();
        i.do_step(0.0, 0.01).unwrap();
        let s = i.get_state().unwrap();
        let b = i.serialize_state(&s);
        assert_eq!(i.deserialize_state(&b).unwrap(), s);
        for k in [0, 9, 13, 21, 30, 40, b.len() - 1] {
            let mut c = b.clone();
            c[k] ^= 0x40;
            assert!(i.deserialize_state(&c).is_err(), "byte {k}");
        }
        // A fixed-table instance refuses it, and the other way round.
        let q = fixed_inst(Law::Named(NamedLaw::ALL[1]));
        assert!(q.deserialize_state(&b).is_err());
        let qs = q.get_state().unwrap();
        assert!(i.deserialize_state(&q.serialize_state(&qs)).is_err());
        assert!(i.set_state(&qs).is_err());
        // Restoring brings back the outputs, the setpoint and the history.
        let (out, hist) = (
            i.model().io_outputs().unwrap().to_vec(),
            i.model().history().to_vec(),
        );
        i.set_real(&[0, 1, 3], &[-1.0, 2.0, 0.0]).unwrap();
        i.do_step(0.01, 0.01).unwrap();
        assert_ne!(i.model().history(), hist);
        i.set_state(&s).unwrap();
        assert_eq!(i.model().io_outputs().unwrap(), out);
        assert_eq!(i.model().history(), hist);
        let mut sp = [0.0];
        i.get_real(&[3], &mut sp).unwrap();
        assert_eq!(sp, [0.7]);
        // Reset: the setpoint's start, a zero history, the trim at rest.
        i.reset().unwrap();
        i.enter_initialization_mode().unwrap();
        i.get_real(&[3], &mut sp).unwrap();
        assert_eq!(sp, [1.0]);
        assert!(i.model().history().iter().all(|h| *h == 0.0));
    }

    #[test]
    fn a_manifest_naming_a_classical_law_is_refused_for_an_io_policy() {
        let d = std::env::temp_dir().join(format!("rsddpg-io-manifest-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join(POLICY_FILE),
            rsddpg_fixtures::servo_io_policy([-1.0, 1.0], 0.0, 0),
        )
        .unwrap();
        std::fs::write(d.join(MANIFEST), r#"{"law": "pd"}"#).unwrap();
        let e = Resources::load::<crate::Table>(&d).unwrap_err();
        assert!(
            e.contains("the policy has a task io, so the FMU's law is the policy, not pd"),
            "{e}"
        );
        std::fs::write(d.join(MANIFEST), r#"{"law": "policy"}"#).unwrap();
        assert_eq!(
            Resources::load::<crate::Table>(&d).unwrap().law,
            Law::Policy
        );
        std::fs::remove_file(d.join(MANIFEST)).unwrap();
        assert_eq!(
            Resources::load::<crate::Table>(&d).unwrap().law,
            Law::Policy
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn resource_uris() {
        assert_eq!(
            resource_dir("file:///tmp/a%20b/resources").unwrap(),
            PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(
            resource_dir("file:/tmp/x").unwrap(),
            PathBuf::from("/tmp/x")
        );
        assert_eq!(
            resource_dir("file://localhost/tmp/x").unwrap(),
            PathBuf::from("/tmp/x")
        );
        assert!(resource_dir("http://x/y").is_err());
        assert!(resource_dir("file://host/x").is_err());
    }
}
