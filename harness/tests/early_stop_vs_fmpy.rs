//! An FMU that asks to stop (fmi2Discard + fmi2Terminated, the Reference
//! FMUs' Stair behaviour) gives the same trace through `simulate` as
//! through fmpy's `simulate_fmu`, bit for bit: the same rows, the last one
//! at fmi2LastSuccessfulTime. Needs a python with fmpy (`RSDDPG_PYTHON`,
//! set by `cargo xtask test`, else `<root>/.venv/bin/python`).

mod common;

use std::path::PathBuf;
use std::process::Command;

use rsddpg_harness::{simulate, Fmu, SimOptions};

fn python() -> PathBuf {
    std::env::var_os("RSDDPG_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"))
}

#[test]
#[ignore = "needs Python with fmpy: run by cargo xtask test"]
fn early_stop_trace_equals_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let path = common::dahlquist_fmu_with(dir.path(), &common::dahlquist_xml(), &["STOP_AT=0.45"]);
    let opts = SimOptions {
        t_end: 2.0,
        dt: 0.1,
        start_values: vec![("k".into(), 1.5)],
        start_strings: vec![],
        input: None,
        tolerance: None,
    };
    let trace = simulate(&Fmu::open(&path).unwrap(), &opts, None).unwrap();
    assert!(trace.stopped_early.is_some());
    let script = r#"
import sys, json
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=2.0, output_interval=0.1, start_values={"k": 1.5},
                 output=["x", "steps"])
print("ROWS " + json.dumps([[float(row["time"]), float(row["x"]), float(row["steps"])] for row in r]))
"#;
    let out = Command::new(python())
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python().display()));
    assert!(
        out.status.success(),
        "fmpy failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // fmpy prints the FMU's log messages to stdout too.
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json = stdout
        .lines()
        .find_map(|l| l.strip_prefix("ROWS "))
        .unwrap_or_else(|| panic!("no rows in fmpy's output: {stdout}"));
    let rows: Vec<[f64; 3]> = serde_json::from_str(json).unwrap();
    let (t, x, steps) = (
        trace.column("time").unwrap(),
        trace.column("x").unwrap(),
        trace.column("steps").unwrap(),
    );
    assert_eq!(rows.len(), t.len(), "fmpy rows {rows:?}, ours {t:?}");
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(
            [r[0].to_bits(), r[1].to_bits(), r[2].to_bits()],
            [t[i].to_bits(), x[i].to_bits(), steps[i].to_bits()],
            "row {i}: fmpy {r:?}, ours ({}, {}, {})",
            t[i],
            x[i],
            steps[i]
        );
    }
}
