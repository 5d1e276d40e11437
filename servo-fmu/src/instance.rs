//! The ServoMotor plant as an FMI 2.0 slave: [`Servo`] implements
//! [`rsddpg_fmi2::Model`] around the safe [`Model`] — what a set stores, a
//! get reads, a step does, the parameter checks and the FMU-state payload.
//! The state machine, argument checks, logging, the FMU-state envelope and
//! the C boundary are the shared crate's; its refused-argument and logging
//! policy applies (see [`rsddpg_fmi2`]).
//!
//! # What the servo adds to the policy
//! - A NaN/±inf value is refused at the fmi2SetReal that writes it
//!   (fmi2Error, nothing stored).
//! - Every parameter is fixed; out-of-range values are refused at
//!   `fmi2ExitInitializationMode` (fmi2Error, the logged message names the
//!   variable, its value and the range); the instance stays in
//!   initialization mode, so the importer may correct it and call again.
//! - `fmuResourceLocation` is not read: the FMU needs no resources.

use rsddpg_fmi2::snapshot::PayloadReader;
use rsddpg_fmi2::table::{get_integers, get_reals, Written};

use crate::model::{output_index, Model, Params};
use crate::variables::{self, Causality, VarId, VarType, Variable, VARIABLES};

rsddpg_fmi2::plant_instance!(Servo);

/// The plant behind one instance: the model, whose parameters are the
/// values as set (before fmi2ExitInitializationMode the model is the
/// unchecked reset state of those parameters). Also the model part of an
/// FMU state.
#[derive(Debug, Clone, PartialEq)]
pub struct Servo {
    model: Model,
}

impl Servo {
    /// Default parameters, at rest, t = 0.
    pub fn new() -> Self {
        Servo {
            model: Model::new_unchecked(Params::default(), 0.0),
        }
    }

    /// The model (read-only; for tests and diagnostics).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Stores checked values, all or nothing: inputs into the model;
    /// parameters (writable only before initialisation ends: the instance's
    /// fixed-parameter rule) into the parameters, the model reset from them
    /// with its inputs and start time kept.
    fn store(&mut self, vrs: &[u32], value: impl Fn(usize, &Variable) -> Written) -> FmiResult {
        let mut next = self.model.clone();
        let mut params = *next.params();
        let mut params_changed = false;
        for (i, &vr) in vrs.iter().enumerate() {
            let var = variables::by_vr(vr).expect("checked by the instance");
            let r = match (var.causality, value(i, var)) {
                (Causality::Input, Written::Real(x)) => next.set_real(var.id, x),
                (Causality::Parameter, Written::Real(x)) => {
                    params_changed = true;
                    params.set_real(var.id, x)
                }
                (Causality::Parameter, Written::Integer(n)) => {
                    params_changed = true;
                    params.set_integer(var.id, n)
                }
                _ => Err(crate::model::ModelError::NotSettable { name: var.name }),
            };
            r.map_err(|e| Refused(format!("{e}; nothing stored")))?;
        }
        if params_changed {
            let (u, tau_load) = (next.u(), next.tau_load());
            next = Model::new_unchecked(params, next.start_time());
            next.set_u(u).expect("finite");
            next.set_tau_load(tau_load).expect("finite");
        }
        self.model = next;
        Ok(())
    }
}

impl rsddpg_fmi2::Model for Servo {
    rsddpg_fmi2::plant_model_table!(variables, model, b"SERVOFMU", 1);

    /// Validates every parameter (the message names the first bad one) and
    /// starts the model from them.
    fn exit_initialization_mode(&mut self) -> FmiResult {
        let m = &self.model;
        let mut next = Model::with_start_time(*m.params(), m.start_time())
            .map_err(|e| Refused(format!("fmi2ExitInitializationMode: {e}")))?;
        next.set_u(m.u()).expect("finite");
        next.set_tau_load(m.tau_load()).expect("finite");
        self.model = next;
        Ok(())
    }

    fn check_real(&self, var: &Variable, x: f64) -> FmiResult {
        if x.is_finite() {
            Ok(())
        } else {
            rsddpg_fmi2::refuse(format!(
                "fmi2SetReal: value {x} for {} is not finite; not stored",
                var.name
            ))
        }
    }

    fn set_real(&mut self, _state: MachineState, vrs: &[u32], values: &[f64]) -> FmiResult {
        self.store(vrs, |i, _| Written::Real(values[i]))
            .map_err(|e| Refused(format!("fmi2SetReal: {}", e.0)))
    }

    fn check_integer(&self, _var: &Variable, _n: i32) -> FmiResult {
        Ok(())
    }

    fn set_integer(&mut self, _state: MachineState, vrs: &[u32], values: &[i32]) -> FmiResult {
        self.store(vrs, |i, _| Written::Integer(values[i]))
            .map_err(|e| Refused(format!("fmi2SetInteger: {}", e.0)))
    }

    /// The outputs are computed once per call, however many are asked for.
    fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        let real = |id: VarId| {
            (self.model.get_real(id)).ok_or_else(|| format!("{} is not a Real", id.name()))
        };
        let outputs = || self.model.outputs();
        get_reals(&VARIABLES, vrs, out, output_index, outputs, real)
    }

    fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> FmiResult {
        let integer = |id: VarId| {
            (self.model.params().integer(id))
                .ok_or_else(|| format!("{} is not an Integer", id.name()))
        };
        get_integers(&VARIABLES, vrs, out, integer)
    }

    /// `state u8 | stop flag u8 | stop f64 | the parameters in table order
    /// (Real f64, Integer i32) | θ, ω, u, τ_load, time, start time` (little
    /// endian).
    fn write_state(snap: &Snapshot, payload: &mut Vec<u8>) {
        snap.write_header(payload);
        let (p, x) = snap.model.model.parts();
        for v in VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
        {
            match v.ty {
                VarType::Real => payload
                    .extend_from_slice(&p.real(v.id).expect("a Real parameter").to_le_bytes()),
                VarType::Integer => payload.extend_from_slice(
                    &p.integer(v.id).expect("an Integer parameter").to_le_bytes(),
                ),
            }
        }
        for x in x {
            payload.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// Rejects contents that could not have come from this FMU: a bad
    /// length, a non-finite number, an invalid machine state or stop flag,
    /// parameters out of range in an initialised state.
    fn read_state(payload: &[u8]) -> Result<Snapshot, String> {
        let mut r = PayloadReader::new(payload);
        let (state, stop_time) = r.header()?;
        let mut params = Params::default();
        for v in VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
        {
            match v.ty {
                VarType::Real => params.set_real(v.id, r.f64()?),
                VarType::Integer => params.set_integer(v.id, r.i32()?),
            }
            .map_err(|e| e.to_string())?;
        }
        let x: [f64; 6] = r.arr()?;
        r.finish()?;
        if matches!(state, MachineState::StepComplete | MachineState::Terminated) {
            params.validate().map_err(|e| e.to_string())?;
        }
        Ok(Snapshot {
            state,
            stop_time,
            model: Servo {
                model: Model::from_parts(params, x),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::VarId;

    fn inst() -> Instance {
        Instance::new(c"t", false, Box::new(rsddpg_fmi2::NoLog), Servo::new())
    }

    #[test]
    fn set_is_all_or_nothing_and_parameters_reset_the_state() {
        let mut i = inst();
        i.set_real(&[VarId::Theta0.vr(), VarId::U.vr()], &[0.7, 0.3])
            .unwrap();
        assert!(i.set_real(&[VarId::Theta0.vr(), 99], &[0.1, 0.0]).is_err());
        i.enter_initialization_mode().unwrap();
        let mut out = [0.0; 2];
        i.get_real(&[VarId::Theta.vr(), VarId::U.vr()], &mut out)
            .unwrap();
        assert_eq!(out, [0.7, 0.3]);
    }

    #[test]
    fn serialization_round_trips_and_rejects_corruption() {
        let i = inst();
        let bytes = i.get_state().unwrap().to_bytes();
        assert_eq!(
            Snapshot::from_bytes(&bytes).unwrap(),
            i.get_state().unwrap()
        );
        for k in [0, 9, 13, 30, bytes.len() - 1] {
            let mut b = bytes.clone();
            b[k] ^= 0x40;
            assert!(Snapshot::from_bytes(&b).is_err(), "byte {k}");
        }
        assert!(Snapshot::from_bytes(&bytes[..bytes.len() - 1]).is_err());
    }
}
