//! The QuadrotorAttitude plant as an FMI 2.0 slave: [`Plant`] implements
//! [`rsddpg_fmi2::Model`] around the safe [`Model`] — what a set stores, a
//! get reads, a step does, the parameter checks, and the FMU-state payload.
//! The state machine, argument checks, logging and the C boundary are the
//! shared crate's ([`rsddpg_fmi2::Instance`], [`rsddpg_fmi2::export`]); its
//! refused-argument and logging policy applies (see [`rsddpg_fmi2`]).
//!
//! # What the plant adds to the policy
//! - A NaN/±inf value or a tunable parameter outside its range is refused
//!   at the fmi2SetReal/fmi2SetInteger that writes it (fmi2Error, nothing
//!   stored).
//! - Fixed parameters out of range are refused at
//!   `fmi2ExitInitializationMode` (fmi2Error, the message names the
//!   variable); the instance stays in initialization mode, so the importer
//!   may correct the value and call it again.
//! - `fmuResourceLocation` is not read: the FMU needs no resources.

use rsddpg_fmi2::snapshot::PayloadReader;
use rsddpg_fmi2::table::{get_integers, get_reals, Written};

use crate::model::{output_index, ActuatorState, Model, Params};
use crate::variables::{self, Causality, VarType, Variability, Variable, VARIABLES};

rsddpg_fmi2::plant_instance!(Plant);

/// The plant behind one instance: the parameter values as set (checked at
/// fmi2ExitInitializationMode) and the model they initialise. Also the
/// model part of an FMU state.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    params: Params,
    model: Model,
}

impl Plant {
    /// Default parameters (SPEC §1), at rest, t = 0.
    pub fn new() -> Self {
        let params = Params::default();
        Plant {
            params,
            model: Model::new_unchecked(params, 0.0),
        }
    }

    /// The model (read-only; for tests and diagnostics).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Applies one validated write.
    fn store(
        &mut self,
        pre_init: bool,
        var: &Variable,
        value: Written,
    ) -> Result<(), crate::model::ModelError> {
        match (var.causality, value) {
            (Causality::Input, Written::Real(x)) => self.model.set_real(var.id, x),
            (Causality::Parameter, v) if pre_init => {
                let mut p = self.params;
                match v {
                    Written::Real(x) => p.set_real(var.id, x)?,
                    Written::Integer(n) => p.set_integer(var.id, n)?,
                }
                self.params = p;
                let (u, d) = (self.model.u(), self.model.d());
                self.model.replace_params_unchecked(p);
                self.model.set_u(u)?;
                self.model.set_d(d)
            }
            (_, Written::Real(x)) => self.model.set_real(var.id, x),
            (_, Written::Integer(n)) => self.model.set_integer(var.id, n),
        }
    }

    /// A checked value: finite, and a tunable parameter within its range.
    fn check(fname: &str, var: &Variable, x: f64) -> FmiResult {
        if !x.is_finite() {
            return rsddpg_fmi2::refuse(format!(
                "{fname}: value {x} for {} is not finite; not stored",
                var.name
            ));
        }
        if var.causality == Causality::Parameter && var.variability == Variability::Tunable {
            if let Err(e) = Params::check(var.id, x) {
                return rsddpg_fmi2::refuse(format!("{fname}: {e}; not stored"));
            }
        }
        Ok(())
    }

    /// Stores checked `values` at `vrs`: all or nothing. Allocation-free
    /// unless the write is refused (the importer's hot loop sets inputs
    /// every step).
    fn set_values<T: Copy>(
        &mut self,
        fname: &str,
        state: MachineState,
        vrs: &[u32],
        values: &[T],
        value: fn(T) -> Written,
    ) -> FmiResult {
        // What a write can change: the parameters (as set, and the model's
        // tunable ones) and the inputs. Before initialisation the model is in
        // the reset state of its parameters, so restoring them restores it.
        let pre_init = state.before_init_done();
        let backup = (
            self.params,
            *self.model.params(),
            self.model.u(),
            self.model.d(),
        );
        for (&vr, &v) in vrs.iter().zip(values) {
            let var = variables::by_vr(vr).expect("checked by the instance");
            if let Err(e) = self.store(pre_init, var, value(v)) {
                self.params = backup.0;
                self.model
                    .restore_settable(pre_init, backup.1, backup.2, backup.3);
                return rsddpg_fmi2::refuse(format!("{fname}: {e}; nothing stored"));
            }
        }
        Ok(())
    }
}

impl rsddpg_fmi2::Model for Plant {
    // State format 2: the actuator parameters and state (delayed command,
    // lag, delay line) and the sensor-noise parameters joined it.
    rsddpg_fmi2::plant_model_table!(variables, model, b"QATT-FMU", 2);

    /// Validates every parameter and starts the model from them.
    fn exit_initialization_mode(&mut self) -> FmiResult {
        let model = match Model::with_start_time(self.params, self.model.start_time()) {
            Ok(m) => m,
            Err(e) => return rsddpg_fmi2::refuse(format!("fmi2ExitInitializationMode: {e}")),
        };
        let (u, d) = (self.model.u(), self.model.d());
        self.model = model;
        self.model.set_u(u).map_err(|e| Refused(e.to_string()))?;
        self.model.set_d(d).map_err(|e| Refused(e.to_string()))?;
        Ok(())
    }

    fn check_real(&self, var: &Variable, x: f64) -> FmiResult {
        Plant::check("fmi2SetReal", var, x)
    }

    fn set_real(&mut self, state: MachineState, vrs: &[u32], values: &[f64]) -> FmiResult {
        self.set_values("fmi2SetReal", state, vrs, values, Written::Real)
    }

    fn check_integer(&self, var: &Variable, n: i32) -> FmiResult {
        Plant::check("fmi2SetInteger", var, f64::from(n))
    }

    fn set_integer(&mut self, state: MachineState, vrs: &[u32], values: &[i32]) -> FmiResult {
        self.set_values("fmi2SetInteger", state, vrs, values, Written::Integer)
    }

    /// The outputs (Euler angles from the quaternion, torques, measured
    /// values) are computed once per call, however many are asked for.
    fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        let real = |id| self.model.get_real(id).map_err(|e| e.to_string());
        let outputs = || self.model.outputs();
        get_reals(&VARIABLES, vrs, out, output_index, outputs, real)
    }

    fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> FmiResult {
        let integer = |id| self.model.get_integer(id).map_err(|e| e.to_string());
        get_integers(&VARIABLES, vrs, out, integer)
    }

    /// `state u8 | stop flag u8 | stop f64 | parameters as set | the
    /// model's parameters | quaternion, ω, u, d, time, start time |
    /// delayed command u_d, lag state a | n u32 | n × (switch time, u_d)`
    /// (the delay line's pending commands, oldest first; f64 little-endian).
    fn write_state(snap: &Snapshot, payload: &mut Vec<u8>) {
        snap.write_header(payload);
        write_params(payload, &snap.model.params);
        let (mp, quat, omega, u, d, time, start) = snap.model.model.parts();
        write_params(payload, mp);
        for x in quat
            .iter()
            .chain(&omega)
            .chain(&u)
            .chain(&d)
            .chain(&[time, start])
        {
            payload.extend_from_slice(&x.to_le_bytes());
        }
        let act = snap.model.model.actuator_state();
        for x in act.ud.iter().chain(&act.lag) {
            payload.extend_from_slice(&x.to_le_bytes());
        }
        let n = u32::try_from(act.pending.len()).expect("the delay line holds at most 5002");
        payload.extend_from_slice(&n.to_le_bytes());
        for (ts, v) in &act.pending {
            for x in std::iter::once(ts).chain(v) {
                payload.extend_from_slice(&x.to_le_bytes());
            }
        }
    }

    /// Rejects contents that could not have come from this FMU.
    fn read_state(payload: &[u8]) -> Result<Snapshot, String> {
        let mut r = PayloadReader::new(payload);
        let (state, stop_time) = r.header()?;
        let params = read_params(&mut r)?;
        let model_params = read_params(&mut r)?;
        let quat: [f64; 4] = r.arr()?;
        let omega: [f64; 3] = r.arr()?;
        let u: [f64; 3] = r.arr()?;
        let d: [f64; 3] = r.arr()?;
        let [time, start]: [f64; 2] = r.arr()?;
        let ud: [f64; 3] = r.arr()?;
        let lag: [f64; 3] = r.arr()?;
        let n = u32::from_le_bytes(r.take()?) as usize;
        if n > model_params.delay_line_capacity() {
            return Err(format!(
                "{n} pending actuator commands: the delay line holds {}",
                model_params.delay_line_capacity()
            ));
        }
        let mut pending = Vec::with_capacity(n);
        for _ in 0..n {
            let [ts, a, b, c]: [f64; 4] = r.arr()?;
            pending.push((ts, [a, b, c]));
        }
        r.finish()?;
        let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-9 {
            return Err("attitude quaternion is not a unit quaternion".into());
        }
        if matches!(state, MachineState::StepComplete | MachineState::Terminated) {
            model_params.validate().map_err(|e| e.to_string())?;
        }
        Ok(Snapshot {
            state,
            stop_time,
            model: Plant {
                params,
                model: Model::from_parts(
                    model_params,
                    quat,
                    omega,
                    u,
                    d,
                    time,
                    start,
                    &ActuatorState { ud, lag, pending },
                )?,
            },
        })
    }
}

// ----- serialisation ------------------------------------------------------

fn write_params(out: &mut Vec<u8>, p: &Params) {
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        match v.ty {
            VarType::Real => out.extend_from_slice(&p.real(v.id).unwrap_or(f64::NAN).to_le_bytes()),
            VarType::Integer => {
                out.extend_from_slice(&p.integer(v.id).unwrap_or(i32::MIN).to_le_bytes())
            }
        }
    }
}

/// The plant's parameters, in table order (Real f64, Integer i32).
fn read_params(r: &mut PayloadReader) -> Result<Params, String> {
    let mut p = Params::default();
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        match v.ty {
            VarType::Real => p.set_real(v.id, r.f64()?),
            VarType::Integer => p.set_integer(v.id, r.i32()?),
        }
        .map_err(|e| e.to_string())?;
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::VarId;
    use std::cell::RefCell;
    use std::ffi::CStr;
    use std::rc::Rc;

    #[derive(Default, Clone)]
    struct Rec(Rc<RefCell<Vec<(Status, String, String)>>>);
    impl LogSink for Rec {
        fn log(&self, _n: &CStr, s: Status, c: &CStr, m: &CStr) {
            self.0.borrow_mut().push((
                s,
                c.to_string_lossy().into_owned(),
                m.to_string_lossy().into_owned(),
            ));
        }
    }

    fn inst() -> (Instance, Rec) {
        let rec = Rec::default();
        (
            Instance::new(c"t", false, Box::new(rec.clone()), Plant::new()),
            rec,
        )
    }

    #[test]
    fn set_is_all_or_nothing() {
        let (mut i, rec) = inst();
        i.enter_initialization_mode().unwrap();
        let e = i.set_real(&[0, 1, 99], &[0.5, 0.5, 0.5]).unwrap_err();
        assert!(e.0.contains("unknown value reference 99"), "{e:?}");
        let mut out = [9.0; 2];
        i.get_real(&[0, 1], &mut out).unwrap();
        assert_eq!(out, [0.0, 0.0]);
        assert!(
            rec.0.borrow().is_empty(),
            "the boundary logs refusals, not the method"
        );
    }

    #[test]
    fn initial_outputs_follow_parameters_in_init_mode() {
        let (mut i, _) = inst();
        i.set_real(&[VarId::Phi0.vr(), VarId::P0.vr()], &[0.25, -1.0])
            .unwrap();
        i.enter_initialization_mode().unwrap();
        let mut out = [0.0; 2];
        i.get_real(&[VarId::Phi.vr(), VarId::P.vr()], &mut out)
            .unwrap();
        assert!((out[0] - 0.25).abs() < 1e-15 && out[1] == -1.0);
    }

    #[test]
    fn serialization_rejects_corruption() {
        let (i, _) = inst();
        let bytes = i.get_state().unwrap().to_bytes();
        assert_eq!(
            Snapshot::from_bytes(&bytes).unwrap(),
            i.get_state().unwrap()
        );
        for k in [0, 9, 13, 21, 30, bytes.len() - 1] {
            let mut b = bytes.clone();
            b[k] ^= 0x40;
            assert!(Snapshot::from_bytes(&b).is_err(), "byte {k}");
        }
        assert!(Snapshot::from_bytes(&bytes[..bytes.len() - 1]).is_err());
        assert!(Snapshot::from_bytes(&[]).is_err());
    }
}
