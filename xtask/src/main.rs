//! Project automation (`cargo xtask …`, alias in `.cargo/config.toml`).
//!
//! - `cargo xtask fmu`: builds the FMU library in release mode and packages
//!   `<workspace>/target/fmu/QuadrotorAttitude.fmu` (modelDescription.xml
//!   generated from the variable table, `binaries/linux64/QuadrotorAttitude.so`,
//!   `resources/`), written atomically; prints its path.
//! - `cargo xtask test [--skip-cargo] [-- PYTEST-ARGS…]`: the one command
//!   that runs the whole suite on a fresh machine: packages the FMU, builds
//!   the `model_trace` reference binary, creates `.venv` and installs
//!   `requirements-test.txt` when missing or changed, runs
//!   `cargo test --workspace`, `pytest tests/fmpy` and `fmpy validate`.
//!   Exits non-zero if anything failed.
//!
//! Tests find their inputs through environment variables set here:
//! `RSDDPG_FMU` (the .fmu), `RSDDPG_PYTHON` (the venv's python, with fmpy),
//! `RSDDPG_MODEL_TRACE` (the reference binary), `RSDDPG_ROOT`.
//!
//! The package always goes to `<workspace>/target/fmu/` (found from this
//! crate's manifest dir) whatever `CARGO_TARGET_DIR` says; the built
//! library is found through cargo's JSON messages, so any target dir works.

use std::env;
use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

use anyhow::{bail, Context, Result};
use quadrotor_attitude::model_description::{model_description_xml, MODEL_IDENTIFIER};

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
            let built = build(false)?;
            let fmu = package(&built.library)?;
            println!("{}", fmu.display());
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

fn cargo() -> Command {
    let mut c = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root());
    c
}

struct Built {
    library: PathBuf,
    model_trace: Option<PathBuf>,
}

/// `cargo build --release -p rsddpg-fmu` (plus the `model_trace` example),
/// reading artifact paths from cargo's JSON messages.
fn build(with_example: bool) -> Result<Built> {
    let mut cmd = cargo();
    cmd.args(["build", "--release", "-p", "rsddpg-fmu", "--lib"]);
    if with_example {
        cmd.args(["--example", "model_trace"]);
    }
    cmd.arg("--message-format=json-render-diagnostics");
    cmd.stdout(Stdio::piped()).stderr(Stdio::inherit());
    eprintln!(
        "xtask: cargo build --release -p rsddpg-fmu{}",
        if with_example {
            " --example model_trace"
        } else {
            ""
        }
    );
    let mut child = cmd.spawn().context("running cargo build")?;
    let stdout = child.stdout.take().expect("piped");
    let mut library = None;
    let mut model_trace = None;
    for line in BufReader::new(stdout).lines() {
        let line = line?;
        let Ok(msg) = serde_json::from_str::<serde_json::Value>(&line) else {
            continue;
        };
        if msg["reason"] != "compiler-artifact" {
            continue;
        }
        let target = &msg["target"];
        let kinds: Vec<&str> = target["kind"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|k| k.as_str())
            .collect();
        if target["name"] == "quadrotor_attitude" && kinds.contains(&"cdylib") {
            for f in msg["filenames"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|f| f.as_str())
            {
                if f.ends_with(".so") {
                    library = Some(PathBuf::from(f));
                }
            }
        }
        if target["name"] == "model_trace" && kinds.contains(&"example") {
            model_trace = msg["executable"].as_str().map(PathBuf::from);
        }
    }
    let status = child.wait()?;
    if !status.success() {
        bail!("cargo build failed ({status})");
    }
    let library = library.context("cargo did not report the cdylib libquadrotor_attitude.so")?;
    if with_example && model_trace.is_none() {
        bail!("cargo did not report the model_trace example executable");
    }
    Ok(Built {
        library,
        model_trace,
    })
}

const RESOURCES_README: &str = "\
QuadrotorAttitude FMU (FMI 2.0 Co-Simulation), built from Rust by the rsddpg
project (`cargo xtask fmu`). The plant: rigid-body attitude dynamics
(quaternion RK4), torque-limited actuator, built-in random / periodic
disturbances. Variables, units and defaults: modelDescription.xml and the
project's SPEC section 1. License: MIT OR Apache-2.0.
The FMU needs no resource files; this folder only carries this note.
";

/// Zips the package next to its final place and renames it into place.
fn package(library: &Path) -> Result<PathBuf> {
    let out = fmu_path();
    let dir = out.parent().expect("has parent");
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let so = fs::read(library).with_context(|| format!("reading {}", library.display()))?;
    let tmp = dir.join(format!(
        ".{MODEL_IDENTIFIER}.fmu.tmp-{}",
        std::process::id()
    ));
    let write = || -> Result<()> {
        let file = fs::File::create(&tmp)?;
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(0o644);
        zip.start_file("modelDescription.xml", opts)?;
        zip.write_all(model_description_xml().as_bytes())?;
        zip.start_file(
            format!("binaries/linux64/{MODEL_IDENTIFIER}.so"),
            opts.unix_permissions(0o755),
        )?;
        zip.write_all(&so)?;
        zip.start_file("resources/README.txt", opts)?;
        zip.write_all(RESOURCES_README.as_bytes())?;
        zip.finish()?.sync_all()?;
        Ok(())
    };
    if let Err(e) = write() {
        let _ = fs::remove_file(&tmp);
        return Err(e.context(format!("writing {}", tmp.display())));
    }
    fs::rename(&tmp, &out)
        .with_context(|| format!("renaming {} to {}", tmp.display(), out.display()))?;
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
    let built = build(true)?;
    let fmu = package(&built.library)?;
    let trace = built.model_trace.expect("built with example");
    let python = ensure_venv()?;
    let envs = [
        ("RSDDPG_ROOT", root.clone()),
        ("RSDDPG_FMU", fmu.clone()),
        ("RSDDPG_PYTHON", python.clone()),
        ("RSDDPG_MODEL_TRACE", trace),
    ];

    let mut failed = Vec::new();
    if !skip_cargo {
        eprintln!("xtask: cargo test --workspace");
        let mut c = cargo();
        c.args(["test", "--workspace"])
            .envs(envs.iter().map(|(k, v)| (k, v)));
        if !c.status().context("running cargo test")?.success() {
            failed.push("cargo test --workspace");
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

    eprintln!("xtask: fmpy validate {}", fmu.display());
    let fmpy = python.with_file_name("fmpy");
    let st = Command::new(&fmpy)
        .arg("validate")
        .arg(&fmu)
        .status()
        .context("running fmpy validate")?;
    if st.success() {
        println!("fmpy validate: no problems");
    } else {
        failed.push("fmpy validate");
    }

    if failed.is_empty() {
        eprintln!("xtask: all checks passed");
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("xtask: FAILED: {}", failed.join(", "));
        Ok(ExitCode::FAILURE)
    }
}
