//! The CLI contract for tools that script it: `--json` prints JSON and
//! nothing else on stdout, even when the command first has to build the
//! missing FMU (whose build prints the paths it wrote).

use std::os::unix::fs::PermissionsExt;
use std::process::Command;

mod common;

/// A fresh "workspace" without the packaged FMU: the first `evaluate
/// --json` builds it through `$CARGO xtask fmu` (here a stand-in that
/// copies the real FMU and prints the two paths on stdout, as xtask does),
/// and stdout still parses as one JSON document.
#[test]
fn evaluate_json_stdout_is_json_when_the_fmu_is_built_first() {
    let ws = tempfile::tempdir().unwrap();
    std::fs::write(ws.path().join("Cargo.toml"), "").unwrap();
    std::fs::create_dir(ws.path().join("xtask")).unwrap();
    let cargo = ws.path().join("fake-cargo.sh");
    std::fs::write(
        &cargo,
        format!(
            "#!/bin/sh\n[ \"$1 $2\" = \"xtask fmu\" ] || exit 3\nmkdir -p target/fmu\ncp '{}' target/fmu/QuadrotorAttitude.fmu\necho \"$PWD/target/fmu/QuadrotorAttitude.fmu\"\necho \"$PWD/target/fmu/RsddpgController.fmu\"\n",
            common::fmu().display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&cargo, std::fs::Permissions::from_mode(0o755)).unwrap();

    let o = Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .args([
            "evaluate",
            "--controller",
            "pd",
            "--scenario",
            "nominal",
            "--json",
        ])
        .current_dir(ws.path())
        .env("CARGO", &cargo)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "failed: {stderr}");
    assert!(
        ws.path().join("target/fmu/QuadrotorAttitude.fmu").is_file(),
        "the FMU was built: {stderr}"
    );
    let v: serde_json::Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("stdout is not one JSON document ({e}):\n{stdout}"));
    assert!(v.is_object() || v.is_array(), "{v}");
    // The build's messages went to stderr instead.
    assert!(stderr.contains("building it"), "{stderr}");
    assert!(stderr.contains("RsddpgController.fmu"), "{stderr}");
}
