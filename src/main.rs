//! The `datagrace` command line: parses arguments, calls the library crates, prints their
//! results, and maps failures to exit codes (0 ok, 1 the data failed a check, 2 usage).

use clap::{Parser, Subcommand};
use datasets::synth::{self, SynthOptions, SynthSummary};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "datagrace",
    version,
    about = "Motion capture and OT score sheets to versioned fROM dataset releases"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write a synthetic DataGRACE-shaped raw study (and its ground truth) to OUT.
    Synth {
        /// Directory to create; must not exist or be empty.
        out: PathBuf,
        #[arg(long, default_value_t = 11, value_parser = clap::value_parser!(u16).range(1..=999))]
        participants: u16,
        /// Length of each take in seconds.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Capture frame rate in Hz.
        #[arg(long, default_value_t = 120.0)]
        rate: f64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Run the pipeline on the embedded default study in a temporary directory.
    Demo,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Synth {
            out,
            participants,
            seconds,
            rate,
            seed,
        } => {
            let options = SynthOptions {
                participants: participants.into(),
                seconds,
                rate,
                seed,
            };
            synth::synthesize(&options, &out)
                .map(|s| print_synth(&s))
                .map_err(Into::into)
        }
        Command::Demo => demo(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

fn print_synth(s: &SynthSummary) {
    println!("wrote {}", s.out.display());
    println!(
        "  participants {}, sessions {} ({} excluded), takes {}",
        s.participants, s.sessions, s.excluded, s.takes
    );
    println!(
        "  frames {}, take CSV {:.1} MB, score sheets: {}",
        s.frames,
        s.take_bytes as f64 / 1e6,
        s.score_files.join(", ")
    );
}

/// The main job on the embedded default: synth, then read the study back through ingest.
fn demo() -> Result<(), Box<dyn std::error::Error>> {
    let tmp = tempfile::tempdir()?;
    let raw = tmp.path().join("datagrace-raw");
    let summary = synth::synthesize(&SynthOptions::default(), &raw)?;
    print_synth(&summary);
    let study = ingest::RawStudy::open(&raw)?;
    println!("read back through ingest:");
    println!("{study}");
    println!("(the temporary study is removed on exit; `datagrace synth DIR` keeps one)");
    Ok(())
}
