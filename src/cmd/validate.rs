//! `datagrace validate RAW`: every check of a raw study.

use super::{print_verdict, Outcome};
use schema::counted;
use std::path::PathBuf;

/// Check a whole raw study: tables, score sheets, takes, marker QC, usable angles.
/// Exit 1 on any error.
#[derive(clap::Args)]
pub struct Args {
    /// The raw study directory (study.toml, participants.csv, sessions.csv, takes/, scores/).
    raw: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Also write a self-contained HTML report (docs/report.md): every take's QC
    /// timeline and the raters' agreement. Written whether or not validation passes.
    #[arg(long, value_name = "HTML")]
    report: Option<PathBuf>,
    /// Replace an existing --report.
    #[arg(long, requires = "report")]
    force: bool,
}

pub fn run(a: Args) -> Outcome {
    if let Some(out) = &a.report {
        release_views::check_out(out, a.force)?;
    }
    let checked = validate::check_study(&a.raw)?;
    if let Some(out) = &a.report {
        report::write_report(&report::raw_report(&checked), out)?;
        eprintln!("wrote {}", out.display());
    }
    let report = checked.report;
    print_verdict(&report, a.json, report.passed(), || {
        format!(
            "{}: validation failed with {}",
            a.raw.display(),
            counted(report.errors, "error")
        )
    })
}
