//! `datagrace demo`: the main job on the embedded default study.

use super::Outcome;
use crate::progress::Bars;
use ::demo::{run_demo, DemoStep};
use schema::agreement::Scope;
use schema::counted;
use std::path::PathBuf;

/// Run the pipeline on the embedded default study: synth → validate → kappa → release
/// → verify, into OUT (replaced on each run).
#[derive(clap::Args)]
pub struct Args {
    /// Directory the demo owns; an earlier demo's is replaced, any other must be empty.
    #[arg(long, default_value = "datagrace-demo")]
    out: PathBuf,
}

pub fn run(a: Args) -> Outcome {
    let release = run_demo(&a.out, &Bars::new(), &mut print_step)?;
    println!(
        "the raw study is in {}, the release in {}",
        a.out.join("raw").display(),
        release.dir.display()
    );
    Ok(())
}

fn print_step(step: DemoStep) {
    match step {
        DemoStep::Synthesized(s) => super::synth::print_summary(s),
        DemoStep::Validated(report) => {
            let frames: usize = report.takes.iter().map(|t| t.frames).sum();
            let usable: usize = report
                .takes
                .iter()
                .filter_map(|t| t.angles)
                .map(|a| a.usable)
                .sum();
            println!(
                "validated: {}, {frames} frames, {usable} with usable angles; {}, {}",
                counted(report.takes.len(), "take"),
                counted(report.errors, "error"),
                counted(report.warnings, "warning")
            );
        }
        DemoStep::Scored(kappa) => {
            let instruments: Vec<String> = kappa
                .agreement
                .iter()
                .filter_map(|a| match &a.scope {
                    Scope::Instrument(id) => Some(format!(
                        "{id} {}",
                        a.kappa
                            .kappa
                            .map_or("undefined".into(), |k| format!("{k:.3}"))
                    )),
                    _ => None,
                })
                .collect();
            println!(
                "scores: {}, kappa {} ({}, {})",
                counted(kappa.users, "user"),
                instruments.join(", "),
                counted(kappa.errors, "error"),
                counted(kappa.warnings, "warning")
            );
        }
        DemoStep::Released(summary) => super::release::print_summary(summary),
        DemoStep::Verified(report) => {
            println!("{}", report.to_string().lines().last().unwrap_or_default())
        }
    }
}
