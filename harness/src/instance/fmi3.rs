//! The FMI 3.0 Co-Simulation instance: RAII over fmi3InstantiateCoSimulation
//! / fmi3FreeInstance, every fmi3* call wrapped so that its status becomes a
//! `Result` here.
//!
//! Instantiated without event mode, early return or intermediate update:
//! the FMU handles its events inside fmi3DoStep, which returns at the
//! communication point. Its four outputs are read after every step:
//! `terminateSimulation` is kept for [`Instance3::terminate_requested`]
//! with `lastSuccessfulTime`; `earlyReturn` (not allowed, so a broken
//! promise) is an error; `eventHandlingNeeded` is the FMU's own business
//! without event mode and is ignored.
//!
//! The importer's value references are scalar indices into the model
//! description's variables (see [`crate::model_description`]): each maps
//! to the FMU's value reference, exact type and array element. A read of
//! scalar Float64 variables is one fmi3GetFloat64 call; an array element
//! is read with its whole array (and written by read-modify-write).

use std::ffi::{CStr, CString};
use std::os::raw::c_void;
use std::sync::atomic::Ordering;

use super::{same_len, FmuState, InstanceOptions, OncePerProcessSlot, NEXT_ID};
use crate::error::{Error, Result, Status};
use crate::ffi3::{Api3, Fmi3FmuState, Fmi3Instance, Fmi3Status, Fmi3String};
use crate::fmu::Fmu;
use crate::logger::{log_message3, LogEnv, LogMessage, LogMessages};
use crate::model_description::{Fmi3Scalar, Fmi3Type, ModelDescription};

/// One FMI 3.0 Co-Simulation instance.
pub(crate) struct Instance3 {
    fmu: Fmu,
    instance: Fmi3Instance,
    name: String,
    id: u64,
    live_states: Vec<Fmi3FmuState>,
    logging_on: bool,
    /// setup_experiment's (tolerance, start, stop), for
    /// fmi3EnterInitializationMode.
    experiment: (Option<f64>, f64, Option<f64>),
    /// The last fmi3DoStep's lastSuccessfulTime, and whether it asked to
    /// terminate.
    last_time: f64,
    terminate: bool,
    vr_scratch: Vec<u32>,
    log: Box<LogEnv>,
    // Released after fmi3FreeInstance (fields drop after `Drop::drop`).
    _once: Option<OncePerProcessSlot>,
}

// SAFETY: as for FMI 2.0, an instance may be used from any thread as long as
// calls on it are not concurrent; `Instance3` is not `Sync` and every call
// that reaches the FMU takes `&mut self`. The library stays loaded through
// the `Fmu` handle.
unsafe impl Send for Instance3 {}

/// The scalar behind the importer's value reference `h`.
fn scalar(md: &ModelDescription, h: u32) -> Result<Fmi3Scalar> {
    md.variables
        .get(h as usize)
        .and_then(|v| v.fmi3)
        .ok_or_else(|| {
            Error::InvalidArgument(format!(
                "{h} is not a scalar of {} ({} scalars)",
                md.model_name,
                md.variables.len()
            ))
        })
}

fn wrong(md: &ModelDescription, h: u32, message: String) -> Error {
    Error::WrongType {
        name: md
            .variables
            .get(h as usize)
            .map_or_else(|| h.to_string(), |v| v.name.clone()),
        message,
    }
}

impl Instance3 {
    pub(crate) fn new(fmu: &Fmu, name: &str, options: InstanceOptions) -> Result<Self> {
        let md = &fmu.inner.md;
        let cname = CString::new(name)
            .map_err(|_| Error::InvalidArgument(format!("instance name {name:?} contains NUL")))?;
        let token = CString::new(md.guid.as_str())
            .map_err(|_| Error::InvalidArgument("the instantiation token contains NUL".into()))?;
        // A native path with a trailing separator (FMI 3.0 §2.3.1).
        let mut resources = fmu.inner.extracted.join("resources").display().to_string();
        resources.push(std::path::MAIN_SEPARATOR);
        let resources = CString::new(resources)
            .map_err(|_| Error::InvalidArgument("the resource path contains NUL".into()))?;
        let once = OncePerProcessSlot::take(fmu, name)?;
        let log = LogEnv::new(options.echo_log).named(name);
        // SAFETY: all strings are NUL-terminated and outlive the call (the
        // FMU must copy what it keeps); the log environment is boxed and
        // lives until after fmi3FreeInstance.
        let instance = unsafe {
            (fmu.inner.api3().instantiate_co_simulation)(
                cname.as_ptr(),
                token.as_ptr(),
                resources.as_ptr(),
                options.visible,
                options.logging_on,
                false,
                false,
                std::ptr::null(),
                0,
                &*log as *const LogEnv as *mut c_void,
                Some(log_message3),
                None,
            )
        };
        if instance.is_null() {
            return Err(Error::InstantiateFailed {
                model: md.model_name.clone(),
                instance: name.to_string(),
                log: LogMessages(log.buffer().take()),
            });
        }
        Ok(Instance3 {
            fmu: fmu.clone(),
            instance,
            name: name.to_string(),
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            live_states: Vec::new(),
            logging_on: options.logging_on,
            experiment: (None, 0.0, None),
            last_time: 0.0,
            terminate: false,
            vr_scratch: Vec::new(),
            log,
            _once: once,
        })
    }

    fn api(&self) -> &Api3 {
        self.fmu.inner.api3()
    }

    fn md(&self) -> &ModelDescription {
        &self.fmu.inner.md
    }

    pub fn fmu(&self) -> &Fmu {
        &self.fmu
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn take_log(&self) -> Vec<LogMessage> {
        self.log.buffer().take()
    }

    pub(crate) fn terminate_requested(&self) -> Option<f64> {
        self.terminate.then_some(self.last_time)
    }

    fn check(&self, function: &'static str, raw: Fmi3Status) -> Result<()> {
        match Status::from_raw(raw) {
            Status::Ok | Status::Warning => Ok(()),
            status => Err(Error::Call {
                function,
                status,
                instance: self.name.clone(),
                log: LogMessages(self.log.buffer().take()),
                logging_on: self.logging_on,
            }),
        }
    }

    fn unsupported(&self, function: &'static str) -> Error {
        Error::Unsupported {
            model: self.md().model_name.clone(),
            function,
        }
    }

    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Result<()> {
        let owned = categories
            .iter()
            .map(|c| CString::new(*c))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|_| Error::InvalidArgument("a log category contains NUL".into()))?;
        let ptrs: Vec<Fmi3String> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: live instance; ptrs has categories.len() valid C strings.
        let s = unsafe {
            (self.api().set_debug_logging)(
                self.instance,
                logging_on,
                ptrs.len(),
                if ptrs.is_empty() {
                    std::ptr::null()
                } else {
                    ptrs.as_ptr()
                },
            )
        };
        self.check("fmi3SetDebugLogging", s)?;
        self.logging_on = logging_on;
        Ok(())
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<()> {
        self.experiment = (tolerance, start_time, stop_time);
        self.last_time = start_time;
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> Result<()> {
        let (tol, start, stop) = self.experiment;
        // SAFETY: live instance; plain values.
        let s = unsafe {
            (self.api().enter_initialization_mode)(
                self.instance,
                tol.is_some(),
                tol.unwrap_or(0.0),
                start,
                stop.is_some(),
                stop.unwrap_or(0.0),
            )
        };
        self.check("fmi3EnterInitializationMode", s)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        // SAFETY: live instance.
        let s = unsafe { (self.api().exit_initialization_mode)(self.instance) };
        self.check("fmi3ExitInitializationMode", s)
    }

    pub fn terminate(&mut self) -> Result<()> {
        // SAFETY: live instance.
        let s = unsafe { (self.api().terminate)(self.instance) };
        self.check("fmi3Terminate", s)
    }

    pub fn reset(&mut self) -> Result<()> {
        // SAFETY: live instance.
        let s = unsafe { (self.api().reset)(self.instance) };
        self.terminate = false;
        self.check("fmi3Reset", s)
    }

    pub fn do_step(&mut self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<()> {
        let (mut event, mut terminate, mut early) = (false, false, false);
        let mut last = t;
        // SAFETY: live instance; four valid out pointers.
        let s = unsafe {
            (self.api().do_step)(
                self.instance,
                t,
                h,
                no_set_fmu_state_prior,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        self.check("fmi3DoStep", s)?;
        self.terminate = terminate;
        self.last_time = last;
        if early && !terminate {
            return Err(Error::Call {
                function: "fmi3DoStep",
                status: Status::Discard,
                instance: self.name.clone(),
                log: LogMessages(vec![LogMessage {
                    instance: self.name.clone(),
                    status: Status::Error,
                    category: "importer".into(),
                    message: format!(
                        "returned early at t = {last} although early return was not allowed"
                    ),
                }]),
                logging_on: self.logging_on,
            });
        }
        Ok(())
    }

    pub fn cancel_step(&mut self) -> Result<()> {
        Err(self.unsupported("fmi2CancelStep (FMI 2.0 only)"))
    }

    pub fn last_successful_time(&mut self) -> Result<f64> {
        Ok(self.last_time)
    }

    pub fn terminated(&mut self) -> Result<bool> {
        Ok(self.terminate)
    }

    pub fn do_step_status(&mut self) -> Result<Status> {
        Err(self.unsupported("fmi2GetStatus (FMI 2.0 only)"))
    }

    pub fn pending_status(&mut self) -> Result<String> {
        Err(self.unsupported("fmi2GetStringStatus (FMI 2.0 only)"))
    }

    /// The FMU value reference of a scalar, non-array Float64 or Float32.
    fn float_vr(&self, h: u32) -> Result<u32> {
        let s = scalar(self.md(), h)?;
        if !s.ty.is_float() || s.element.is_some() {
            return Err(wrong(
                self.md(),
                h,
                "a directional derivative needs scalar Float variables".into(),
            ));
        }
        Ok(s.value_reference)
    }

    pub fn get_directional_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<()> {
        same_len(known.len(), dv_known.len())?;
        same_len(unknown.len(), dv_unknown.len())?;
        let f = self
            .api()
            .get_directional_derivative
            .ok_or_else(|| self.unsupported("fmi3GetDirectionalDerivative"))?;
        let u: Vec<u32> = unknown
            .iter()
            .map(|&h| self.float_vr(h))
            .collect::<Result<_>>()?;
        let k: Vec<u32> = known
            .iter()
            .map(|&h| self.float_vr(h))
            .collect::<Result<_>>()?;
        // SAFETY: live instance; each pointer/length pair matches.
        let s = unsafe {
            f(
                self.instance,
                u.as_ptr(),
                u.len(),
                k.as_ptr(),
                k.len(),
                dv_known.as_ptr(),
                dv_known.len(),
                dv_unknown.as_mut_ptr(),
                dv_unknown.len(),
            )
        };
        self.check("fmi3GetDirectionalDerivative", s)
    }

    pub fn set_real_input_derivatives(&mut self, _: &[u32], _: &[i32], _: &[f64]) -> Result<()> {
        Err(self.unsupported("fmi2SetRealInputDerivatives (FMI 2.0 only)"))
    }

    pub fn get_real_output_derivatives(
        &mut self,
        _: &[u32],
        _: &[i32],
        _: &mut [f64],
    ) -> Result<()> {
        Err(self.unsupported("fmi2GetRealOutputDerivatives (FMI 2.0 only)"))
    }

    // ------------------------------------------------ typed whole variables

    /// The whole variable of `s` as f64 (a Float type).
    fn read_floats(&mut self, s: Fmi3Scalar) -> Result<Vec<f64>> {
        let n = s.element.map_or(1, |e| e.1);
        let vr = s.value_reference;
        match s.ty {
            Fmi3Type::Float64 => {
                let mut buf = vec![0.0f64; n];
                // SAFETY: live instance; one value reference, n values.
                let st =
                    unsafe { (self.api().get_float64)(self.instance, &vr, 1, buf.as_mut_ptr(), n) };
                self.check("fmi3GetFloat64", st)?;
                Ok(buf)
            }
            Fmi3Type::Float32 => {
                let mut buf = vec![0.0f32; n];
                // SAFETY: as above.
                let st =
                    unsafe { (self.api().get_float32)(self.instance, &vr, 1, buf.as_mut_ptr(), n) };
                self.check("fmi3GetFloat32", st)?;
                Ok(buf.into_iter().map(f64::from).collect())
            }
            _ => Err(Error::InvalidArgument("not a Float variable".into())),
        }
    }

    fn write_floats(&mut self, s: Fmi3Scalar, values: &[f64]) -> Result<()> {
        let vr = s.value_reference;
        let n = values.len();
        match s.ty {
            Fmi3Type::Float64 => {
                // SAFETY: live instance; one value reference, n values.
                let st =
                    unsafe { (self.api().set_float64)(self.instance, &vr, 1, values.as_ptr(), n) };
                self.check("fmi3SetFloat64", st)
            }
            Fmi3Type::Float32 => {
                let buf: Vec<f32> = values.iter().map(|&x| x as f32).collect();
                // SAFETY: as above.
                let st =
                    unsafe { (self.api().set_float32)(self.instance, &vr, 1, buf.as_ptr(), n) };
                self.check("fmi3SetFloat32", st)
            }
            _ => Err(Error::InvalidArgument("not a Float variable".into())),
        }
    }

    /// The whole variable of `s` as i128 (an integer, Enumeration or
    /// Boolean type: every value fits exactly).
    fn read_ints(&mut self, s: Fmi3Scalar) -> Result<Vec<i128>> {
        let n = s.element.map_or(1, |e| e.1);
        let vr = s.value_reference;
        macro_rules! get {
            ($f:ident, $t:ty, $name:literal) => {{
                let mut buf: Vec<$t> = vec![Default::default(); n];
                // SAFETY: live instance; one value reference, n values.
                let st = unsafe { (self.api().$f)(self.instance, &vr, 1, buf.as_mut_ptr(), n) };
                self.check($name, st)?;
                buf.into_iter().map(i128::from).collect()
            }};
        }
        Ok(match s.ty {
            Fmi3Type::Int8 => get!(get_int8, i8, "fmi3GetInt8"),
            Fmi3Type::UInt8 => get!(get_uint8, u8, "fmi3GetUInt8"),
            Fmi3Type::Int16 => get!(get_int16, i16, "fmi3GetInt16"),
            Fmi3Type::UInt16 => get!(get_uint16, u16, "fmi3GetUInt16"),
            Fmi3Type::Int32 => get!(get_int32, i32, "fmi3GetInt32"),
            Fmi3Type::UInt32 => get!(get_uint32, u32, "fmi3GetUInt32"),
            Fmi3Type::Int64 | Fmi3Type::Enumeration => get!(get_int64, i64, "fmi3GetInt64"),
            Fmi3Type::UInt64 => get!(get_uint64, u64, "fmi3GetUInt64"),
            Fmi3Type::Boolean => get!(get_boolean, bool, "fmi3GetBoolean"),
            _ => return Err(Error::InvalidArgument("not an integer variable".into())),
        })
    }

    fn write_ints(&mut self, h: u32, s: Fmi3Scalar, values: &[i128]) -> Result<()> {
        let n = values.len();
        let vr = s.value_reference;
        macro_rules! set {
            ($f:ident, $t:ty, $name:literal) => {{
                let buf: Vec<$t> = values
                    .iter()
                    .map(|&x| {
                        <$t>::try_from(x).map_err(|_| {
                            wrong(self.md(), h, format!("{x} is out of range for {:?}", s.ty))
                        })
                    })
                    .collect::<Result<_>>()?;
                // SAFETY: live instance; one value reference, n values.
                let st = unsafe { (self.api().$f)(self.instance, &vr, 1, buf.as_ptr(), n) };
                self.check($name, st)
            }};
        }
        match s.ty {
            Fmi3Type::Int8 => set!(set_int8, i8, "fmi3SetInt8"),
            Fmi3Type::UInt8 => set!(set_uint8, u8, "fmi3SetUInt8"),
            Fmi3Type::Int16 => set!(set_int16, i16, "fmi3SetInt16"),
            Fmi3Type::UInt16 => set!(set_uint16, u16, "fmi3SetUInt16"),
            Fmi3Type::Int32 => set!(set_int32, i32, "fmi3SetInt32"),
            Fmi3Type::UInt32 => set!(set_uint32, u32, "fmi3SetUInt32"),
            Fmi3Type::Int64 | Fmi3Type::Enumeration => set!(set_int64, i64, "fmi3SetInt64"),
            Fmi3Type::UInt64 => set!(set_uint64, u64, "fmi3SetUInt64"),
            Fmi3Type::Boolean => {
                let buf: Vec<bool> = values.iter().map(|&x| x != 0).collect();
                // SAFETY: as above.
                let st =
                    unsafe { (self.api().set_boolean)(self.instance, &vr, 1, buf.as_ptr(), n) };
                self.check("fmi3SetBoolean", st)
            }
            _ => Err(Error::InvalidArgument("not an integer variable".into())),
        }
    }

    /// The whole String or Binary variable of `s` (Binary as hex).
    fn read_strings(&mut self, s: Fmi3Scalar) -> Result<Vec<String>> {
        let n = s.element.map_or(1, |e| e.1);
        let vr = s.value_reference;
        match s.ty {
            Fmi3Type::String => {
                let mut ptrs: Vec<Fmi3String> = vec![std::ptr::null(); n];
                // SAFETY: live instance; one value reference, n values.
                let st =
                    unsafe { (self.api().get_string)(self.instance, &vr, 1, ptrs.as_mut_ptr(), n) };
                self.check("fmi3GetString", st)?;
                Ok(ptrs
                    .iter()
                    .map(|&p| {
                        if p.is_null() {
                            String::new()
                        } else {
                            // SAFETY: NUL-terminated, valid until the next
                            // call on this instance; copied now.
                            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
                        }
                    })
                    .collect())
            }
            Fmi3Type::Binary => {
                let mut sizes = vec![0usize; n];
                let mut ptrs: Vec<*const u8> = vec![std::ptr::null(); n];
                // SAFETY: live instance; one value reference, n sizes and values.
                let st = unsafe {
                    (self.api().get_binary)(
                        self.instance,
                        &vr,
                        1,
                        sizes.as_mut_ptr(),
                        ptrs.as_mut_ptr(),
                        n,
                    )
                };
                self.check("fmi3GetBinary", st)?;
                Ok(ptrs
                    .iter()
                    .zip(&sizes)
                    .map(|(&p, &len)| {
                        if p.is_null() {
                            return String::new();
                        }
                        // SAFETY: the FMU returns `len` valid bytes, valid
                        // until the next call; copied now.
                        let b = unsafe { std::slice::from_raw_parts(p, len) };
                        b.iter().map(|x| format!("{x:02x}")).collect()
                    })
                    .collect())
            }
            _ => Err(Error::InvalidArgument("not a String variable".into())),
        }
    }

    fn write_strings(&mut self, h: u32, s: Fmi3Scalar, values: &[String]) -> Result<()> {
        let n = values.len();
        let vr = s.value_reference;
        match s.ty {
            Fmi3Type::String => {
                let owned = values
                    .iter()
                    .map(|v| CString::new(v.as_str()))
                    .collect::<std::result::Result<Vec<_>, _>>()
                    .map_err(|_| Error::InvalidArgument("a string value contains NUL".into()))?;
                let ptrs: Vec<Fmi3String> = owned.iter().map(|c| c.as_ptr()).collect();
                // SAFETY: live instance; n valid C strings.
                let st =
                    unsafe { (self.api().set_string)(self.instance, &vr, 1, ptrs.as_ptr(), n) };
                self.check("fmi3SetString", st)
            }
            Fmi3Type::Binary => {
                let bytes: Vec<Vec<u8>> = values
                    .iter()
                    .map(|v| {
                        from_hex(v)
                            .ok_or_else(|| wrong(self.md(), h, format!("{v:?} is not hex bytes")))
                    })
                    .collect::<Result<_>>()?;
                let sizes: Vec<usize> = bytes.iter().map(Vec::len).collect();
                let ptrs: Vec<*const u8> = bytes.iter().map(|b| b.as_ptr()).collect();
                // SAFETY: live instance; n sizes and byte buffers.
                let st = unsafe {
                    (self.api().set_binary)(self.instance, &vr, 1, sizes.as_ptr(), ptrs.as_ptr(), n)
                };
                self.check("fmi3SetBinary", st)
            }
            _ => Err(Error::InvalidArgument("not a String variable".into())),
        }
    }

    // ---------------------------------------- values by scalar reference

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        // One call when every scalar is a scalar Float64 (the common case;
        // no allocation once the scratch has grown).
        self.vr_scratch.clear();
        let md = &self.fmu.inner.md;
        for &h in vrs {
            match scalar(md, h)? {
                Fmi3Scalar {
                    ty: Fmi3Type::Float64,
                    value_reference,
                    element: None,
                } => self.vr_scratch.push(value_reference),
                _ => break,
            }
        }
        if self.vr_scratch.len() == vrs.len() {
            let n = vrs.len();
            // SAFETY: live instance; n value references and n values.
            let st = unsafe {
                (self.api().get_float64)(
                    self.instance,
                    self.vr_scratch.as_ptr(),
                    n,
                    values.as_mut_ptr(),
                    n,
                )
            };
            return self.check("fmi3GetFloat64", st);
        }
        for (out, &h) in values.iter_mut().zip(vrs) {
            let s = scalar(self.md(), h)?;
            if !s.ty.is_float() {
                return Err(wrong(self.md(), h, format!("is {:?}, not a Float", s.ty)));
            }
            let all = self.read_floats(s)?;
            *out = all[s.element.map_or(0, |e| e.0)];
        }
        Ok(())
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        self.vr_scratch.clear();
        let md = &self.fmu.inner.md;
        for &h in vrs {
            match scalar(md, h)? {
                Fmi3Scalar {
                    ty: Fmi3Type::Float64,
                    value_reference,
                    element: None,
                } => self.vr_scratch.push(value_reference),
                _ => break,
            }
        }
        if self.vr_scratch.len() == vrs.len() {
            let n = vrs.len();
            // SAFETY: live instance; n value references and n values.
            let st = unsafe {
                (self.api().set_float64)(
                    self.instance,
                    self.vr_scratch.as_ptr(),
                    n,
                    values.as_ptr(),
                    n,
                )
            };
            return self.check("fmi3SetFloat64", st);
        }
        for (&x, &h) in values.iter().zip(vrs) {
            let s = scalar(self.md(), h)?;
            if !s.ty.is_float() {
                return Err(wrong(self.md(), h, format!("is {:?}, not a Float", s.ty)));
            }
            match s.element {
                None => self.write_floats(s, &[x])?,
                Some((i, _)) => {
                    let mut all = self.read_floats(s)?;
                    all[i] = x;
                    self.write_floats(s, &all)?;
                }
            }
        }
        Ok(())
    }

    fn get_ints(
        &mut self,
        vrs: &[u32],
        mut put: impl FnMut(usize, u32, i128) -> Result<()>,
    ) -> Result<()> {
        for (k, &h) in vrs.iter().enumerate() {
            let s = scalar(self.md(), h)?;
            let all = self.read_ints(s)?;
            put(k, h, all[s.element.map_or(0, |e| e.0)])?;
        }
        Ok(())
    }

    fn set_ints(&mut self, vrs: &[u32], values: impl Fn(usize) -> i128) -> Result<()> {
        for (k, &h) in vrs.iter().enumerate() {
            let s = scalar(self.md(), h)?;
            let x = values(k);
            match s.element {
                None => self.write_ints(h, s, &[x])?,
                Some((i, _)) => {
                    let mut all = self.read_ints(s)?;
                    all[i] = x;
                    self.write_ints(h, s, &all)?;
                }
            }
        }
        Ok(())
    }

    fn check_kind(&self, vrs: &[u32], ok: impl Fn(Fmi3Type) -> bool, what: &str) -> Result<()> {
        for &h in vrs {
            let s = scalar(self.md(), h)?;
            if !ok(s.ty) {
                return Err(wrong(self.md(), h, format!("is {:?}, not {what}", s.ty)));
            }
        }
        Ok(())
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        let int = |t: Fmi3Type| t.is_integer() || t == Fmi3Type::Enumeration;
        self.check_kind(vrs, int, "an integer")?;
        let md = self.fmu.clone();
        self.get_ints(vrs, |k, h, x| {
            values[k] = i32::try_from(x).map_err(|_| {
                wrong(
                    md.model_description(),
                    h,
                    format!("{x} does not fit an i32"),
                )
            })?;
            Ok(())
        })
    }

    pub fn get_int64(&mut self, vrs: &[u32], values: &mut [i64]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        let int = |t: Fmi3Type| t.is_integer() || t == Fmi3Type::Enumeration;
        self.check_kind(vrs, int, "an integer")?;
        let md = self.fmu.clone();
        self.get_ints(vrs, |k, h, x| {
            values[k] = i64::try_from(x).map_err(|_| {
                wrong(
                    md.model_description(),
                    h,
                    format!("{x} does not fit an i64"),
                )
            })?;
            Ok(())
        })
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        let int = |t: Fmi3Type| t.is_integer() || t == Fmi3Type::Enumeration;
        self.check_kind(vrs, int, "an integer")?;
        self.set_ints(vrs, |k| i128::from(values[k]))
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        self.check_kind(vrs, |t| t == Fmi3Type::Boolean, "a Boolean")?;
        self.get_ints(vrs, |k, _, x| {
            values[k] = x != 0;
            Ok(())
        })
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        self.check_kind(vrs, |t| t == Fmi3Type::Boolean, "a Boolean")?;
        self.set_ints(vrs, |k| i128::from(values[k]))
    }

    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        let text = |t: Fmi3Type| matches!(t, Fmi3Type::String | Fmi3Type::Binary);
        self.check_kind(vrs, text, "a String or Binary")?;
        let mut out = Vec::with_capacity(vrs.len());
        for &h in vrs {
            let s = scalar(self.md(), h)?;
            let mut all = self.read_strings(s)?;
            out.push(std::mem::take(&mut all[s.element.map_or(0, |e| e.0)]));
        }
        Ok(out)
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        let text = |t: Fmi3Type| matches!(t, Fmi3Type::String | Fmi3Type::Binary);
        self.check_kind(vrs, text, "a String or Binary")?;
        for (&v, &h) in values.iter().zip(vrs) {
            let s = scalar(self.md(), h)?;
            match s.element {
                None => self.write_strings(h, s, &[v.to_owned()])?,
                Some((i, _)) => {
                    let mut all = self.read_strings(s)?;
                    all[i] = v.to_owned();
                    self.write_strings(h, s, &all)?;
                }
            }
        }
        Ok(())
    }

    // ------------------------------------------------------------ FMU state

    pub fn get_fmu_state(&mut self) -> Result<FmuState> {
        let f = self
            .api()
            .get_fmu_state
            .ok_or_else(|| self.unsupported("fmi3GetFMUState"))?;
        let mut ptr: Fmi3FmuState = std::ptr::null_mut();
        // SAFETY: live instance; ptr is NULL, so the FMU allocates a new state.
        let s = unsafe { f(self.instance, &mut ptr) };
        self.check("fmi3GetFMUState", s)?;
        Ok(self.adopt(ptr))
    }

    pub fn update_fmu_state(&mut self, state: &mut FmuState) -> Result<()> {
        self.owns(state)?;
        let f = self
            .api()
            .get_fmu_state
            .ok_or_else(|| self.unsupported("fmi3GetFMUState"))?;
        let old = state.ptr;
        // SAFETY: live instance; state.ptr is a state of this instance.
        let s = unsafe { f(self.instance, &mut state.ptr) };
        if state.ptr != old {
            self.live_states.retain(|&p| p != old);
            self.live_states.push(state.ptr);
        }
        self.check("fmi3GetFMUState", s)
    }

    pub fn set_fmu_state(&mut self, state: &FmuState) -> Result<()> {
        self.owns(state)?;
        let f = self
            .api()
            .set_fmu_state
            .ok_or_else(|| self.unsupported("fmi3SetFMUState"))?;
        // SAFETY: live instance; state.ptr is a live state of this instance.
        let s = unsafe { f(self.instance, state.ptr) };
        self.check("fmi3SetFMUState", s)
    }

    pub fn free_fmu_state(&mut self, state: FmuState) -> Result<()> {
        self.owns(&state)?;
        self.live_states.retain(|&p| p != state.ptr);
        self.free_raw_state(state.ptr)
    }

    pub fn serialize_fmu_state(&mut self, state: &FmuState) -> Result<Vec<u8>> {
        self.owns(state)?;
        let api = self.api();
        let size_fn = api
            .serialized_fmu_state_size
            .ok_or_else(|| self.unsupported("fmi3SerializedFMUStateSize"))?;
        let ser_fn = api
            .serialize_fmu_state
            .ok_or_else(|| self.unsupported("fmi3SerializeFMUState"))?;
        let mut size = 0usize;
        // SAFETY: live instance and state; size is a valid out pointer.
        let s = unsafe { size_fn(self.instance, state.ptr, &mut size) };
        self.check("fmi3SerializedFMUStateSize", s)?;
        let mut buf = vec![0u8; size];
        // SAFETY: buf has `size` bytes.
        let s = unsafe { ser_fn(self.instance, state.ptr, buf.as_mut_ptr(), size) };
        self.check("fmi3SerializeFMUState", s)?;
        Ok(buf)
    }

    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<FmuState> {
        let f = self
            .api()
            .deserialize_fmu_state
            .ok_or_else(|| self.unsupported("fmi3DeserializeFMUState"))?;
        let mut ptr: Fmi3FmuState = std::ptr::null_mut();
        // SAFETY: live instance; bytes is a valid buffer of its length.
        let s = unsafe { f(self.instance, bytes.as_ptr(), bytes.len(), &mut ptr) };
        self.check("fmi3DeserializeFMUState", s)?;
        Ok(self.adopt(ptr))
    }

    fn adopt(&mut self, ptr: Fmi3FmuState) -> FmuState {
        self.live_states.push(ptr);
        FmuState {
            ptr,
            owner: self.id,
        }
    }

    fn owns(&self, state: &FmuState) -> Result<()> {
        if state.owner != self.id {
            return Err(Error::InvalidArgument(format!(
                "FMU state belongs to another instance than '{}'",
                self.name
            )));
        }
        Ok(())
    }

    fn free_raw_state(&mut self, mut ptr: Fmi3FmuState) -> Result<()> {
        let f = self
            .api()
            .free_fmu_state
            .ok_or_else(|| self.unsupported("fmi3FreeFMUState"))?;
        // SAFETY: live instance; ptr is a state of this instance not yet freed.
        let s = unsafe { f(self.instance, &mut ptr) };
        self.check("fmi3FreeFMUState", s)
    }
}

impl Drop for Instance3 {
    fn drop(&mut self) {
        for ptr in std::mem::take(&mut self.live_states) {
            let _ = self.free_raw_state(ptr);
        }
        // SAFETY: the instance is live and freed exactly once; fmi3FreeInstance
        // is allowed in every state. The log environment is dropped after
        // this (fields drop after `drop` returns).
        unsafe { (self.api().free_instance)(self.instance) };
    }
}

/// Bytes from hex text (two digits a byte, either case).
fn from_hex(s: &str) -> Option<Vec<u8>> {
    let s = s.trim();
    if !s.len().is_multiple_of(2) {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::from_hex;

    #[test]
    fn hex_round_trips() {
        assert_eq!(from_hex("666f6F"), Some(b"foo".to_vec()));
        assert_eq!(from_hex(""), Some(Vec::new()));
        assert_eq!(from_hex("abc"), None);
        assert_eq!(from_hex("zz"), None);
    }
}
