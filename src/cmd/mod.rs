//! One file per command: its arguments (each with help text) and a `run` that calls the
//! library and prints the result. Shared here: failures and their exit codes, the report
//! printer, the study loader and the parser for library enums offered by name.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use ingest::study::Study;
use std::path::Path;
use std::process::ExitCode;

mod angles;
mod baseline;
mod demo;
mod diff;
mod eval;
mod export;
mod from;
mod info;
mod inspect;
mod kappa;
mod plot;
mod release;
mod synth;
mod validate;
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
    Synth(synth::Args),
    Validate(validate::Args),
    Inspect(inspect::Args),
    Angles(angles::Args),
    Kappa(kappa::Args),
    #[command(subcommand)]
    From(from::Command),
    Release(release::Args),
    Verify(verify::Args),
    Diff(diff::Args),
    Export(export::Args),
    Eval(eval::Args),
    Baseline(baseline::Args),
    Info(info::Args),
    Plot(plot::Args),
    Demo(demo::Args),
}

impl Command {
    pub fn run(self) -> Outcome {
        match self {
            Command::Synth(a) => synth::run(a),
            Command::Validate(a) => validate::run(a),
            Command::Inspect(a) => inspect::run(a),
            Command::Angles(a) => angles::run(a),
            Command::Kappa(a) => kappa::run(a),
            Command::From(c) => c.run(),
            Command::Release(a) => release::run(a),
            Command::Verify(a) => verify::run(a),
            Command::Diff(a) => diff::run(a),
            Command::Export(a) => export::run(a),
            Command::Eval(a) => eval::run(a),
            Command::Baseline(a) => baseline::run(a),
            Command::Info(a) => info::run(a),
            Command::Plot(a) => plot::run(a),
            Command::Demo(a) => demo::run(a),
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

    pub fn report(self) -> ExitCode {
        match self {
            Failure::Usage(message) => {
                eprintln!("error: {message}");
                ExitCode::from(2)
            }
            Failure::Data(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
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
    ingest::IngestError,
    datasets::DatasetsError,
    serde_json::Error
);

impl From<tools::ToolsError> for Failure {
    fn from(e: tools::ToolsError) -> Failure {
        match e {
            tools::ToolsError::Usage(message) => Failure::Usage(message),
            other => Failure::Data(Box::new(other)),
        }
    }
}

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

/// The study definition at `path`, or DataGRACE's.
pub fn load_study(path: Option<&Path>) -> Result<Study, ingest::IngestError> {
    match path {
        Some(path) => Study::load(path),
        None => ingest::recipes::datagrace(),
    }
}

/// Checks that `out` names a file with one of `extensions`; returns the one it has.
pub fn output_extension(out: &Path, extensions: &[&'static str]) -> Result<&'static str, Failure> {
    let given = out.extension().and_then(|e| e.to_str()).unwrap_or_default();
    extensions
        .iter()
        .copied()
        .find(|e| given.eq_ignore_ascii_case(e))
        .ok_or_else(|| {
            let wanted: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
            Failure::Usage(format!(
                "--out {}: the file must end in {}",
                out.display(),
                wanted.join(" or ")
            ))
        })
}

/// A library enum the command line offers by its names.
pub trait Named: Copy + Send + Sync + 'static {
    const ALL: &'static [Self];
    fn name(self) -> &'static str;
}

/// A clap parser over a [`Named`] enum: its names are the possible values (listed in
/// `--help`, suggested on a typo), so the command line holds no copy of the enum.
pub fn by_name<T: Named>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(T::ALL.iter().map(|t| t.name())).try_map(|s: String| {
        T::ALL
            .iter()
            .copied()
            .find(|t| t.name() == s)
            .ok_or_else(|| format!("`{s}` is not a possible value"))
    })
}

macro_rules! named {
    ($($t:ty),*) => {$(
        impl Named for $t {
            const ALL: &'static [Self] = &<$t>::ALL;
            fn name(self) -> &'static str {
                <$t>::name(self)
            }
        }
    )*};
}
named!(
    datasets::splits::Scheme,
    datasets::splits::Role,
    ingest::study::Convention,
    ::synth::TakeFileFormat,
    tools::export::View,
    tools::export::Format,
    tools::export::Layout,
    tools::baseline::Method
);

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
