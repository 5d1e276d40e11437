//! Project automation (`cargo xtask …`, alias in `.cargo/config.toml`).
//!
//! - `cargo xtask fmu`: builds the FMU library in release mode and packages
//!   `<workspace>/target/fmu/QuadrotorAttitude.fmu` (modelDescription.xml
//!   generated from the variable table, `binaries/linux64/QuadrotorAttitude.so`,
//!   `resources/`), written atomically; then the controller FMU template
//!   `target/fmu/RsddpgController.fmu` (law pd; `rsddpg export-fmu`
//!   writes copies with another law or a policy); then the second plant
//!   `target/fmu/ServoMotor.fmu` (packaged by `rsddpg-servo-fmu`'s
//!   `package-servo-motor` binary); prints the three paths.
//! - `cargo xtask test [--skip-cargo] [-- PYTEST-ARGS…]`: the one command
//!   that runs the whole suite on a fresh machine: packages the FMU, builds
//!   the `model_trace` reference binary, creates `.venv` and installs
//!   `requirements-test.txt` when missing or changed, runs
//!   `cargo test --workspace --features rsddpg-trainer/bench-backends --
//!   --include-ignored` (the Rust tests that need Python with fmpy are
//!   `#[ignore]`d so that a plain `cargo test` is green without it; here they
//!   run, and so do the trainer's comparison GEMM backends),
//!   `cargo doc --workspace --no-deps` with broken intra-doc links as
//!   errors, `pytest tests/fmpy` and `fmpy validate`.
//!   Also the Ray runner's test: `tools/ray/setup.sh` makes `.venv-ray`
//!   (pinned Ray from PyPI), then `pytest tests/ray`. Before the cargo
//!   tests, `tools/pythonfmu/build.sh` makes `.venv-pythonfmu` (pinned
//!   pythonfmu from PyPI) and builds `target/fmu/MassSpringDamper.fmu`, the
//!   FMU from another exporter that `tests/tests/pythonfmu.rs` loads, and
//!   `.venv-pythonfmu3` (pinned pythonfmu3) with its FMI 3.0 counterpart
//!   `target/fmu/MassSpringDamper3.fmu` for `tests/tests/pythonfmu3.rs`.
//!   Exits non-zero if anything failed.
//!
//! Tests find their inputs through environment variables set here:
//! `RSDDPG_FMU` (the .fmu), `RSDDPG_PYTHON` (the venv's python, with fmpy),
//! `RSDDPG_MODEL_TRACE` (the reference binary), `RSDDPG_ROOT`,
//! `RSDDPG_PYTHONFMU_FMU` / `RSDDPG_PYTHONFMU_PYTHON` (the pythonfmu FMU
//! and the python that built it, whose libpython it needs; `…3…` the
//! pythonfmu3 one's),
//! `RSDDPG_CONTROLLER_FMU` (the controller template), `RSDDPG_SERVO_FMU`
//! (the ServoMotor plant), `RSDDPG_ACT_GRID`
//! (its `Controller::act` reference binary), `RSDDPG_BIN` (the release
//! `rsddpg` binary). `test` also makes sure the system's `libatomic.so.1`
//! (needed by libcosimpy) is present, installing `libatomic1` with apt-get
//! when running as root.
//!
//! The package always goes to `<workspace>/target/fmu/` (found from this
//! crate's manifest dir) whatever `CARGO_TARGET_DIR` says; the built
//! library is found through cargo's JSON messages, so any target dir works.

use std::env;
use std::fs;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

use anyhow::{bail, Context, Result};
use quadrotor_attitude::model_description::{
    model_description_xml, model_description_xml3, MODEL_IDENTIFIER,
};

const USAGE: &str = "usage: cargo xtask fmu | cargo xtask test [--skip-cargo] [-- PYTEST-ARGS...]";

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("xtask: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<ExitCode> {
    let args: Vec<String> = env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("fmu") => {
            let _lock = package_lock()?;
            let built = build(false)?;
            let fmu = package(&built.library, 2)?;
            let fmu3 = package(&built.library, 3)?;
            let controller = build_controller(false)?;
            let servo = build_servo()?;
            println!("{}", fmu.display());
            println!("{}", fmu3.display());
            println!("{}", controller.fmu.display());
            println!("{}", servo.display());
            Ok(ExitCode::SUCCESS)
        }
        Some("test") => test(&args[1..]),
        Some("-h" | "--help") => {
            println!("{USAGE}");
            Ok(ExitCode::SUCCESS)
        }
        _ => {
            eprintln!("{USAGE}");
            Ok(ExitCode::from(2))
        }
    }
}

/// The workspace root (parent of this crate's manifest dir).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives inside the workspace")
        .to_path_buf()
}

/// Where the package goes, independent of `CARGO_TARGET_DIR`.
fn fmu_path() -> PathBuf {
    root()
        .join("target")
        .join("fmu")
        .join(format!("{MODEL_IDENTIFIER}.fmu"))
}

/// Where an FMU's FMI 3.0 package goes: `target/fmu/fmi3/<same name>`
/// beside the 2.0 one (the same binary, which exports both ABIs).
fn fmi3_path(fmu: &Path) -> PathBuf {
    fmu.with_file_name("fmi3")
        .join(fmu.file_name().expect("a file"))
}

fn cargo() -> Command {
    let mut c = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root());
    c
}

struct Built {
    library: PathBuf,
    model_trace: Option<PathBuf>,
}

/// One artifact from cargo's JSON messages.
struct Artifact {
    name: String,
    kinds: Vec<String>,
    filenames: Vec<PathBuf>,
    executable: Option<PathBuf>,
}

/// `cargo build --release ARGS…`, returning the artifacts cargo reports.
fn cargo_build(args: &[&str]) -> Result<Vec<Artifact>> {
    let mut cmd = cargo();
    cmd.args(["build", "--release"]).args(args);
    cmd.arg("--message-format=json-render-diagnostics");
    cmd.stdout(Stdio::piped()).stderr(Stdio::inherit());
    eprintln!("xtask: cargo build --release {}", args.join(" "));
    let mut child = cmd.spawn().context("running cargo build")?;
    let stdout = child.stdout.take().expect("piped");
    let mut out = Vec::new();
    for line in BufReader::new(stdout).lines() {
        let line = line?;
        let Ok(msg) = serde_json::from_str::<serde_json::Value>(&line) else {
            continue;
        };
        if msg["reason"] != "compiler-artifact" {
            continue;
        }
        let strs = |v: &serde_json::Value| -> Vec<String> {
            v.as_array()
                .into_iter()
                .flatten()
                .filter_map(|k| k.as_str().map(String::from))
                .collect()
        };
        out.push(Artifact {
            name: msg["target"]["name"]
                .as_str()
                .unwrap_or_default()
                .to_string(),
            kinds: strs(&msg["target"]["kind"]),
            filenames: strs(&msg["filenames"])
                .into_iter()
                .map(PathBuf::from)
                .collect(),
            executable: msg["executable"].as_str().map(PathBuf::from),
        });
    }
    let status = child.wait()?;
    if !status.success() {
        bail!("cargo build failed ({status})");
    }
    Ok(out)
}

/// The `.so` of the cdylib `name` among `artifacts`.
fn cdylib(artifacts: &[Artifact], name: &str) -> Option<PathBuf> {
    artifacts
        .iter()
        .filter(|a| a.name == name && a.kinds.iter().any(|k| k == "cdylib"))
        .flat_map(|a| a.filenames.iter())
        .find(|f| f.extension().is_some_and(|e| e == "so"))
        .cloned()
}

/// The executable of the bin or example `name` among `artifacts`.
fn executable(artifacts: &[Artifact], name: &str) -> Option<PathBuf> {
    artifacts
        .iter()
        .find(|a| a.name == name && a.executable.is_some())
        .and_then(|a| a.executable.clone())
}

/// `cargo build --release -p rsddpg-fmu` (plus the `model_trace` example).
fn build(with_example: bool) -> Result<Built> {
    let mut args = vec!["-p", "rsddpg-fmu", "--lib"];
    if with_example {
        args.extend(["--example", "model_trace"]);
    }
    let artifacts = cargo_build(&args)?;
    let library = cdylib(&artifacts, "quadrotor_attitude")
        .context("cargo did not report the cdylib libquadrotor_attitude.so")?;
    let model_trace = executable(&artifacts, "model_trace");
    if with_example && model_trace.is_none() {
        bail!("cargo did not report the model_trace example executable");
    }
    Ok(Built {
        library,
        model_trace,
    })
}

/// The controller FMU's build products.
struct BuiltController {
    /// The packaged template, `target/fmu/RsddpgController.fmu` (law pd).
    fmu: PathBuf,
    /// The `act_grid` reference example (Controller::act on a grid).
    act_grid: Option<PathBuf>,
}

/// Builds `rsddpg-controller-fmu` (the cdylib and the packaging binary,
/// optionally the `act_grid` example) and packages the template
/// `target/fmu/RsddpgController.fmu`. The packaging runs in that crate's
/// own binary: xtask links the plant crate, whose `fmi2*` symbols would
/// collide with the controller crate's.
fn build_controller(with_example: bool) -> Result<BuiltController> {
    let mut args = vec!["-p", "rsddpg-controller-fmu", "--lib", "--bins"];
    if with_example {
        args.extend(["--example", "act_grid"]);
    }
    let artifacts = cargo_build(&args)?;
    let library = cdylib(&artifacts, "rsddpg_controller_fmu")
        .context("cargo did not report the cdylib librsddpg_controller_fmu.so")?;
    let packager = executable(&artifacts, "package-controller")
        .context("cargo did not report the package-controller binary")?;
    let act_grid = executable(&artifacts, "act_grid");
    if with_example && act_grid.is_none() {
        bail!("cargo did not report the act_grid example executable");
    }
    let fmu = fmu_path().with_file_name(format!("{CONTROLLER_IDENTIFIER}.fmu"));
    let st = Command::new(&packager)
        .arg("--so")
        .arg(&library)
        .arg("--out")
        .arg(&fmu)
        .stdout(Stdio::null())
        .status()
        .with_context(|| format!("running {}", packager.display()))?;
    if !st.success() {
        bail!("packaging {} failed ({st})", fmu.display());
    }
    eprintln!("xtask: wrote {}", fmu.display());
    Ok(BuiltController { fmu, act_grid })
}

/// Builds `rsddpg-servo-fmu` (the cdylib and its packaging binary) and
/// packages `target/fmu/ServoMotor.fmu`, in that crate's own binary like
/// the controller (its `fmi2*` symbols would collide with the plant's).
fn build_servo() -> Result<PathBuf> {
    let artifacts = cargo_build(&["-p", "rsddpg-servo-fmu", "--lib", "--bins"])?;
    let library = cdylib(&artifacts, "servo_motor")
        .context("cargo did not report the cdylib libservo_motor.so")?;
    let packager = executable(&artifacts, "package-servo-motor")
        .context("cargo did not report the package-servo-motor binary")?;
    let fmu = fmu_path().with_file_name(format!("{SERVO_IDENTIFIER}.fmu"));
    for (version, out) in [("2", fmu.clone()), ("3", fmi3_path(&fmu))] {
        let st = Command::new(&packager)
            .arg("--so")
            .arg(&library)
            .arg("--out")
            .arg(&out)
            .args(["--fmi", version])
            .stdout(Stdio::null())
            .status()
            .with_context(|| format!("running {}", packager.display()))?;
        if !st.success() {
            bail!("packaging {} failed ({st})", out.display());
        }
        eprintln!("xtask: wrote {}", out.display());
    }
    Ok(fmu)
}

/// The servo FMU's modelIdentifier (`servo_motor::model_description`;
/// restated because xtask cannot link that crate, see [`build_servo`]).
const SERVO_IDENTIFIER: &str = "ServoMotor";

/// The controller FMU's modelIdentifier (`rsddpg_controller_fmu::model_description`;
/// restated because xtask cannot link that crate, see [`build_controller`]).
const CONTROLLER_IDENTIFIER: &str = "RsddpgController";

/// libcosimpy's `libcosimc.so` needs the system's `libatomic.so.1`: when it
/// is missing, install it (`apt-get install -y libatomic1`) if we are root
/// on a Debian-like system, else say what to install.
fn ensure_libatomic() -> Result<()> {
    let has = |dir: &str| Path::new(dir).join("libatomic.so.1").exists();
    let found = [
        "/lib/x86_64-linux-gnu",
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib64",
        "/lib64",
        "/usr/lib",
    ]
    .iter()
    .any(|d| has(d))
        || Command::new("ldconfig")
            .arg("-p")
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("libatomic.so.1"));
    if found {
        return Ok(());
    }
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    if root && Path::new("/usr/bin/apt-get").exists() {
        eprintln!(
            "xtask: libatomic.so.1 is missing (libcosimpy needs it): apt-get install -y libatomic1"
        );
        let st = Command::new("apt-get")
            .args(["install", "-y", "-q", "libatomic1"])
            .status()
            .context("running apt-get")?;
        if st.success() {
            return Ok(());
        }
    }
    bail!("libatomic.so.1 is missing: libcosimpy (the libcosim closed-loop tests) needs it; install the libatomic1 package")
}

const RESOURCES_README: &str = "\
QuadrotorAttitude FMU (FMI 2.0 or 3.0 Co-Simulation, as modelDescription.xml
says: the binary exports both), built from Rust by the rsddpg project
(`cargo xtask fmu`). The plant: rigid-body attitude dynamics
(quaternion RK4), torque-limited actuator, built-in random / periodic
disturbances. Variables, units and defaults: modelDescription.xml and the
project's SPEC section 1. License: MIT OR Apache-2.0.
The FMU needs no resource files; this folder only carries this note.
";

/// An exclusive lock on `target/fmu/.xtask-package.lock`, held while the
/// FMUs are built and packaged: two `cargo xtask fmu` at once (two
/// commands that each found an FMU missing) take turns instead of racing
/// on the build and the archives. (Not the fixtures' lock, which is held
/// around a whole `cargo xtask fmu`.)
fn package_lock() -> Result<fs::File> {
    let path = fmu_path().with_file_name(".xtask-package.lock");
    fs::create_dir_all(path.parent().expect("has parent"))?;
    let f = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    f.lock()
        .with_context(|| format!("locking {}", path.display()))?;
    Ok(f)
}

/// Zips the FMI `version` (2 or 3) package next to its final place
/// (`target/fmu/QuadrotorAttitude.fmu`, or [`fmi3_path`]) and renames it
/// into place.
fn package(library: &Path, version: u8) -> Result<PathBuf> {
    use rsddpg_fmi2::package::{archive, binary_entry, write_atomically};
    let (out, xml) = match version {
        2 => (fmu_path(), model_description_xml()),
        _ => (fmi3_path(&fmu_path()), model_description_xml3()),
    };
    let binary = binary_entry(MODEL_IDENTIFIER, version).map_err(anyhow::Error::msg)?;
    let so = fs::read(library).with_context(|| format!("reading {}", library.display()))?;
    let bytes = archive(
        &xml,
        &binary,
        &so,
        &[("README.txt", RESOURCES_README.as_bytes())],
    )
    .map_err(anyhow::Error::msg)?;
    write_atomically(&out, &bytes).map_err(anyhow::Error::msg)?;
    eprintln!(
        "xtask: wrote {} ({} bytes of library)",
        out.display(),
        so.len()
    );
    Ok(out)
}

/// Creates `.venv` if missing and installs the pinned requirements when the
/// venv was made or `requirements-test.txt` changed since the last install.
fn ensure_venv() -> Result<PathBuf> {
    let root = root();
    let venv = root.join(".venv");
    let python = venv.join("bin").join("python");
    if !python.exists() {
        let bootstrap = env::var_os("RSDDPG_BOOTSTRAP_PYTHON").unwrap_or_else(|| "python3".into());
        eprintln!("xtask: creating {}", venv.display());
        let st = Command::new(&bootstrap)
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .with_context(|| format!("running {} -m venv", bootstrap.to_string_lossy()))?;
        if !st.success() {
            bail!("python3 -m venv failed ({st}); is the python3-venv package installed?");
        }
    }
    let req_file = root.join("requirements-test.txt");
    let req =
        fs::read_to_string(&req_file).with_context(|| format!("reading {}", req_file.display()))?;
    let stamp = venv.join(".rsddpg-requirements-test.txt");
    if fs::read_to_string(&stamp).ok().as_deref() != Some(req.as_str()) {
        eprintln!("xtask: pip install -r requirements-test.txt");
        let st = Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--disable-pip-version-check",
                "-q",
                "-r",
            ])
            .arg(&req_file)
            .status()
            .context("running pip")?;
        if !st.success() {
            bail!("pip install -r requirements-test.txt failed ({st})");
        }
        fs::write(&stamp, &req)?;
    }
    Ok(python)
}

/// `tools/pythonfmu/build.sh`: makes `.venv-pythonfmu` (pinned pythonfmu
/// from PyPI) when missing and writes `target/fmu/MassSpringDamper.fmu`;
/// returns (the venv's python, the .fmu).
fn build_pythonfmu(root: &Path, model: &str) -> Result<(PathBuf, PathBuf)> {
    eprintln!("xtask: tools/pythonfmu/build.sh {model}");
    let start = std::time::Instant::now();
    let out = Command::new("bash")
        .arg(root.join("tools").join("pythonfmu").join("build.sh"))
        .arg(model)
        .stderr(Stdio::inherit())
        .output()
        .context("running tools/pythonfmu/build.sh")?;
    if !out.status.success() {
        bail!("tools/pythonfmu/build.sh failed ({})", out.status);
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut lines = stdout.lines().map(|l| PathBuf::from(l.trim()));
    let (Some(python), Some(fmu)) = (lines.next(), lines.next()) else {
        bail!("tools/pythonfmu/build.sh printed {stdout:?}, not the python and the .fmu");
    };
    eprintln!(
        "xtask: wrote {} ({:.1} s)",
        fmu.display(),
        start.elapsed().as_secs_f64()
    );
    Ok((python, fmu))
}

fn test(args: &[String]) -> Result<ExitCode> {
    let mut skip_cargo = false;
    let mut pytest_args: Vec<String> = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--skip-cargo" => skip_cargo = true,
            "--" => pytest_args.extend(it.by_ref().cloned()),
            other => bail!("unknown argument {other:?}\n{USAGE}"),
        }
    }
    let root = root();
    let lock = package_lock()?;
    let built = build(true)?;
    let fmu = package(&built.library, 2)?;
    package(&built.library, 3)?;
    let trace = built.model_trace.expect("built with example");
    let controller = build_controller(true)?;
    let act_grid = controller.act_grid.clone().expect("built with example");
    let servo = build_servo()?;
    drop(lock);
    let cli = executable(
        &cargo_build(&["-p", "rsddpg", "--bin", "rsddpg"])?,
        "rsddpg",
    )
    .context("cargo did not report the rsddpg executable")?;
    ensure_libatomic()?;
    let python = ensure_venv()?;
    let mut failed = Vec::new();
    // An FMU exported by another tool (tools/pythonfmu/): pythonfmu in its
    // own venv builds target/fmu/MassSpringDamper.fmu for
    // tests/tests/pythonfmu.rs (which fails, never skips, without it).
    // And its FMI 3.0 counterpart by pythonfmu3 (tools/pythonfmu3/) for
    // tests/tests/pythonfmu3.rs.
    let mut envs = Vec::new();
    for (model, py_var, fmu_var, what) in [
        (
            "MassSpringDamper",
            "RSDDPG_PYTHONFMU_PYTHON",
            "RSDDPG_PYTHONFMU_FMU",
            "tools/pythonfmu/build.sh (the pythonfmu FMU)",
        ),
        (
            "MassSpringDamper3",
            "RSDDPG_PYTHONFMU3_PYTHON",
            "RSDDPG_PYTHONFMU3_FMU",
            "tools/pythonfmu/build.sh MassSpringDamper3 (the pythonfmu3 FMU)",
        ),
    ] {
        match build_pythonfmu(&root, model) {
            Ok((py, fmu)) => {
                envs.push((py_var, py));
                envs.push((fmu_var, fmu));
            }
            Err(e) => {
                eprintln!("xtask: error: {e:#}");
                failed.push(what);
            }
        }
    }
    envs.extend([
        ("RSDDPG_ROOT", root.clone()),
        ("RSDDPG_FMU", fmu.clone()),
        ("RSDDPG_PYTHON", python.clone()),
        ("RSDDPG_MODEL_TRACE", trace),
        ("RSDDPG_CONTROLLER_FMU", controller.fmu.clone()),
        ("RSDDPG_SERVO_FMU", servo.clone()),
        ("RSDDPG_ACT_GRID", act_grid),
        ("RSDDPG_BIN", cli),
    ]);

    if !skip_cargo {
        eprintln!(
            "xtask: cargo test --workspace --features rsddpg-trainer/bench-backends -- --include-ignored"
        );
        let mut c = cargo();
        c.args([
            "test",
            "--workspace",
            "--features",
            "rsddpg-trainer/bench-backends",
            "--",
            "--include-ignored",
        ])
        .envs(envs.iter().map(|(k, v)| (k, v)));
        if !c.status().context("running cargo test")?.success() {
            failed.push("cargo test --workspace");
        }
    }

    // The API docs build with no broken intra-doc link (issue #24).
    if !skip_cargo {
        eprintln!("xtask: cargo doc --workspace --no-deps (broken links are errors)");
        let st = cargo()
            .args(["doc", "--workspace", "--no-deps", "--quiet"])
            .env(
                "RUSTDOCFLAGS",
                "-D rustdoc::broken_intra_doc_links -D rustdoc::private_intra_doc_links",
            )
            .status()
            .context("running cargo doc")?;
        if !st.success() {
            failed.push("cargo doc --workspace --no-deps");
        }
    }

    eprintln!("xtask: pytest tests/fmpy");
    let st = Command::new(&python)
        .args(["-m", "pytest", "tests/fmpy", "-q", "-p", "no:cacheprovider"])
        .args(&pytest_args)
        .current_dir(&root)
        .envs(envs.iter().map(|(k, v)| (k, v)))
        .status()
        .context("running pytest")?;
    if !st.success() {
        failed.push("pytest tests/fmpy");
    }

    let fmpy = python.with_file_name("fmpy");
    let (fmu3, servo3) = (fmi3_path(&fmu), fmi3_path(&servo));
    for path in [&fmu, &controller.fmu, &servo, &fmu3, &servo3] {
        eprintln!("xtask: fmpy validate {}", path.display());
        let st = Command::new(&fmpy)
            .arg("validate")
            .arg(path)
            .status()
            .context("running fmpy validate")?;
        if st.success() {
            println!("fmpy validate {}: no problems", path.display());
        } else {
            failed.push("fmpy validate");
        }
    }

    // The Ray runner (tools/ray/): its own venv with the pinned Ray, and
    // its test on a local Ray instance bound to 127.0.0.1. A machine where
    // Ray does not install fails here; it is never skipped.
    eprintln!("xtask: tools/ray/setup.sh (.venv-ray)");
    let ray_python = Command::new("bash")
        .arg(root.join("tools").join("ray").join("setup.sh"))
        .stderr(Stdio::inherit())
        .output()
        .context("running tools/ray/setup.sh")?;
    if ray_python.status.success() {
        let ray_python = PathBuf::from(String::from_utf8_lossy(&ray_python.stdout).trim());
        let timing = root.join("target").join("ray-study-timing.json");
        eprintln!("xtask: pytest tests/ray");
        let st = Command::new(&ray_python)
            .args(["-m", "pytest", "tests/ray", "-q", "-p", "no:cacheprovider"])
            .current_dir(&root)
            .envs(envs.iter().map(|(k, v)| (k, v)))
            .env("RSDDPG_RAY_TIMING", &timing)
            .status()
            .context("running pytest tests/ray")?;
        if st.success() {
            if let Ok(t) = fs::read_to_string(&timing) {
                eprintln!("xtask: tiny study, local vs Ray: {}", t.trim());
            }
        } else {
            failed.push("pytest tests/ray");
        }
    } else {
        eprintln!("xtask: Ray could not be installed into .venv-ray: the Ray runner is untested");
        failed.push("tools/ray/setup.sh (Ray venv)");
    }

    if failed.is_empty() {
        eprintln!("xtask: all checks passed");
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("xtask: FAILED: {}", failed.join(", "));
        Ok(ExitCode::FAILURE)
    }
}
