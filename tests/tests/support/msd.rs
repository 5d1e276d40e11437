//! The mass-spring-damper of tools/pythonfmu/MassSpringDamper.py (FMI 2.0,
//! pythonfmu) and tools/pythonfmu3/MassSpringDamper3.py (FMI 3.0,
//! pythonfmu3) in Rust, operation for operation: the reference both FMUs
//! must equal bit for bit, and the run that checks it.

use std::path::{Path, PathBuf};
use std::process::Command;

use rsddpg_harness::{Fmu, Instance};

/// That interpreter's shared libpython (`LIBDIR/INSTSONAME`).
pub fn libpython_of(py: &Path) -> PathBuf {
    let out = Command::new(py)
        .args([
            "-c",
            "import os, sysconfig as s; assert s.get_config_var('Py_ENABLE_SHARED'), \
             'this Python has no shared libpython'; \
             print(os.path.join(s.get_config_var('LIBDIR'), s.get_config_var('INSTSONAME')))",
        ])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    assert!(
        out.status.success(),
        "{}: {}",
        py.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let path = PathBuf::from(String::from_utf8(out.stdout).unwrap().trim());
    assert!(path.is_file(), "{} is not a file", path.display());
    path
}

/// The model's parameters (tools/pythonfmu/MassSpringDamper.py).
#[derive(Clone, Copy)]
pub struct Params {
    pub m: f64,
    pub k: f64,
    pub c: f64,
    pub f_c: f64,
    pub v_eps: f64,
    pub f_max: f64,
    pub x0: f64,
    pub v0: f64,
    pub n_substeps: i32,
}

/// Not the defaults: every parameter set, friction and clip both active.
pub const P: Params = Params {
    m: 0.8,
    k: 3.0,
    c: 0.1,
    f_c: 0.7,
    v_eps: 0.02,
    f_max: 4.0,
    x0: 0.3,
    v0: -0.5,
    n_substeps: 7,
};

pub fn real_params(p: &Params) -> [(&'static str, f64); 8] {
    [
        ("m", p.m),
        ("k", p.k),
        ("c", p.c),
        ("F_c", p.f_c),
        ("v_eps", p.v_eps),
        ("F_max", p.f_max),
        ("x0", p.x0),
        ("v0", p.v0),
    ]
}

/// Python's `max(a, b)` / `min(a, b)`: the first argument unless the second
/// is strictly greater / smaller.
fn py_max(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}
fn py_min(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// The model in Rust, operation for operation as in MassSpringDamper.py.
#[derive(Clone)]
pub struct Reference {
    pub p: Params,
    pub x: f64,
    pub v: f64,
}

impl Reference {
    pub fn new(p: Params) -> Self {
        Self {
            p,
            x: p.x0,
            v: p.v0,
        }
    }
    fn clip(&self, f: f64) -> f64 {
        py_min(py_max(f, -self.p.f_max), self.p.f_max)
    }
    fn acc(&self, x: f64, v: f64, f: f64) -> f64 {
        let p = &self.p;
        (f - p.k * x - p.c * v - p.f_c * (v / p.v_eps).tanh()) / p.m
    }
    /// One communication step of `h` with the command `u`; returns F_applied.
    pub fn step(&mut self, u: f64, h: f64) -> f64 {
        let f = self.clip(u);
        let hs = h / f64::from(self.p.n_substeps);
        let (mut x, mut v) = (self.x, self.v);
        for _ in 0..self.p.n_substeps {
            let k1x = v;
            let k1v = self.acc(x, v, f);
            let k2x = v + 0.5 * hs * k1v;
            let k2v = self.acc(x + 0.5 * hs * k1x, v + 0.5 * hs * k1v, f);
            let k3x = v + 0.5 * hs * k2v;
            let k3v = self.acc(x + 0.5 * hs * k2x, v + 0.5 * hs * k2v, f);
            let k4x = v + hs * k3v;
            let k4v = self.acc(x + hs * k3x, v + hs * k3v, f);
            x += hs / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += hs / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        self.x = x;
        self.v = v;
        f
    }
}

/// The force command at step k: a sine beyond the clip plus a square wave,
/// so the mass reverses (friction) and saturates.
pub fn command(k: usize) -> f64 {
    let t = k as f64 * 0.01;
    6.0 * (1.3 * t).sin()
        + if (k / 150).is_multiple_of(2) {
            1.5
        } else {
            -2.5
        }
}

pub const DT: f64 = 0.01;
pub const STEPS: usize = 1000;

/// 3: instantiate, set every parameter, step 1000 times with the command
/// sequence: x, v, F_applied equal the Rust reference bit for bit.
pub fn steps_like_the_reference(fmu: &Fmu, label: &str) {
    let mut inst = Instance::new(fmu, "msd").unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    for (n, v) in real_params(&P) {
        inst.set_real_by_name(n, v).unwrap();
    }
    inst.set_integer_by_name("n_substeps", P.n_substeps)
        .unwrap();
    inst.set_real_by_name("F", command(0)).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let vr: Vec<u32> = ["x", "v", "F_applied"]
        .iter()
        .map(|n| inst.value_reference(n).unwrap())
        .collect();
    let f_vr = [inst.value_reference("F").unwrap()];
    let mut y = [0.0; 3];
    inst.get_real(&vr, &mut y).unwrap();
    // the initial state from x0, v0; F_applied = clip(command(0) = 1.5)
    assert_eq!(y, [P.x0, P.v0, 1.5]);
    let mut r = Reference::new(P);
    let mut max_diff = 0.0f64;
    let mut reversals = 0;
    let mut saturated = 0;
    for k in 0..STEPS {
        let u = command(k);
        inst.set_real(&f_vr, &[u]).unwrap();
        let t = k as f64 * DT;
        let h = (k + 1) as f64 * DT - t;
        inst.do_step(t, h, true).unwrap();
        inst.get_real(&vr, &mut y).unwrap();
        let v_before = r.v;
        let fa = r.step(u, h);
        if v_before.signum() != r.v.signum() {
            reversals += 1;
        }
        if fa.abs() == P.f_max {
            saturated += 1;
        }
        assert_eq!(
            [y[0].to_bits(), y[1].to_bits(), y[2].to_bits()],
            [r.x.to_bits(), r.v.to_bits(), fa.to_bits()],
            "step {k}: FMU {y:?}, reference {:?}",
            [r.x, r.v, fa]
        );
        max_diff = max_diff.max((y[0] - r.x).abs());
    }
    assert!(reversals >= 4, "the mass reversed {reversals} times");
    assert!(saturated >= 100, "{saturated} saturated steps");
    assert!(r.x.abs() > 0.1 && r.x.abs() < 10.0, "x = {}", r.x);
    inst.terminate().unwrap();
    eprintln!(
        "{label}: {STEPS} steps equal to the Rust reference bit for bit \
         ({reversals} reversals, {saturated} saturated steps)"
    );
}
