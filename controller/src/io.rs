//! The controller side of a task: how a policy reads raw plant values and
//! what its commands mean physically (issue #18's task file).
//!
//! A policy acts in its own space: an observation `obs` (divided by
//! `obs_scale` into the network) and a command `a ∈ [−1, 1]` per output.
//! [`TaskIo`] is the map between that space and the plant's: which plant
//! variable each observation reads ([`IoInput::plant`]), whether it is an
//! error against a setpoint ([`IoInput::setpoint`]) and wrapped as an angle
//! ([`IoInput::wrap`]), and which plant input each command drives, over
//! which physical range and about which trim ([`IoOutput`]). It is stored
//! in the policy file (`PolicyFile::io`; absent = the named laws' plant,
//! its variables read and written as they are) and used by the task
//! environment (training, evaluation, `simulate`) and by the controller FMU
//! (its variable table is generated from it): one implementation, so all of
//! them act bit for bit the same.
//!
//! - [`TaskIo::observe`]: `obs_i = raw_i − sp[setpoint_i]` (exactly `raw_i`
//!   without a setpoint), then [`wrap_angle`] when `wrap`.
//! - [`TaskIo::actuate`]: the piecewise-linear trim map `u = trim + a·(hi −
//!   trim)` for `a ≥ 0`, `u = trim + a·(trim − lo)` for `a < 0`, so `a = 0`
//!   is the trim command exactly, `a = ±1` the range's ends (kept inside
//!   `[lo, hi]`); exactly `a` (no arithmetic, so commands in [−1, 1] keep
//!   their bits) when the range is `[−1, 1]` and the trim 0.
//!
//! Invariant: `observe` and `actuate` never allocate (the controller FMU and
//! the environments call them every step).

use std::collections::HashSet;
use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

/// The controller's interface to one task: its inputs (observation order),
/// setpoints (target order) and outputs (action order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskIo {
    /// One per observation, in the network's input order.
    pub inputs: Vec<IoInput>,
    /// The setpoints the inputs may be errors against, in target order.
    pub setpoints: Vec<IoSetpoint>,
    /// One per command, in the network's output order.
    pub outputs: Vec<IoOutput>,
    /// Integral-of-error observations after the inputs ([`IoIntegral`];
    /// absent: none, the observation is the inputs alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integral: Option<IoIntegral>,
}

/// Integral-of-error observations (issue #26): offset-free tracking for a
/// policy, as the I of a PI controller. Integral j integrates the error
/// observation `inputs[j]` (an input with a setpoint): with `e` the
/// observation after step k and `a` the command held over that step,
///
/// ```text
/// z_j ← clamp(z_j + e·dt, −limit_j, limit_j)   if |e| ≤ band_j and every |a_i| < saturation
/// z_j ← z_j                                     otherwise (anti-windup: frozen)
/// ```
///
/// from z = 0 at the episode's start, and the observation is `z_j /
/// limit_j` ∈ [−1, 1]. Integrating only inside the band keeps the large
/// errors of a transient out of it (no windup from the step itself);
/// freezing while a command saturates is conditional integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoIntegral {
    /// The input each integral integrates (indices into
    /// [`TaskIo::inputs`], each with a setpoint).
    pub inputs: Vec<usize>,
    /// The error band inside which each integrates (|e| ≤ band), > 0.
    pub band: Vec<f64>,
    /// The clamp |z| ≤ limit, > 0; the observation is z / limit.
    pub limit: Vec<f64>,
    /// A command |a| ≥ this (in the actor's [−1, 1]) freezes every
    /// integral, in (0, 1].
    pub saturation: f64,
    /// The control step the integrals advance by, s, > 0.
    pub dt: f64,
}

/// The integrals' state over an episode ([`TaskIo::observe_full`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IntegralState {
    /// The committed integrals z (after the last command).
    z: Vec<f64>,
    /// The integrals the last observation used (committed by
    /// [`IntegralState::commit`]).
    next: Vec<f64>,
    /// The last committed command (the anti-windup's saturation test).
    last_a: Vec<f64>,
    /// A command has been committed since the reset (the first observation
    /// of an episode integrates nothing).
    has_a: bool,
}

impl IntegralState {
    /// The state of an episode's start for `io` (z = 0, no command yet).
    pub fn new(io: &TaskIo) -> Self {
        let n = io.integral.as_ref().map_or(0, |i| i.inputs.len());
        Self::with_widths(n, io.outputs.len())
    }

    /// The state of `n` integrals over `act_dim` commands.
    pub fn with_widths(n: usize, act_dim: usize) -> Self {
        IntegralState {
            z: vec![0.0; n],
            next: vec![0.0; n],
            last_a: vec![0.0; act_dim],
            has_a: false,
        }
    }

    /// Back to the episode's start.
    pub fn reset(&mut self) {
        self.z.fill(0.0);
        self.next.fill(0.0);
        self.last_a.fill(0.0);
        self.has_a = false;
    }

    /// Commits the integrals the last observation used and `a`, the
    /// command acted on it (held over the next step; one value per
    /// command).
    pub fn commit(&mut self, a: &[f64]) {
        self.z.copy_from_slice(&self.next);
        self.last_a.copy_from_slice(a);
        self.has_a = true;
    }

    /// The committed integrals z, the last command, and whether one was
    /// committed (an FMU state's payload).
    pub fn parts(&self) -> (&[f64], &[f64], bool) {
        (&self.z, &self.last_a, self.has_a)
    }

    /// Restores [`IntegralState::parts`] (widths must match).
    pub fn set_parts(&mut self, z: &[f64], last_a: &[f64], has_a: bool) {
        self.z.copy_from_slice(z);
        self.next.copy_from_slice(z);
        self.last_a.copy_from_slice(last_a);
        self.has_a = has_a;
    }
}

/// One observation: a plant variable read raw, optionally as an error
/// against a setpoint and wrapped as an angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoInput {
    /// The controller FMU's input name (e.g. `theta_meas`, or the task's
    /// `controller_input`, e.g. `theta`).
    pub name: String,
    /// The plant variable it reads (e.g. `theta_meas`).
    pub plant: String,
    /// Index into [`TaskIo::setpoints`]: the observation is `raw − sp`.
    /// Absent: the raw value itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoint: Option<usize>,
    /// Wrap the observation into (−π, π] ([`wrap_angle`]): an angle error.
    #[serde(default, skip_serializing_if = "is_false")]
    pub wrap: bool,
}

/// A setpoint the controller tracks: a tunable parameter of the controller
/// FMU, drawn per episode in training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoSetpoint {
    /// The controller FMU's parameter name (e.g. `theta_ref`).
    pub name: String,
    /// Its start value in the FMU (the task's nominal setpoint).
    pub start: f64,
}

/// One command: the plant input it drives, its physical range and trim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoOutput {
    /// The plant input it drives (also the controller FMU's output name).
    pub name: String,
    /// The physical range `[lo, hi]` (plant units) that `a ∈ [−1, 1]` maps
    /// onto, `lo < hi`.
    pub range: [f64; 2],
    /// The command at `a = 0` (the equilibrium the actor is exact at), in
    /// `[lo, hi]`. Default 0. (Written unless it is +0.0, so a −0.0 reads
    /// back with its sign.)
    #[serde(default, skip_serializing_if = "is_positive_zero")]
    pub trim: f64,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_positive_zero(x: &f64) -> bool {
    x.to_bits() == 0
}

/// `x` wrapped into (−π, π]: `x` itself (the same bits) when it is already
/// inside, else `x − 2πk` for the integer k that brings it there (−π maps
/// to π). NaN and ±∞ give NaN.
pub fn wrap_angle(x: f64) -> f64 {
    if x > -PI && x <= PI {
        return x;
    }
    // [0, 2π] (rem_euclid may round up to 2π for a tiny negative x).
    let y = x.rem_euclid(TAU);
    // y − 2π is exact for y in (π, 2π] (Sterbenz), so the result is > −π.
    if y > PI {
        y - TAU
    } else {
        y
    }
}

impl IoOutput {
    /// Whether the map is the identity: range `[−1, 1]` and trim 0.
    pub fn is_identity(&self) -> bool {
        self.range == [-1.0, 1.0] && self.trim == 0.0
    }

    /// The physical command for `a` (see [`TaskIo::actuate`]).
    #[inline]
    pub fn actuate(&self, a: f64) -> f64 {
        if self.is_identity() {
            return a;
        }
        let [lo, hi] = self.range;
        let t = self.trim;
        let u = if a >= 0.0 {
            t + a * (hi - t)
        } else {
            t + a * (t - lo)
        };
        // The two roundings can land an ulp outside at a = ±1: never past
        // the range a plant may declare as its input's min/max.
        u.clamp(lo, hi)
    }
}

impl TaskIo {
    /// The observation's width: the inputs, then the integrals.
    pub fn obs_dim(&self) -> usize {
        self.inputs.len() + self.integral.as_ref().map_or(0, |i| i.inputs.len())
    }

    /// The full observation ([`TaskIo::obs_dim`] values): [`TaskIo::observe`]
    /// of the inputs, then each integral's z / limit after integrating this
    /// observation's errors ([`IoIntegral`]; the state's `next`, committed
    /// by [`IntegralState::commit`] once the command is chosen). Without
    /// integrals exactly `observe`. Allocation-free.
    pub fn observe_full(
        &self,
        st: &mut IntegralState,
        raw: &[f64],
        setpoints: &[f64],
        obs: &mut [f64],
    ) {
        let n = self.inputs.len();
        assert_eq!(obs.len(), self.obs_dim(), "io: full observation width");
        let (head, tail) = obs.split_at_mut(n);
        self.observe(raw, setpoints, head);
        if let Some(ig) = &self.integral {
            ig.advance(st, head, tail);
        }
    }

    /// The observation from the raw plant values (`raw`, one per input, in
    /// input order) and the setpoints (one per [`TaskIo::setpoints`]):
    /// `obs_i = raw_i − setpoints[setpoint_i]` (exactly `raw_i` when the
    /// input has no setpoint), wrapped by [`wrap_angle`] when `wrap`.
    pub fn observe(&self, raw: &[f64], setpoints: &[f64], obs: &mut [f64]) {
        assert_eq!(raw.len(), self.inputs.len(), "io: raw input width");
        assert_eq!(obs.len(), self.inputs.len(), "io: observation width");
        assert_eq!(setpoints.len(), self.setpoints.len(), "io: setpoint width");
        for ((o, &r), inp) in obs.iter_mut().zip(raw).zip(&self.inputs) {
            let d = match inp.setpoint {
                Some(j) => r - setpoints[j],
                None => r,
            };
            *o = if inp.wrap { wrap_angle(d) } else { d };
        }
    }

    /// The physical commands from the actor's `a` (one per output, in
    /// [−1, 1]): `u_i = trim + a_i·(hi − trim)` for `a_i ≥ 0`, `trim +
    /// a_i·(trim − lo)` for `a_i < 0`; exactly `a_i` (no arithmetic) when
    /// the range is `[−1, 1]` and the trim 0. `a` is the policy's (already
    /// clipped) command; the result is kept inside `[lo, hi]` (the map's
    /// roundings may otherwise leave it an ulp outside at `a = ±1`).
    pub fn actuate(&self, a: &[f64], u: &mut [f64]) {
        assert_eq!(a.len(), self.outputs.len(), "io: command width");
        assert_eq!(u.len(), self.outputs.len(), "io: output width");
        for ((ui, &ai), o) in u.iter_mut().zip(a).zip(&self.outputs) {
            *ui = o.actuate(ai);
        }
    }

    /// Every problem with this io, one message each (empty = valid): at
    /// least one input and one output; names non-empty, without control
    /// characters or surrounding blanks, unique over inputs, setpoints and
    /// outputs together (they are all variables of the controller FMU);
    /// each input's plant variable named; setpoint indices in range;
    /// setpoint starts finite; ranges finite with `lo < hi`; trims finite
    /// and inside their range.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.inputs.is_empty() {
            p.push("io has no inputs".to_string());
        }
        if self.outputs.is_empty() {
            p.push("io has no outputs".to_string());
        }
        let mut seen = HashSet::new();
        let mut name = |what: String, n: &str, p: &mut Vec<String>| {
            if let Some(why) = bad_name(n) {
                p.push(format!("{what}: name {n:?} {why}"));
            } else if !seen.insert(n.to_owned()) {
                p.push(format!(
                    "{what}: name {n:?} is used twice (inputs, setpoints and outputs share the controller FMU's names)"
                ));
            }
        };
        for (i, inp) in self.inputs.iter().enumerate() {
            name(format!("io.inputs[{i}]"), &inp.name, &mut p);
            if let Some(why) = bad_name(&inp.plant) {
                p.push(format!("io.inputs[{i}]: plant {:?} {why}", inp.plant));
            }
            if let Some(j) = inp.setpoint {
                if j >= self.setpoints.len() {
                    p.push(format!(
                        "io.inputs[{i}] ({}): setpoint {j} is out of range ({} setpoints)",
                        inp.name,
                        self.setpoints.len()
                    ));
                }
            }
        }
        if let Some(ig) = &self.integral {
            p.extend(ig.problems(self));
        }
        for (j, sp) in self.setpoints.iter().enumerate() {
            name(format!("io.setpoints[{j}]"), &sp.name, &mut p);
            if !sp.start.is_finite() {
                p.push(format!(
                    "io.setpoints[{j}] ({}): start {} is not finite",
                    sp.name, sp.start
                ));
            }
        }
        for (k, o) in self.outputs.iter().enumerate() {
            name(format!("io.outputs[{k}]"), &o.name, &mut p);
            let [lo, hi] = o.range;
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                p.push(format!(
                    "io.outputs[{k}] ({}): range [{lo}, {hi}] is not finite with lo < hi",
                    o.name
                ));
            } else if !(o.trim >= lo && o.trim <= hi) {
                p.push(format!(
                    "io.outputs[{k}] ({}): trim {} is outside its range [{lo}, {hi}]",
                    o.name, o.trim
                ));
            }
        }
        p
    }

    /// [`TaskIo::problems`] as one result: `Err` joins the messages with "; ".
    pub fn validate(&self) -> Result<(), String> {
        let p = self.problems();
        if p.is_empty() {
            Ok(())
        } else {
            Err(p.join("; "))
        }
    }
}

impl IoIntegral {
    /// Integrates the error observations `obs` (the inputs' part of an
    /// observation) into the state's `next` and writes each z / limit into
    /// `out` (one per integral); see [`TaskIo::observe_full`].
    pub fn advance(&self, st: &mut IntegralState, obs: &[f64], out: &mut [f64]) {
        let frozen = !st.has_a || st.last_a.iter().any(|a| a.abs() >= self.saturation);
        for (j, &i) in self.inputs.iter().enumerate() {
            let e = obs[i];
            let z = st.z[j];
            // NaN is outside every band.
            let inside = e.abs() <= self.band[j];
            st.next[j] = if frozen || !inside {
                z
            } else {
                (z + e * self.dt).clamp(-self.limit[j], self.limit[j])
            };
            out[j] = st.next[j] / self.limit[j];
        }
    }

    /// Every problem with these integrals in `io`, one message each.
    pub fn problems(&self, io: &TaskIo) -> Vec<String> {
        let mut p = Vec::new();
        let n = self.inputs.len();
        if n == 0 {
            p.push("io.integral has no inputs (leave it out instead)".to_owned());
        }
        if self.band.len() != n || self.limit.len() != n {
            p.push(format!(
                "io.integral: {n} inputs but {} bands and {} limits",
                self.band.len(),
                self.limit.len()
            ));
        }
        for (j, &i) in self.inputs.iter().enumerate() {
            match io.inputs.get(i) {
                None => p.push(format!("io.integral.inputs[{j}] = {i}: no such input")),
                Some(inp) if inp.setpoint.is_none() => p.push(format!(
                    "io.integral.inputs[{j}] ({}) is not an error against a setpoint",
                    inp.name
                )),
                _ => {}
            }
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for (what, v) in [("band", &self.band), ("limit", &self.limit)] {
            if let Some(x) = v.iter().find(|&&x| !positive(x)) {
                p.push(format!("io.integral.{what}: {x} is not finite and > 0"));
            }
        }
        if !(self.saturation > 0.0 && self.saturation <= 1.0) {
            p.push(format!(
                "io.integral.saturation {} is not in (0, 1]",
                self.saturation
            ));
        }
        if !positive(self.dt) {
            p.push(format!("io.integral.dt {} is not finite and > 0", self.dt));
        }
        p
    }
}

/// Why `n` cannot be a variable name, if it cannot.
fn bad_name(n: &str) -> Option<&'static str> {
    if n.is_empty() {
        Some("is empty")
    } else if n.trim() != n {
        Some("has leading or trailing blanks")
    } else if n.chars().any(char::is_control) {
        Some("has a control character")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(name: &str, setpoint: Option<usize>, wrap: bool) -> IoInput {
        IoInput {
            name: name.into(),
            plant: name.into(),
            setpoint,
            wrap,
        }
    }

    fn output(name: &str, range: [f64; 2], trim: f64) -> IoOutput {
        IoOutput {
            name: name.into(),
            range,
            trim,
        }
    }

    /// theta_meas (error against theta_ref, wrapped), omega_meas; u.
    fn servo() -> TaskIo {
        TaskIo {
            integral: None,
            inputs: vec![
                input("theta_meas", Some(0), true),
                input("omega_meas", None, false),
            ],
            setpoints: vec![IoSetpoint {
                name: "theta_ref".into(),
                start: 1.0,
            }],
            outputs: vec![output("u", [-1.0, 1.0], 0.0)],
        }
    }

    /// The servo io with an integral on its error: band 0.1, limit 0.05,
    /// saturation 0.9, dt 0.01.
    fn servo_integral() -> TaskIo {
        TaskIo {
            integral: Some(IoIntegral {
                inputs: vec![0],
                band: vec![0.1],
                limit: vec![0.05],
                saturation: 0.9,
                dt: 0.01,
            }),
            ..servo()
        }
    }

    /// One observation of the integral io for θ_meas = `theta` (setpoint
    /// 1), after committing `a`.
    fn integral_after(io: &TaskIo, st: &mut IntegralState, theta: f64, a: Option<f64>) -> f64 {
        if let Some(a) = a {
            st.commit(&[a]);
        }
        let mut o = [0.0; 3];
        io.observe_full(st, &[theta, 0.0], &[1.0], &mut o);
        assert_eq!(o[0], theta - 1.0);
        o[2]
    }

    #[test]
    fn the_integral_integrates_inside_its_band_and_clamps_at_its_limit() {
        let io = servo_integral();
        assert_eq!(io.obs_dim(), 3);
        assert!(io.validate().is_ok());
        let mut st = IntegralState::new(&io);
        // The episode's first observation integrates nothing.
        assert_eq!(integral_after(&io, &mut st, 0.95, None), 0.0);
        // e = −0.05 inside the band: z = −0.05·0.01 → obs −0.01.
        let z = integral_after(&io, &mut st, 0.95, Some(0.2));
        assert!((z - (-0.0005 / 0.05)).abs() < 1e-15, "{z}");
        // A peek without a commit does not advance it.
        let mut o = [0.0; 3];
        io.observe_full(&mut st, &[0.95, 0.0], &[1.0], &mut o);
        assert_eq!(o[2], z);
        // Outside the band (|e| = 0.5): held.
        assert_eq!(integral_after(&io, &mut st, 0.5, Some(0.2)), z);
        // Many steps inside: clamped at −limit, observation −1 exactly.
        for _ in 0..200 {
            integral_after(&io, &mut st, 0.95, Some(0.2));
        }
        assert_eq!(integral_after(&io, &mut st, 0.95, Some(0.2)), -1.0);
        // And back: a positive error unwinds it.
        let back = integral_after(&io, &mut st, 1.05, Some(0.2));
        assert!(back > -1.0, "{back}");
        // Reset: zero again, and the first observation integrates nothing.
        st.reset();
        assert_eq!(integral_after(&io, &mut st, 0.95, None), 0.0);
    }

    #[test]
    fn a_saturated_command_freezes_the_integral() {
        let io = servo_integral();
        let mut st = IntegralState::new(&io);
        integral_after(&io, &mut st, 0.95, None);
        let z1 = integral_after(&io, &mut st, 0.95, Some(0.5));
        for a in [0.9, -0.95, 1.0] {
            assert_eq!(integral_after(&io, &mut st, 0.95, Some(a)), z1, "a = {a}");
        }
        let z2 = integral_after(&io, &mut st, 0.95, Some(0.89));
        assert!(z2 < z1, "{z2} {z1}");
    }

    #[test]
    fn bad_integrals_are_named() {
        let mut io = servo_integral();
        let ig = io.integral.as_mut().unwrap();
        ig.inputs = vec![1, 5];
        ig.band = vec![0.0];
        ig.saturation = 1.5;
        let p = io.problems().join("\n");
        for want in [
            "1 bands and 1 limits",
            "(omega_meas) is not an error against a setpoint",
            "inputs[1] = 5: no such input",
            "band: 0 is not finite and > 0",
            "saturation 1.5 is not in (0, 1]",
        ] {
            assert!(p.contains(want), "{want}: {p}");
        }
    }

    /// Values of every kind: zeros of both signs, subnormals, ±1, beyond,
    /// extremes, infinities, NaN.
    fn specials() -> Vec<f64> {
        let mut v = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            1.0,
            -1.0,
            0.5,
            -0.25,
            1.0 + f64::EPSILON,
            -1.0 - f64::EPSILON,
            3.0,
            -7.5,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        v.extend((0..200).map(|i| ((i as f64) * 0.731).sin() * 1.3));
        v
    }

    #[test]
    fn the_identity_map_returns_a_bit_for_bit() {
        let io = TaskIo {
            integral: None,
            inputs: vec![input("y", None, false)],
            setpoints: vec![],
            outputs: vec![
                output("u", [-1.0, 1.0], 0.0),
                output("v", [-1.0, 1.0], -0.0),
            ],
        };
        assert!(io.outputs.iter().all(IoOutput::is_identity));
        for &a in &specials() {
            let mut u = [7.0; 2];
            io.actuate(&[a, a], &mut u);
            assert_eq!(u[0].to_bits(), a.to_bits(), "a = {a:e}");
            assert_eq!(u[1].to_bits(), a.to_bits(), "a = {a:e} (trim -0)");
        }
    }

    #[test]
    fn observe_without_setpoint_or_wrap_is_the_raw_value_bit_for_bit() {
        let io = TaskIo {
            integral: None,
            inputs: vec![input("y", None, false)],
            setpoints: vec![],
            outputs: vec![output("u", [-1.0, 1.0], 0.0)],
        };
        for &r in &specials() {
            let mut o = [0.0];
            io.observe(&[r], &[], &mut o);
            assert_eq!(o[0].to_bits(), r.to_bits(), "raw {r:e}");
        }
    }

    #[test]
    fn observe_subtracts_the_setpoint_and_wraps() {
        let io = servo();
        let mut o = [0.0; 2];
        io.observe(&[0.25, -3.0], &[1.0], &mut o);
        assert_eq!(o, [0.25 - 1.0, -3.0]);
        // 3 − (−3) = 6 wraps to 6 − 2π; the rate is never wrapped.
        io.observe(&[3.0, 10.0], &[-3.0], &mut o);
        assert_eq!(o, [6.0 - TAU, 10.0]);
        // A setpoint without wrap: the plain difference, however large.
        let mut io = servo();
        io.inputs[0].wrap = false;
        io.observe(&[3.0, 0.0], &[-3.0], &mut o);
        assert_eq!(o[0], 6.0);
    }

    #[test]
    fn wrap_angle_edge_cases() {
        // Inside (−π, π]: the same bits.
        for x in [0.0, -0.0, 1.0, -1.0, PI, -PI + 1e-15, 5e-324, 3.0, -3.1] {
            assert_eq!(wrap_angle(x).to_bits(), x.to_bits(), "{x}");
        }
        // −π is outside; it is π.
        assert_eq!(wrap_angle(-PI), PI);
        // One turn away is the same float (2π, 3π are exact multiples here).
        assert_eq!(wrap_angle(TAU), 0.0);
        assert_eq!(wrap_angle(-TAU), 0.0);
        assert_eq!(wrap_angle(3.0 * PI), PI);
        assert_eq!(wrap_angle(-3.0 * PI), PI);
        // Just past π goes to just past −π, never to −π itself.
        let above = f64::from_bits(PI.to_bits() + 1);
        let w = wrap_angle(above);
        assert!(w > -PI && w < -PI + 1e-15, "{w}");
        // Just below −π goes to just below π.
        let below = f64::from_bits((-PI).to_bits() + 1);
        let w = wrap_angle(below);
        assert!(w <= PI && w > PI - 1e-15, "{w}");
        // A tiny negative value is inside already.
        assert_eq!(wrap_angle(-1e-300), -1e-300);
        // Large values and many turns: inside the range and congruent.
        for x in [7.0, -7.0, 100.0, -100.0, 1e6, -1e6, 12345.678] {
            let w = wrap_angle(x);
            assert!(w > -PI && w <= PI, "{x} -> {w}");
            let k = ((x - w) / TAU).round();
            assert!(
                (x - w - k * TAU).abs() < 1e-9 * x.abs().max(1.0),
                "{x} -> {w}"
            );
        }
        // Huge finite values stay in range.
        for x in [f64::MAX, f64::MIN, 1e300] {
            let w = wrap_angle(x);
            assert!(w > -PI && w <= PI, "{x} -> {w}");
        }
        assert!(wrap_angle(f64::NAN).is_nan());
        assert!(wrap_angle(f64::INFINITY).is_nan());
        assert!(wrap_angle(f64::NEG_INFINITY).is_nan());
    }

    #[test]
    fn asymmetric_ranges_and_trims_map_the_ends_and_zero_exactly() {
        // (range, trim): a = −1 → lo, 0 → trim, 1 → hi, exactly.
        for (range, trim) in [
            ([0.0, 12.0], 3.0),
            ([-2.0, 6.0], 0.0),
            ([-1.0, 1.0], 0.25),
            ([-0.5, 1.0], 0.0),
            ([10.0, 20.0], 10.0),
            ([10.0, 20.0], 20.0),
            ([-3.7, -1.1], -2.9),
        ] {
            let o = output("u", range, trim);
            assert!(!o.is_identity());
            let [lo, hi] = range;
            assert_eq!(o.actuate(-1.0), lo, "{range:?} {trim}");
            assert_eq!(o.actuate(0.0), trim, "{range:?} {trim}");
            assert_eq!(o.actuate(1.0), hi, "{range:?} {trim}");
            // Piecewise linear on each side, monotone.
            assert_eq!(o.actuate(0.5), trim + 0.5 * (hi - trim));
            assert_eq!(o.actuate(-0.5), trim + -0.5 * (trim - lo));
            let mut prev = f64::NEG_INFINITY;
            for i in 0..=200 {
                let a = -1.0 + f64::from(i) * 0.01;
                let u = o.actuate(a);
                assert!(
                    u >= prev && u >= lo && u <= hi,
                    "{range:?} {trim}: a {a} -> {u}"
                );
                prev = u;
            }
        }
        // Where the roundings would leave the range, the end is kept:
        // −0.135 + 1·(2.6 + 0.135) and 0.8 − 1·(0.8 + 0.4) land an ulp out.
        let unclamped = |o: &IoOutput, a: f64| {
            let (t, [lo, hi]) = (o.trim, o.range);
            let a = std::hint::black_box(a);
            if a >= 0.0 {
                t + a * (hi - t)
            } else {
                t + a * (t - lo)
            }
        };
        let o = output("u", [-3.082, 2.6], -0.135);
        assert!(unclamped(&o, 1.0) > 2.6);
        assert_eq!(o.actuate(1.0), 2.6);
        let o = output("u", [-0.4, 0.938], 0.8);
        assert!(unclamped(&o, -1.0) < -0.4);
        assert_eq!(o.actuate(-1.0), -0.4);
        // The gains differ on the two sides: [0, 12] about 3 has 9 up, 3 down.
        let o = output("u", [0.0, 12.0], 3.0);
        assert_eq!(o.actuate(0.5), 7.5);
        assert_eq!(o.actuate(-0.5), 1.5);
        let io = TaskIo {
            integral: None,
            inputs: vec![input("y", None, false)],
            setpoints: vec![],
            outputs: vec![o, output("v", [-1.0, 1.0], 0.0)],
        };
        let mut u = [0.0; 2];
        io.actuate(&[0.5, -0.3], &mut u);
        assert_eq!(u, [7.5, -0.3]);
        assert!(io.validate().is_ok());
    }

    #[test]
    fn validation_names_each_problem() {
        assert_eq!(servo().problems(), Vec::<String>::new());
        assert!(servo().validate().is_ok());
        let mut io = servo();
        io.outputs[0].range = [1.0, 1.0];
        io.inputs[0].setpoint = Some(1);
        io.inputs[1].name = "theta_ref".into();
        io.setpoints[0].start = f64::NAN;
        let p = io.problems();
        let want = [
            "io.inputs[0] (theta_meas): setpoint 1 is out of range (1 setpoints)",
            "io.setpoints[0]: name \"theta_ref\" is used twice (inputs, setpoints and outputs share the controller FMU's names)",
            "io.setpoints[0] (theta_ref): start NaN is not finite",
            "io.outputs[0] (u): range [1, 1] is not finite with lo < hi",
        ];
        assert_eq!(p, want, "{p:#?}");
        assert_eq!(io.validate().unwrap_err(), want.join("; "));

        let mut io = servo();
        io.outputs[0].trim = 1.5;
        assert_eq!(
            io.problems(),
            ["io.outputs[0] (u): trim 1.5 is outside its range [-1, 1]"]
        );
        io.outputs[0].trim = f64::NAN;
        assert!(io.problems()[0].contains("trim NaN is outside"));
        io.outputs[0].trim = 0.0;
        io.outputs[0].range = [2.0, f64::INFINITY];
        assert!(io.problems()[0].contains("range [2, inf] is not finite"));

        let mut io = servo();
        io.inputs[0].name = String::new();
        io.inputs[1].name = " omega".into();
        io.inputs[1].plant = "a\nb".into();
        io.outputs[0].name = "theta_ref".into();
        assert_eq!(
            io.problems(),
            [
                "io.inputs[0]: name \"\" is empty",
                "io.inputs[1]: name \" omega\" has leading or trailing blanks",
                "io.inputs[1]: plant \"a\\nb\" has a control character",
                "io.outputs[0]: name \"theta_ref\" is used twice (inputs, setpoints and outputs share the controller FMU's names)",
            ]
        );

        let io = TaskIo {
            integral: None,
            inputs: vec![],
            setpoints: vec![],
            outputs: vec![],
        };
        assert_eq!(io.problems(), ["io has no inputs", "io has no outputs"]);
    }

    #[test]
    fn json_form_defaults_round_trip_and_unknown_fields() {
        let text = r#"{"inputs": [{"name": "theta_meas", "plant": "theta_meas", "setpoint": 0, "wrap": true},
                                  {"name": "omega_meas", "plant": "omega_meas"}],
                       "setpoints": [{"name": "theta_ref", "start": 1.0}],
                       "outputs": [{"name": "u", "range": [-1.0, 1.0]}]}"#;
        let io: TaskIo = serde_json::from_str(text).unwrap();
        assert_eq!(io, servo());
        let back: TaskIo = serde_json::from_str(&serde_json::to_string(&io).unwrap()).unwrap();
        assert_eq!(back, io);
        // Defaults are not written; a −0.0 trim is, and keeps its sign.
        let s = serde_json::to_string(&io).unwrap();
        assert!(
            !s.contains("trim") && !s.contains("null") && !s.contains("false"),
            "{s}"
        );
        let mut neg = io.clone();
        neg.outputs[0].trim = -0.0;
        let s = serde_json::to_string(&neg).unwrap();
        let back: TaskIo = serde_json::from_str(&s).unwrap();
        assert_eq!(back.outputs[0].trim.to_bits(), (-0.0f64).to_bits(), "{s}");
        for bad in [
            r#"{"inputs": [], "setpoints": [], "outputs": [], "extra": 1}"#,
            r#"{"inputs": [{"name": "y", "plant": "y", "scale": 1}], "setpoints": [], "outputs": []}"#,
            r#"{"inputs": [], "setpoints": [{"name": "r", "start": 0, "range": [0, 1]}], "outputs": []}"#,
            r#"{"inputs": [], "setpoints": [], "outputs": [{"name": "u", "range": [0, 1], "min": 0}]}"#,
        ] {
            let e = serde_json::from_str::<TaskIo>(bad).unwrap_err().to_string();
            assert!(e.contains("unknown field"), "{bad}: {e}");
        }
    }
}
