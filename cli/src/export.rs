//! `rsddpg export-fmu` and `rsddpg export-ssp`: the controller as an FMU,
//! and the closed loop (plant + controller) as an SSP 1.0 archive that
//! standard co-simulation masters run.
//!
//! - `export-fmu --controller POLICY.json|pd|cascade --out X.fmu`: a copy of
//!   the RsddpgController.fmu template (its binary) with a model
//!   description generated for the chosen law (the `law` parameter's start
//!   value) and, for a policy, `resources/policy.json` (the file byte for
//!   byte, validated first).
//! - `export-ssp --controller … --out closed-loop.ssp [--set NAME=VALUE]…`:
//!   `SystemStructure.ssd` connecting the plant's observed outputs (the
//!   task's [`rsddpg_quadrotor::plant::OBS`], what `simulate --controller`
//!   feeds the law) to the controller's inputs `phi theta psi p q r` and
//!   the controller's `u_x u_y u_z` back to the
//!   plant, both FMUs under `resources/`, the default experiment (0–10 s;
//!   the 0.01 s step as an OSP `FixedStepAlgorithm` annotation, which
//!   libcosim reads) and the plant's start values as an inline
//!   ParameterBinding.
//!
//! A policy with a task io (`PolicyFile::io`, issue #18) is exported with
//! the controller FMU's table generated from the io; its SSP connects the
//! plant's outputs `io.inputs[].plant` to the controller's inputs
//! `io.inputs[].name` and the controller's outputs `io.outputs[].name` to
//! the plant's inputs of the same names (`--fmu` names the plant: the
//! default is still the quadrotor), the plant stored as
//! `resources/<its modelIdentifier>.fmu`, the default experiment the
//! plant's own (today's 0–10 s, 0.01 s where it states none). The
//! controller's setpoints keep their start values (tunable parameters).
//!
//! Nothing is written unless everything checked out: inputs are validated
//! first and the output is written to a temporary file and renamed.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use rsddpg_controller::{NamedLaw, Policy, TaskIo};
use rsddpg_controller_fmu::package::{fmu_bytes_for, read_binary, write_atomically};
use rsddpg_controller_fmu::variables::FixedTable;
use rsddpg_controller_fmu::{Law, Table};
use rsddpg_harness::model_description::{Causality, Initial, VarType};

use crate::fmu_path;

/// Arguments of `rsddpg export-fmu`.
#[derive(clap::Args, Debug)]
pub struct FmuArgs {
    /// The law: pd, cascade, or a policy JSON file
    #[arg(long, value_name = "POLICY.json|pd|cascade")]
    pub controller: String,
    /// The RsddpgController.fmu template to take the binary from
    /// [default: target/fmu/RsddpgController.fmu, built if missing]
    #[arg(long, value_name = "PATH")]
    pub controller_template: Option<PathBuf>,
    /// The .fmu to write
    #[arg(long, value_name = "RsddpgController.fmu")]
    pub out: PathBuf,
    /// The FMI version of the archive: 2 or 3 (the same binary exports both)
    #[arg(long, value_name = "2|3", default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub fmi: u8,
    /// Check the policy against this task file (its io must be the task's)
    #[command(flatten)]
    pub task: crate::task::TaskArg,
}

/// With `--task FILE`: the task (and its FMU), after checking that the
/// exported policy was trained on it (`io` the task's; none = the
/// quadrotor's).
fn task_of(
    task: &crate::task::TaskArg,
    fmu: Option<&Path>,
    io: Option<&TaskIo>,
) -> Result<Option<crate::task::Loaded>> {
    let Some(file) = task.task.as_deref() else {
        return Ok(None);
    };
    let loaded = crate::task::load(Some(file), fmu)?;
    let fits = match io {
        Some(io) => *io == loaded.task.io(),
        // A policy without a task io is an extension's own.
        None => loaded.extension.is_some(),
    };
    if !fits {
        bail!(
            "the policy was not trained on task {} (its io is not the task's)",
            file.display()
        );
    }
    Ok(Some(loaded))
}

/// Arguments of `rsddpg export-ssp`.
#[derive(clap::Args, Debug)]
pub struct SspArgs {
    /// The law: pd, cascade, or a policy JSON file
    #[arg(long, value_name = "POLICY.json|pd|cascade")]
    pub controller: String,
    /// The plant .fmu [default: target/fmu/QuadrotorAttitude.fmu, built if missing]
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    /// The RsddpgController.fmu template [default: target/fmu/RsddpgController.fmu]
    #[arg(long, value_name = "PATH")]
    pub controller_template: Option<PathBuf>,
    /// A plant parameter's start value (repeatable), as in `simulate`, e.g.
    /// --set phi0=0.5236 --set disturbance_mode=1
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// The .ssp to write
    #[arg(long, value_name = "closed-loop.ssp")]
    pub out: PathBuf,
    /// The task file: its FMU is the plant (unless --fmu), and the policy
    /// must have been trained on it
    #[command(flatten)]
    pub task: crate::task::TaskArg,
}

/// The controller's inputs (fed from the plant's observed outputs,
/// [`rsddpg_quadrotor::plant::OBS`], in this order).
const OBSERVATIONS: [&str; 6] = ["phi", "theta", "psi", "p", "q", "r"];
/// The controller's outputs = the plant's command inputs.
const COMMANDS: [&str; 3] = ["u_x", "u_y", "u_z"];
/// Component names in the SSD.
const PLANT: &str = "plant";
const CONTROLLER: &str = "controller";
/// The default experiment (s): the plant's.
const START: f64 = 0.0;
const STOP: f64 = 10.0;
const STEP: f64 = 0.01;

/// The law and, for a policy, the validated file's bytes and its task io.
fn parse_controller(spec: &str) -> Result<(Law, Option<Vec<u8>>, Option<TaskIo>)> {
    match Law::from_word(spec) {
        Some(Law::Policy) | None => {}
        Some(law) => return Ok((law, None, None)),
    }
    let path = Path::new(spec);
    if !path.exists() && !spec.ends_with(".json") {
        bail!(
            "--controller {spec}: unknown controller (expected {} or a policy .json file)",
            NamedLaw::names()
        );
    }
    let policy = Policy::load(path).with_context(|| format!("--controller {spec}"))?;
    let io = policy.io().cloned();
    let dims = <Table as FixedTable>::DIMS;
    if io.is_none() && (policy.obs_dim(), policy.act_dim()) != dims {
        bail!(
            "--controller {spec}: the policy maps {} observations to {} actions; the controller FMU needs {} → {} (or a policy with a task io)",
            policy.obs_dim(),
            policy.act_dim(),
            dims.0,
            dims.1
        );
    }
    let bytes = std::fs::read(path).with_context(|| format!("reading {spec}"))?;
    Ok((Law::Policy, Some(bytes), io))
}

/// An exported controller FMU.
struct ControllerFmu {
    law: Law,
    /// The archive.
    bytes: Vec<u8>,
    /// The policy's task io.
    io: Option<TaskIo>,
    /// The checked `--task`, when given.
    task: Option<crate::task::Loaded>,
}

/// The controller FMU for `spec`, checked against `--task` when given,
/// whose episode and step become a task policy's DefaultExperiment.
fn controller_fmu(
    spec: &str,
    template: Option<&Path>,
    task: &crate::task::TaskArg,
    fmu: Option<&Path>,
    fmi: u8,
) -> Result<ControllerFmu> {
    let (law, policy, io) = parse_controller(spec)?;
    let task = task_of(task, fmu, io.as_ref())?;
    let experiment = task
        .as_ref()
        .map(|l| (0.0, l.task.episode_time, l.task.step));
    let template = fmu_path::resolve_controller(template)?;
    let so = read_binary(&template).map_err(anyhow::Error::msg)?;
    let bytes =
        fmu_bytes_for(&so, law, policy.as_deref(), experiment, fmi).map_err(anyhow::Error::msg)?;
    Ok(ControllerFmu {
        law,
        bytes,
        io,
        task,
    })
}

/// `a, b, c` of names.
fn names<'a>(it: impl IntoIterator<Item = &'a str>) -> String {
    it.into_iter().collect::<Vec<_>>().join(", ")
}

/// What the log line says about a controller: its law, and a task io's
/// variables.
fn describe(law: Law, io: Option<&TaskIo>) -> String {
    match io {
        None => format!("law {}", law.word()),
        Some(io) => format!(
            "law policy, task io: inputs {}; setpoints {}; outputs {}",
            names(io.inputs.iter().map(|i| i.name.as_str())),
            names(io.setpoints.iter().map(|s| s.name.as_str())),
            names(io.outputs.iter().map(|o| o.name.as_str()))
        ),
    }
}

/// Runs `export-fmu`.
pub fn run_fmu(args: FmuArgs) -> Result<()> {
    let ControllerFmu { law, bytes, io, .. } = controller_fmu(
        &args.controller,
        args.controller_template.as_deref(),
        &args.task,
        None,
        args.fmi,
    )?;
    write_atomically(&args.out, &bytes).map_err(anyhow::Error::msg)?;
    eprintln!(
        "wrote {} (FMI {}.0, {})",
        args.out.display(),
        args.fmi,
        describe(law, io.as_ref())
    );
    Ok(())
}

/// How the SSD connects the two FMUs.
#[derive(Debug, Clone, PartialEq)]
struct Wiring {
    /// (plant output, controller input), in the controller's input order.
    observe: Vec<(String, String)>,
    /// The commands: each controller output drives the plant input of the
    /// same name.
    commands: Vec<String>,
}

impl Wiring {
    /// The quadrotor: the plant's observed outputs `plant_obs` feed
    /// [`OBSERVATIONS`], the controller's [`COMMANDS`] the plant's.
    fn quadrotor(plant_obs: &[&str; 6]) -> Wiring {
        Wiring {
            observe: plant_obs
                .iter()
                .zip(OBSERVATIONS)
                .map(|(y, n)| (y.to_string(), n.to_string()))
                .collect(),
            commands: COMMANDS.iter().map(|c| c.to_string()).collect(),
        }
    }

    /// A task io: `plant → name` for each input, the outputs by name.
    fn of_io(io: &TaskIo) -> Wiring {
        Wiring {
            observe: io
                .inputs
                .iter()
                .map(|i| (i.plant.clone(), i.name.clone()))
                .collect(),
            commands: io.outputs.iter().map(|o| o.name.clone()).collect(),
        }
    }

    /// The plant's outputs this wiring reads, each once, in first-use order.
    fn plant_outputs(&self) -> Vec<&str> {
        let mut v: Vec<&str> = Vec::new();
        for (y, _) in &self.observe {
            if !v.contains(&y.as_str()) {
                v.push(y);
            }
        }
        v
    }
}

/// A start value bound in the SSD.
struct Binding {
    name: String,
    integer: bool,
    value: f64,
}

/// What the SSD takes from the plant's model description besides the
/// bindings: its modelIdentifier and default experiment (start, stop, step).
struct PlantInfo {
    model_identifier: String,
    experiment: Option<(f64, f64, f64)>,
}

/// Checks `--set` against the plant's model description: parameters only,
/// Real or Integer, not calculated; that the plant has the observed
/// outputs the controller is fed from and the inputs its commands drive.
fn bindings(plant: &Path, set: &[String], wiring: &Wiring) -> Result<(Vec<Binding>, PlantInfo)> {
    let fmu = fmu_path::open(plant)?;
    let md = fmu.model_description();
    for name in wiring.plant_outputs() {
        let ok = md
            .variable(name)
            .is_ok_and(|v| v.causality == Causality::Output && v.ty == VarType::Real);
        if !ok {
            bail!(
                "{}: no Real output {name:?} to feed the controller",
                plant.display()
            );
        }
    }
    for name in &wiring.commands {
        let ok = md
            .variable(name)
            .is_ok_and(|v| v.causality == Causality::Input && v.ty == VarType::Real);
        if !ok {
            bail!(
                "{}: no Real input {name:?} for the controller's command",
                plant.display()
            );
        }
    }
    let info = PlantInfo {
        model_identifier: md.co_simulation.model_identifier.clone(),
        experiment: md.default_experiment.as_ref().map(|d| {
            (
                d.start_time.unwrap_or(START),
                d.stop_time.unwrap_or(STOP),
                d.step_size.unwrap_or(STEP),
            )
        }),
    };
    let mut out: Vec<Binding> = Vec::new();
    for s in set {
        let (name, value) = crate::simulate::parse_set(s)?;
        let v = md
            .variable(&name)
            .with_context(|| format!("--set {name}: not a variable of {}", plant.display()))?;
        if v.causality != Causality::Parameter || v.initial == Some(Initial::Calculated) {
            bail!(
                "--set {name}: only the plant's parameters can be bound in the SSP (it is {:?})",
                v.causality
            );
        }
        let integer = match v.ty {
            VarType::Real => false,
            VarType::Integer => true,
            other => bail!("--set {name}: {other:?} parameters are not supported"),
        };
        if integer && (value.fract() != 0.0 || value.abs() > f64::from(i32::MAX)) {
            bail!("--set {name}: {value} is not an integer");
        }
        out.retain(|b| b.name != name);
        out.push(Binding {
            name,
            integer,
            value,
        });
    }
    Ok((out, info))
}

fn esc(s: &str) -> String {
    rsddpg_controller_fmu::model_description::esc(s)
}

/// The `SystemStructure.ssd` text (SSP 1.0): the two components wired by
/// `wiring`, `description` the system's, the default experiment
/// `(start, stop, step)`.
fn ssd_xml(
    plant_source: &str,
    controller_source: &str,
    description: &str,
    wiring: &Wiring,
    bindings: &[Binding],
    (start, stop, step): (f64, f64, f64),
) -> String {
    use std::fmt::Write as _;
    let mut x = String::with_capacity(8 * 1024);
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="closed-loop" generationTool="rsddpg {}">"#,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <ssd:System name="ClosedLoop" description="{}">"#,
        esc(description)
    );
    let _ = writeln!(w, "    <ssd:Elements>");
    let connectors = |w: &mut String, inputs: &[&str], outputs: &[&str]| {
        let _ = writeln!(w, "        <ssd:Connectors>");
        for (kind, names) in [("input", inputs), ("output", outputs)] {
            for n in names {
                let _ = writeln!(
                    w,
                    r#"          <ssd:Connector name="{}" kind="{kind}"><ssc:Real/></ssd:Connector>"#,
                    esc(n)
                );
            }
        }
        let _ = writeln!(w, "        </ssd:Connectors>");
    };
    let commands: Vec<&str> = wiring.commands.iter().map(String::as_str).collect();
    let controller_inputs: Vec<&str> = wiring.observe.iter().map(|(_, n)| n.as_str()).collect();
    let _ = writeln!(
        w,
        r#"      <ssd:Component name="{PLANT}" type="application/x-fmu-sharedlibrary" source="{}">"#,
        esc(plant_source)
    );
    connectors(w, &commands, &wiring.plant_outputs());
    if !bindings.is_empty() {
        let _ = writeln!(w, "        <ssd:ParameterBindings>");
        let _ = writeln!(w, "          <ssd:ParameterBinding>");
        let _ = writeln!(w, "            <ssd:ParameterValues>");
        let _ = writeln!(
            w,
            r#"              <ssv:ParameterSet version="1.0" name="start-values">"#
        );
        let _ = writeln!(w, "                <ssv:Parameters>");
        for b in bindings {
            let value = if b.integer {
                format!(r#"<ssv:Integer value="{}"/>"#, b.value as i32)
            } else {
                // Rust prints the shortest string that parses back to the same f64.
                format!(r#"<ssv:Real value="{:?}"/>"#, b.value)
            };
            let _ = writeln!(
                w,
                r#"                  <ssv:Parameter name="{}">{value}</ssv:Parameter>"#,
                esc(&b.name)
            );
        }
        let _ = writeln!(w, "                </ssv:Parameters>");
        let _ = writeln!(w, "              </ssv:ParameterSet>");
        let _ = writeln!(w, "            </ssd:ParameterValues>");
        let _ = writeln!(w, "          </ssd:ParameterBinding>");
        let _ = writeln!(w, "        </ssd:ParameterBindings>");
    }
    let _ = writeln!(w, "      </ssd:Component>");
    let _ = writeln!(
        w,
        r#"      <ssd:Component name="{CONTROLLER}" type="application/x-fmu-sharedlibrary" source="{}">"#,
        esc(controller_source)
    );
    connectors(w, &controller_inputs, &commands);
    let _ = writeln!(w, "      </ssd:Component>");
    let _ = writeln!(w, "    </ssd:Elements>");
    let _ = writeln!(w, "    <ssd:Connections>");
    for (y, n) in &wiring.observe {
        let _ = writeln!(
            w,
            r#"      <ssd:Connection startElement="{PLANT}" startConnector="{}" endElement="{CONTROLLER}" endConnector="{}"/>"#,
            esc(y),
            esc(n)
        );
    }
    for n in &commands {
        let _ = writeln!(
            w,
            r#"      <ssd:Connection startElement="{CONTROLLER}" startConnector="{n}" endElement="{PLANT}" endConnector="{n}"/>"#,
            n = esc(n)
        );
    }
    let _ = writeln!(w, "    </ssd:Connections>");
    let _ = writeln!(w, "  </ssd:System>");
    let _ = writeln!(
        w,
        r#"  <ssd:DefaultExperiment startTime="{start:?}" stopTime="{stop:?}">"#
    );
    let _ = writeln!(w, "    <ssd:Annotations>");
    let _ = writeln!(
        w,
        r#"      <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step:?}"/></osp:Algorithm></ssc:Annotation>"#
    );
    let _ = writeln!(w, "    </ssd:Annotations>");
    let _ = writeln!(w, "  </ssd:DefaultExperiment>");
    let _ = writeln!(w, "</ssd:SystemStructureDescription>");
    x
}

/// Runs `export-ssp`.
pub fn run_ssp(args: SspArgs) -> Result<()> {
    let ControllerFmu {
        law,
        bytes: controller,
        io,
        task: loaded,
    } = controller_fmu(
        &args.controller,
        args.controller_template.as_deref(),
        &args.task,
        args.fmu.as_deref(),
        2,
    )?;
    let plant_path = match loaded {
        Some(loaded) => loaded.fmu_path,
        None => fmu_path::resolve(args.fmu.as_deref())?,
    };
    let wiring = match &io {
        Some(io) => Wiring::of_io(io),
        None => Wiring::quadrotor(&rsddpg_quadrotor::plant::OBS),
    };
    let (bindings, info) = bindings(&plant_path, &args.set, &wiring)?;
    let plant =
        std::fs::read(&plant_path).with_context(|| format!("reading {}", plant_path.display()))?;
    let controller_source = "resources/RsddpgController.fmu";
    // The quadrotor's SSP as it always was; a task io's from its plant.
    let (plant_source, description, experiment) = match &io {
        None => (
            "resources/QuadrotorAttitude.fmu".to_string(),
            format!(
                "QuadrotorAttitude plant in closed loop with the rsddpg {} controller (a sampled law with direct feedthrough)",
                law.word()
            ),
            (START, STOP, STEP),
        ),
        Some(_) => (
            format!("resources/{}.fmu", info.model_identifier),
            format!(
                "{} plant in closed loop with the rsddpg policy controller of its task (a sampled law with direct feedthrough)",
                info.model_identifier
            ),
            info.experiment.unwrap_or((START, STOP, STEP)),
        ),
    };
    if plant_source == controller_source {
        bail!(
            "{}: the plant's modelIdentifier is RsddpgController, the controller's",
            plant_path.display()
        );
    }
    let ssd = ssd_xml(
        &plant_source,
        controller_source,
        &description,
        &wiring,
        &bindings,
        experiment,
    );
    use rsddpg_fmi2::package::{zip_archive, Entry};
    // The FMUs are zip archives already: stored, not deflated again.
    let bytes = zip_archive(&[
        ("SystemStructure.ssd", ssd.as_bytes(), Entry::File),
        (plant_source.as_str(), &plant, Entry::Stored),
        (controller_source, &controller, Entry::Stored),
    ])
    .map_err(anyhow::Error::msg)
    .context("writing the SSP archive")?;
    write_atomically(&args.out, &bytes).map_err(anyhow::Error::msg)?;
    eprintln!(
        "wrote {} (plant {}, controller {}, {} start value(s))",
        args.out.display(),
        plant_path.display(),
        describe(law, io.as_ref()),
        bindings.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_laws_are_refused_before_anything_is_read() {
        let e = parse_controller("zero").unwrap_err().to_string();
        assert!(e.contains("unknown controller"), "{e}");
        let e = format!("{:#}", parse_controller("/nonexistent/p.json").unwrap_err());
        assert!(e.contains("cannot read policy file"), "{e}");
        assert_eq!(
            parse_controller("cascade").unwrap().0,
            Law::Named(NamedLaw::Cascade)
        );
    }

    const EXPERIMENT: (f64, f64, f64) = (START, STOP, STEP);

    #[test]
    fn ssd_connects_both_ways_and_binds_start_values() {
        let b = [Binding {
            name: "phi0".into(),
            integer: false,
            value: 30f64.to_radians(),
        }];
        let x = ssd_xml(
            "resources/P.fmu",
            "resources/C.fmu",
            "d",
            &Wiring::quadrotor(&OBSERVATIONS),
            &b,
            EXPERIMENT,
        );
        assert_eq!(x.matches("<ssd:Connection ").count(), 9);
        let meas = [
            "phi_meas",
            "theta_meas",
            "psi_meas",
            "p_meas",
            "q_meas",
            "r_meas",
        ];
        let x2 = ssd_xml(
            "resources/P.fmu",
            "resources/C.fmu",
            "d",
            &Wiring::quadrotor(&meas),
            &b,
            EXPERIMENT,
        );
        assert!(x2.contains(r#"startElement="plant" startConnector="q_meas" endElement="controller" endConnector="q""#));
        assert!(x2.contains(r#"<ssd:Connector name="r_meas" kind="output">"#));
        assert!(x.contains(r#"startElement="controller" startConnector="u_x" endElement="plant" endConnector="u_x""#));
        assert!(x.contains(&format!(r#"<ssv:Real value="{:?}"/>"#, 30f64.to_radians())));
        assert!(x.contains(r#"baseStepSize="0.01""#));
    }

    #[test]
    fn a_task_io_wires_plant_outputs_to_inputs_and_outputs_to_plant_inputs() {
        let io: TaskIo = serde_json::from_str(
            r#"{"inputs": [{"name": "e_theta", "plant": "theta_meas", "setpoint": 0, "wrap": true},
                           {"name": "omega", "plant": "omega_meas"},
                           {"name": "theta_raw", "plant": "theta_meas"}],
                "setpoints": [{"name": "theta_ref", "start": 1.0}],
                "outputs": [{"name": "u", "range": [-2.0, 6.0], "trim": 0.5}]}"#,
        )
        .unwrap();
        let w = Wiring::of_io(&io);
        assert_eq!(w.plant_outputs(), ["theta_meas", "omega_meas"], "each once");
        let x = ssd_xml(
            "resources/ServoMotor.fmu",
            "resources/RsddpgController.fmu",
            "a <servo> & its policy",
            &w,
            &[],
            (0.0, 3.0, 0.005),
        );
        assert_eq!(x.matches("<ssd:Connection ").count(), 4);
        for want in [
            r#"startElement="plant" startConnector="theta_meas" endElement="controller" endConnector="e_theta""#,
            r#"startElement="plant" startConnector="omega_meas" endElement="controller" endConnector="omega""#,
            r#"startElement="plant" startConnector="theta_meas" endElement="controller" endConnector="theta_raw""#,
            r#"startElement="controller" startConnector="u" endElement="plant" endConnector="u""#,
            r#"<ssd:Connector name="u" kind="input">"#,
            r#"<ssd:Connector name="theta_raw" kind="input">"#,
            r#"description="a &lt;servo&gt; &amp; its policy""#,
            r#"stopTime="3.0""#,
            r#"baseStepSize="0.005""#,
        ] {
            assert!(x.contains(want), "{want}\n{x}");
        }
        assert_eq!(x.matches(r#"<ssd:Connector name="theta_meas""#).count(), 1);
        assert!(!x.contains("ParameterBindings"));
        assert!(describe(Law::Policy, Some(&io))
            .contains("inputs e_theta, omega, theta_raw; setpoints theta_ref; outputs u"));
    }
}
