//! `rsddpg evaluate` on the quadrotor's task: one controller on the
//! quadrotor's scenarios (docs/spec.md §4) through the FMU. With `--out
//! DIR`: `DIR/<scenario>.json` (the summary), `<scenario>-runs.csv` (one row
//! per run), `<scenario>-traces.csv` (time, phi..r, u, tau for the recorded
//! runs) and the scenario's figures.

use std::io::Write;
use std::time::Instant;

use anyhow::{Context, Result};
use rsddpg_quadrotor::figures::{record_for_figures, scenario_figures};
use rsddpg_quadrotor::scenario::parse_override;
use rsddpg_quadrotor::summary::{print_summary, write_runs_csv, write_traces_csv};
use rsddpg_quadrotor::{fmu::evaluate, ControllerSource, Scenario, ScenarioOptions};

use crate::evaluate::Args;
use crate::task::Loaded;

/// Runs `rsddpg evaluate` on the quadrotor's scenarios.
pub fn run(args: &Args, loaded: &Loaded) -> Result<()> {
    if args.randomized {
        anyhow::bail!(
            "--randomized is the generic task's Monte Carlo; the quadrotor's uncertainty has its own scenarios (inertia, deployment)"
        );
    }
    let Some(scenario) = args.scenario.as_deref() else {
        anyhow::bail!("--scenario NAME is needed on the quadrotor (nominal, monte-carlo, …, all)");
    };
    let scenarios: Vec<Scenario> = if scenario == "all" {
        Scenario::ALL.to_vec()
    } else {
        vec![scenario.parse()?]
    };
    let overrides = args
        .set
        .iter()
        .map(|s| parse_override(s))
        .collect::<Result<Vec<_>, _>>()?;
    let ctrl = ControllerSource::from_spec(&args.controller)
        .with_context(|| format!("loading controller {:?}", args.controller))?;
    let fmu = loaded.fmu.clone();
    let mut summaries = Vec::new();
    for sc in scenarios {
        let opts = ScenarioOptions {
            runs: args.runs,
            seed: args.seed,
            overrides: overrides.clone(),
            controller_delay: args.controller_delay,
            controller_delay_fill: args.controller_delay_fill.into(),
            ..ScenarioOptions::default()
        };
        let traces = args.traces;
        let keep = args.out.is_some();
        let record = move |i: usize| keep && (i < traces || record_for_figures(sc, i));
        let start = Instant::now();
        let jobs = crate::fmu_path::workers(&fmu, loaded.task.thread_safe, args.jobs);
        let (summary, results) = evaluate(&fmu, &ctrl, sc, &opts, jobs, &record)
            .with_context(|| format!("evaluating {} on {sc}", ctrl.name()))?;
        let elapsed = start.elapsed().as_secs_f64();
        {
            let mut human: Box<dyn Write> = if args.json {
                Box::new(std::io::stderr())
            } else {
                Box::new(std::io::stdout())
            };
            print_summary(&mut human, &summary)?;
            writeln!(human, "  ({} runs in {elapsed:.2} s)", summary.runs)?;
        }
        if let Some(dir) = &args.out {
            summary.write_json(&dir.join(format!("{sc}.json")))?;
            write_runs_csv(&dir.join(format!("{sc}-runs.csv")), &results)?;
            let traced: Vec<_> = results
                .iter()
                .filter(|r| r.index < traces)
                .cloned()
                .collect();
            write_traces_csv(&dir.join(format!("{sc}-traces.csv")), &traced)?;
            let label = ctrl.name();
            let figs = scenario_figures(dir, sc, &[(label.as_str(), &results)])?;
            eprintln!(
                "wrote {} ({sc}.json, {sc}-runs.csv, {sc}-traces.csv{})",
                dir.display(),
                figs.iter()
                    .filter_map(|p| p.file_name())
                    .map(|n| format!(", {}", n.to_string_lossy()))
                    .collect::<String>()
            );
        }
        summaries.push(summary);
    }
    if args.json {
        let text = if summaries.len() == 1 {
            serde_json::to_string_pretty(&summaries[0])?
        } else {
            serde_json::to_string_pretty(&summaries)?
        };
        println!("{text}");
    }
    Ok(())
}
