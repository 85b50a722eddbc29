//! One file per command: its arguments (each with help text) and a `run` that calls the
//! library and prints the result. Shared here: failures and their exit codes and the report
//! printer. The `verify` feature alone builds `verify` and `info` (a CI's light verifier);
//! `full`, the default, every command.

use clap::{Parser, Subcommand};

#[cfg(feature = "full")]
mod angles;
#[cfg(feature = "full")]
mod args;
#[cfg(feature = "full")]
mod baseline;
#[cfg(feature = "full")]
mod bids;
#[cfg(feature = "full")]
mod compare;
#[cfg(feature = "full")]
mod convert;
#[cfg(feature = "full")]
mod demo;
#[cfg(feature = "full")]
mod diff;
#[cfg(feature = "full")]
mod eval;
#[cfg(feature = "full")]
mod export;
#[cfg(feature = "full")]
mod from;
#[cfg(feature = "verify")]
mod info;
#[cfg(feature = "full")]
mod inspect;
#[cfg(feature = "full")]
mod kappa;
#[cfg(feature = "full")]
mod keygen;
#[cfg(feature = "full")]
mod merge;
#[cfg(feature = "full")]
mod plot;
#[cfg(feature = "full")]
mod release;
#[cfg(feature = "full")]
mod report;
#[cfg(feature = "full")]
mod sign;
#[cfg(feature = "full")]
mod synth;
#[cfg(feature = "full")]
mod validate;
#[cfg(feature = "verify")]
mod verify;

#[derive(Parser)]
#[command(
    name = "datagrace",
    version,
    about = "Motion capture and OT score sheets to versioned fROM dataset releases"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    #[cfg(feature = "full")]
    Synth(synth::Args),
    #[cfg(feature = "full")]
    Validate(validate::Args),
    #[cfg(feature = "full")]
    Inspect(inspect::Args),
    #[cfg(feature = "full")]
    Angles(angles::Args),
    #[cfg(feature = "full")]
    Convert(convert::Args),
    #[cfg(feature = "full")]
    Kappa(kappa::Args),
    #[cfg(feature = "full")]
    #[command(subcommand)]
    From(from::Command),
    #[cfg(feature = "full")]
    Release(release::Args),
    #[cfg(feature = "full")]
    Merge(merge::Args),
    #[cfg(feature = "full")]
    Keygen(keygen::Args),
    #[cfg(feature = "full")]
    Sign(sign::Args),
    #[cfg(feature = "verify")]
    Verify(verify::Args),
    #[cfg(feature = "full")]
    Diff(diff::Args),
    #[cfg(feature = "full")]
    Export(export::Args),
    #[cfg(feature = "full")]
    Eval(eval::Args),
    #[cfg(feature = "full")]
    Baseline(baseline::Args),
    #[cfg(feature = "full")]
    Compare(compare::Args),
    #[cfg(feature = "verify")]
    Info(info::Args),
    #[cfg(feature = "full")]
    Plot(plot::Args),
    #[cfg(feature = "full")]
    Report(report::Args),
    #[cfg(feature = "full")]
    Bids(bids::Args),
    #[cfg(feature = "full")]
    Demo(demo::Args),
}

impl Command {
    pub fn run(self) -> Outcome {
        match self {
            #[cfg(feature = "full")]
            Command::Synth(a) => synth::run(a),
            #[cfg(feature = "full")]
            Command::Validate(a) => validate::run(a),
            #[cfg(feature = "full")]
            Command::Inspect(a) => inspect::run(a),
            #[cfg(feature = "full")]
            Command::Angles(a) => angles::run(a),
            #[cfg(feature = "full")]
            Command::Convert(a) => convert::run(a),
            #[cfg(feature = "full")]
            Command::Kappa(a) => kappa::run(a),
            #[cfg(feature = "full")]
            Command::From(c) => c.run(),
            #[cfg(feature = "full")]
            Command::Release(a) => release::run(a),
            #[cfg(feature = "full")]
            Command::Merge(a) => merge::run(a),
            #[cfg(feature = "verify")]
            Command::Verify(a) => verify::run(a),
            #[cfg(feature = "full")]
            Command::Diff(a) => diff::run(a),
            #[cfg(feature = "full")]
            Command::Export(a) => export::run(a),
            #[cfg(feature = "full")]
            Command::Eval(a) => eval::run(a),
            #[cfg(feature = "full")]
            Command::Baseline(a) => baseline::run(a),
            #[cfg(feature = "full")]
            Command::Compare(a) => compare::run(a),
            #[cfg(feature = "verify")]
            Command::Info(a) => info::run(a),
            #[cfg(feature = "full")]
            Command::Plot(a) => plot::run(a),
            #[cfg(feature = "full")]
            Command::Report(a) => report::run(a),
            #[cfg(feature = "full")]
            Command::Bids(a) => bids::run(a),
            #[cfg(feature = "full")]
            Command::Demo(a) => demo::run(a),
            #[cfg(feature = "full")]
            Command::Keygen(a) => keygen::run(a),
            #[cfg(feature = "full")]
            Command::Sign(a) => sign::run(a),
        }
    }
}

/// Why a command did not succeed.
#[derive(Debug)]
pub enum Failure {
    /// The command line asks for something no input could satisfy: exit 2.
    Usage(String),
    /// The data failed a check, or could not be read or written: exit 1.
    Data(Box<dyn std::error::Error>),
}

pub type Outcome = Result<(), Failure>;

impl Failure {
    /// A check ran and found problems (its report is already printed).
    pub fn found(summary: String) -> Failure {
        Failure::Data(summary.into())
    }

    /// Prints the failure and returns its exit code.
    pub fn report(self) -> u8 {
        match self {
            Failure::Usage(message) => {
                eprintln!("error: {message}");
                2
            }
            Failure::Data(e) => {
                eprintln!("error: {e}");
                1
            }
        }
    }
}

macro_rules! data_failures {
    ($($t:ty),*) => {$(
        impl From<$t> for Failure {
            fn from(e: $t) -> Failure {
                Failure::Data(Box::new(e))
            }
        }
    )*};
}
data_failures!(
    release_reader::ReaderError,
    schema::output::PathIo,
    serde_json::Error
);
#[cfg(feature = "full")]
data_failures!(
    ingest::FileError,
    datasets::DatasetsError,
    ::demo::DemoError
);

#[cfg(feature = "full")]
impl From<release_views::ResearchError> for Failure {
    fn from(e: release_views::ResearchError) -> Failure {
        match e {
            release_views::ResearchError::Usage(message) => Failure::Usage(message),
            other => Failure::Data(Box::new(other)),
        }
    }
}

#[cfg(feature = "full")]
impl From<::synth::SynthError> for Failure {
    fn from(e: ::synth::SynthError) -> Failure {
        match e {
            ::synth::SynthError::BadOption(message) => Failure::Usage(message),
            other => Failure::Data(Box::new(other)),
        }
    }
}

/// Prints a report as text, or as pretty JSON with `--json`.
pub fn print_report<R: serde::Serialize + std::fmt::Display>(report: &R, json: bool) -> Outcome {
    if json {
        println!("{}", serde_json::to_string_pretty(report)?);
    } else {
        println!("{}", report.to_string().trim_end());
    }
    Ok(())
}

/// Prints the report of a check; a check that did not pass fails with `summary`.
pub fn print_verdict<R: serde::Serialize + std::fmt::Display>(
    report: &R,
    json: bool,
    passed: bool,
    summary: impl FnOnce() -> String,
) -> Outcome {
    print_report(report, json)?;
    if passed {
        Ok(())
    } else {
        Err(Failure::found(summary()))
    }
}

#[cfg(feature = "full")]
use args::{by_name, load_study, output_extension};

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    /// Every argument of every command, nested ones included, says what it is.
    #[test]
    fn every_argument_has_help_text() {
        fn undocumented(cmd: &clap::Command, path: &str, out: &mut Vec<String>) {
            let path = format!("{path} {}", cmd.get_name());
            if cmd.get_about().is_none() && !cmd.has_subcommands() {
                out.push(format!("{path}: the command itself"));
            }
            for arg in cmd.get_arguments() {
                let builtin = matches!(arg.get_id().as_str(), "help" | "version");
                if !builtin && arg.get_help().is_none() {
                    out.push(format!("{path}: {}", arg.get_id()));
                }
            }
            for sub in cmd.get_subcommands() {
                undocumented(sub, &path, out);
            }
        }
        let mut missing = Vec::new();
        undocumented(&Cli::command(), "", &mut missing);
        assert!(missing.is_empty(), "without help text: {missing:#?}");
        Cli::command().debug_assert();
    }
}
