//! `rsddpg simulate` end to end on the packaged FMU: traces, sidecar,
//! input tables with a controller, and one-line errors for bad arguments.

use std::process::{Command, Output};

mod common;
use common::fmu;

fn rsddpg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .arg("simulate")
        .arg("--fmu")
        .arg(fmu())
        .args(args)
        .output()
        .unwrap()
}

fn csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn pd_trace_and_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sub/pd.csv");
    let o = rsddpg(&[
        "--controller",
        "pd",
        "--set",
        "phi0=0.5235987755982988",
        "--set",
        "theta0=-0.3490658503988659",
        "--set",
        "psi0=0.7853981633974483",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (header, rows) = csv(&out);
    assert_eq!(
        header.join(","),
        "time,phi,theta,psi,p,q,r,tau_x,tau_y,tau_z,phi_meas,theta_meas,psi_meas,p_meas,q_meas,\
         r_meas,u_x,u_y,u_z,d_x,d_y,d_z"
    );
    assert_eq!(rows.len(), 1001);
    assert_eq!(rows[0][0], 0.0);
    assert_eq!(rows[1000][0], 10.0);
    assert_eq!(
        rows[0][1], 0.5235987755982987,
        "phi0 read back (wrapped) at t = 0"
    );
    assert_eq!(rows[0][16], -1.0, "PD saturates u_x at the start");
    assert!(rows[1000][1].abs() < 1e-6, "settled");
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("sub/pd.json")).unwrap())
            .unwrap();
    assert!(side["guid"].as_str().unwrap().starts_with('{'));
    assert_eq!(side["units"]["phi"], "rad");
    assert_eq!(side["units"]["tau_x"], "N.m");
    assert_eq!(side["parameters"]["theta0"], -0.3490658503988659);
    assert_eq!(side["parameters"]["Ixx"], 7.5e-3);
    assert_eq!(side["meta"]["controller"], "pd");
}

#[test]
fn controller_with_a_disturbance_table() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.csv");
    std::fs::write(&input, "time,d_x\n0,0\n1.005,0.5\n1.5,0\n").unwrap();
    let out = dir.path().join("t.csv");
    let o = rsddpg(&[
        "--controller",
        "cascade",
        "--input",
        input.to_str().unwrap(),
        "--t-end",
        "3",
        "--dt",
        "0.005",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (header, rows) = csv(&out);
    assert_eq!(rows.len(), 601);
    let dx = header.iter().position(|h| h == "d_x").unwrap();
    let phi = header.iter().position(|h| h == "phi").unwrap();
    assert_eq!(rows[201][dx], 0.5, "t = 1.005: the edge");
    assert_eq!(rows[200][dx], 0.0);
    let peak = rows.iter().map(|r| r[phi].abs()).fold(0.0, f64::max);
    assert!(peak > 1e-3, "the disturbance moves the vehicle");
    assert!(
        rows[600][phi].abs() < peak / 10.0,
        "and the cascade brings it back"
    );
}

fn one_line_error(args: &[&str], needle: &str) {
    let o = rsddpg(args);
    assert!(!o.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_arguments_give_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let out = out.to_str().unwrap();
    one_line_error(
        &["--set", "nope=1", "--out", out],
        "unknown variable 'nope'",
    );
    one_line_error(&["--set", "Ixx", "--out", out], "NAME=VALUE");
    one_line_error(&["--set", "Ixx=abc", "--out", out], "not a finite number");
    one_line_error(&["--set", "Ixx=-1", "--out", out], "Ixx");
    one_line_error(&["--set", "phi=1", "--out", out], "cannot set 'phi'");
    one_line_error(
        &["--set", "disturbance_mode=1.5", "--out", out],
        "disturbance_mode",
    );
    one_line_error(&["--dt", "0", "--out", out], "--dt");
    one_line_error(&["--t-end", "-1", "--out", out], "--t-end");
    one_line_error(
        &["--controller", "/nonexistent/policy.json", "--out", out],
        "policy",
    );
    one_line_error(
        &["--input", "/nonexistent/in.csv", "--out", out],
        "/nonexistent/in.csv",
    );
    let table = dir.path().join("u.csv");
    std::fs::write(&table, "time,u_x\n0,0.5\n").unwrap();
    one_line_error(
        &[
            "--controller",
            "pd",
            "--input",
            table.to_str().unwrap(),
            "--out",
            out,
        ],
        "both the controller and the input table",
    );
    std::fs::write(&table, "time,phi\n0,0.5\n").unwrap();
    one_line_error(
        &["--input", table.to_str().unwrap(), "--out", out],
        "neither an input",
    );
    std::fs::write(&table, "t,u_x\n0,0.5\n").unwrap();
    one_line_error(
        &["--input", table.to_str().unwrap(), "--out", out],
        "'time'",
    );
    std::fs::write(&table, "time,u_x\n0,0.5\n1,x\n").unwrap();
    one_line_error(
        &["--input", table.to_str().unwrap(), "--out", out],
        "not a number",
    );
    std::fs::write(&table, "time,u_x\n1,0.5\n0,x\n").unwrap();
    one_line_error(&["--input", table.to_str().unwrap(), "--out", out], "");
    one_line_error(&["--no-such-flag", "--out", out], "--no-such-flag");
    one_line_error(&["--dt", "abc", "--out", out], "abc");
    let o = Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .args(["simulate", "--fmu", "/nonexistent.fmu", "--out", out])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent.fmu"));
}
