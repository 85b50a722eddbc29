//! The `datagrace` command line: parses arguments, calls the library crates, prints their
//! results, and maps failures to exit codes (0 ok, 1 the data failed a check, 2 usage).

use clap::{Parser, Subcommand, ValueEnum};
use datasets::eval::{evaluate, EvalRequest};
use datasets::export::{export, ExportRequest, Format, View};
use datasets::from::grid::Mesh;
use datasets::from::grid_parquet::write_grid;
use datasets::from::model::FromModel;
use datasets::from::svm::SvmParams;
use datasets::release::{self, ReleaseOptions};
use datasets::splits::{Role, Scheme};
use datasets::synth::{self, SynthOptions, SynthSummary, TakeFileFormat};
use ingest::study::{Convention, Study};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod progress;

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
        /// File format of the takes.
        #[arg(long, value_enum, default_value_t = TakeFormatArg::MotiveCsv)]
        take_format: TakeFormatArg,
    },
    /// Check a whole raw study: tables, takes, marker QC, usable angles. Exit 1 on any error.
    Validate {
        raw: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Describe one take or solved-angle table: format, rate, frames, units, assets, coverage.
    Inspect {
        take: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Joint angles per frame of one take, with flags, to CSV or Parquet.
    Angles {
        take: PathBuf,
        #[arg(long, value_enum, default_value_t = ConventionArg::Isb)]
        convention: ConventionArg,
        /// Output file (.csv or .parquet).
        #[arg(long)]
        out: PathBuf,
        /// Study definition for the bone alignment and plausible ranges (default: DataGRACE's).
        #[arg(long)]
        study: Option<PathBuf>,
    },
    /// Inter-rater agreement (Cohen's kappa) of a raw study's score sheets, or of sheet files.
    Kappa {
        /// A raw study directory, or score sheet files (CSV, XLSX).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
        /// Study definition for sheet files (default: DataGRACE's).
        #[arg(long)]
        study: Option<PathBuf>,
    },
    /// Build a versioned release of a raw study: Parquet tables, splits, datasheet,
    /// croissant.json, CHANGELOG.md, manifest.json, SHA256SUMS.
    Release {
        raw: PathBuf,
        /// Semantic version X.Y.Z of the release.
        #[arg(long)]
        version: String,
        /// Directory that holds releases; the release is OUT/datagrace-X.Y.Z.
        #[arg(long)]
        out: PathBuf,
        /// The release this one follows: the version bump is checked against the
        /// difference and the CHANGELOG continues.
        #[arg(long)]
        previous: Option<PathBuf>,
    },
    /// One fold of a release as a file: the classification set [σ_u; θ] → label, or the
    /// fold's frames or scores.
    Export {
        release: PathBuf,
        #[arg(long)]
        scheme: SchemeArg,
        #[arg(long)]
        fold: u32,
        /// Seed of a seeded scheme (benchmark: 0–4).
        #[arg(long)]
        seed: Option<u32>,
        /// Only the train or the test users of the fold (default: both, with a role column).
        #[arg(long)]
        role: Option<RoleArg>,
        #[arg(long, default_value = "classification")]
        view: ViewArg,
        #[arg(long)]
        format: FormatArg,
        #[arg(long)]
        out: PathBuf,
    },
    /// Score predicted labels per fold of a scheme: nMCC per fold and user, mean ± sd.
    Eval {
        release: PathBuf,
        #[arg(long)]
        scheme: SchemeArg,
        /// Only this seed of a seeded scheme.
        #[arg(long)]
        seed: Option<u32>,
        /// CSV or Parquet with user_id, grid_id and label (0/1) or probability; optional
        /// seed and fold columns.
        #[arg(long)]
        predictions: PathBuf,
        /// Probabilities at or above it count as inside the fROM.
        #[arg(long, default_value_t = 0.5)]
        threshold: f64,
        #[arg(long)]
        json: bool,
    },
    /// PNG and SVG figures of one user: fROM slices with the frames, the take's QC
    /// findings, and the release's kappa.
    Plot {
        release: PathBuf,
        #[arg(long)]
        user: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// What a release holds: version, tables, users by condition, QC and kappa headlines.
    Info {
        release: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// What changed between two releases, and the version bump it requires.
    Diff {
        old: PathBuf,
        new: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Check a release against its manifest: hashes, sizes, rows, schemas, no extra files.
    Verify {
        release: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// fROM completion: fit a one-class SVM to a recording, evaluate it on a grid.
    #[command(subcommand)]
    From(FromCommand),
    /// Run the pipeline on the embedded default study: synth → validate → kappa → release
    /// → verify, into OUT (replaced on each run).
    Demo {
        #[arg(long, default_value = "datagrace-demo")]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum FromCommand {
    /// Fit one recording's fROM (a take or a solved-angle table) and write MODEL.json.
    Fit {
        angles: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 0.0003)]
        gamma: f64,
        #[arg(long, default_value_t = 0.01)]
        nu: f64,
        /// SMO stopping tolerance (libsvm's eps).
        #[arg(long, default_value_t = 1e-3)]
        tol: f64,
        /// Study definition for takes (default: DataGRACE's).
        #[arg(long)]
        study: Option<PathBuf>,
    },
    /// Evaluate MODEL.json on a mesh between --min and --max and write it as Parquet.
    Grid {
        model: PathBuf,
        /// Lower corner: four comma-separated angles, degrees.
        #[arg(long, value_parser = parse_corner, allow_hyphen_values = true)]
        min: [f64; 4],
        #[arg(long, value_parser = parse_corner, allow_hyphen_values = true)]
        max: [f64; 4],
        #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u16).range(1..=200))]
        steps: u16,
        /// Output file (.parquet).
        #[arg(long)]
        out: PathBuf,
    },
}

fn parse_corner(text: &str) -> Result<[f64; 4], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{v}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let corner: [f64; 4] = values
        .try_into()
        .map_err(|v: Vec<f64>| format!("four angles expected, got {}", v.len()))?;
    if corner.iter().all(|v| v.is_finite()) {
        Ok(corner)
    } else {
        Err("angles must be finite".into())
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum TakeFormatArg {
    MotiveCsv,
    Mcap,
    Trc,
}

#[derive(Clone, Copy, ValueEnum)]
enum SchemeArg {
    LeaveOneUserOut,
    HeldOutParticipant,
    HeldOutCondition,
    WithinCondition,
    Benchmark,
}

impl From<SchemeArg> for Scheme {
    fn from(s: SchemeArg) -> Scheme {
        match s {
            SchemeArg::LeaveOneUserOut => Scheme::LeaveOneUserOut,
            SchemeArg::HeldOutParticipant => Scheme::HeldOutParticipant,
            SchemeArg::HeldOutCondition => Scheme::HeldOutCondition,
            SchemeArg::WithinCondition => Scheme::WithinCondition,
            SchemeArg::Benchmark => Scheme::Benchmark,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum RoleArg {
    Train,
    Test,
}

#[derive(Clone, Copy, ValueEnum)]
enum ViewArg {
    Classification,
    Frames,
    Scores,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Parquet,
    Csv,
    Arrow,
    Jsonl,
    Mcap,
}

#[derive(Clone, Copy, ValueEnum)]
enum ConventionArg {
    Isb,
    Keyvanian,
}

type Outcome = Result<(), Box<dyn std::error::Error>>;

/// A check that ran and found problems: its report is printed, the exit code is 1.
#[derive(Debug)]
struct Failed(String);

impl std::fmt::Display for Failed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Failed {}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Synth {
            out,
            participants,
            seconds,
            rate,
            seed,
            take_format,
        } => {
            let take_format = match take_format {
                TakeFormatArg::MotiveCsv => TakeFileFormat::MotiveCsv,
                TakeFormatArg::Mcap => TakeFileFormat::Mcap,
                TakeFormatArg::Trc => TakeFileFormat::Trc,
            };
            let options = SynthOptions {
                participants: participants.into(),
                seconds,
                rate,
                seed,
                take_format,
            };
            synth_cmd(&options, &out)
        }
        Command::Validate { raw, json } => validate_cmd(&raw, json),
        Command::Inspect { take, json } => inspect_cmd(&take, json),
        Command::Angles {
            take,
            convention,
            out,
            study,
        } => angles_cmd(&take, convention, &out, study.as_deref()),
        Command::Kappa {
            inputs,
            json,
            study,
        } => kappa_cmd(&inputs, json, study.as_deref()),
        Command::From(FromCommand::Fit {
            angles,
            out,
            gamma,
            nu,
            tol,
            study,
        }) => from_fit_cmd(
            &angles,
            &out,
            SvmParams {
                gamma,
                nu,
                tol,
                ..SvmParams::default()
            },
            study.as_deref(),
        ),
        Command::From(FromCommand::Grid {
            model,
            min,
            max,
            steps,
            out,
        }) => from_grid_cmd(
            &model,
            Mesh {
                min,
                max,
                steps: steps.into(),
            },
            &out,
        ),
        Command::Release {
            raw,
            version,
            out,
            previous,
        } => release_cmd(&raw, &version, &out, previous.as_deref()),
        Command::Diff { old, new, json } => diff_cmd(&old, &new, json),
        Command::Export {
            release,
            scheme,
            fold,
            seed,
            role,
            view,
            format,
            out,
        } => export_cmd(&ExportRequest {
            release: &release,
            scheme: scheme.into(),
            fold,
            seed,
            role: role.map(|r| match r {
                RoleArg::Train => Role::Train,
                RoleArg::Test => Role::Test,
            }),
            view: match view {
                ViewArg::Classification => View::Classification,
                ViewArg::Frames => View::Frames,
                ViewArg::Scores => View::Scores,
            },
            format: match format {
                FormatArg::Parquet => Format::Parquet,
                FormatArg::Csv => Format::Csv,
                FormatArg::Arrow => Format::Arrow,
                FormatArg::Jsonl => Format::Jsonl,
                FormatArg::Mcap => Format::Mcap,
            },
            out: &out,
        }),
        Command::Eval {
            release,
            scheme,
            seed,
            predictions,
            threshold,
            json,
        } => eval_cmd(
            &EvalRequest {
                release: &release,
                scheme: scheme.into(),
                seed,
                predictions: &predictions,
                threshold,
            },
            json,
        ),
        Command::Info { release, json } => info_cmd(&release, json),
        Command::Plot { release, user, out } => plot_cmd(&release, &user, &out),
        Command::Verify { release, json } => verify_cmd(&release, json),
        Command::Demo { out } => demo(&out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn synth_cmd(options: &SynthOptions, out: &Path) -> Outcome {
    print_synth(&synth::synthesize(options, out)?);
    Ok(())
}

fn print_synth(s: &SynthSummary) {
    println!("wrote {}", s.out.display());
    println!(
        "  participants {}, sessions {} ({} excluded), takes {}",
        s.participants, s.sessions, s.excluded, s.takes
    );
    println!(
        "  frames {}, takes {:.1} MB, score sheets: {}",
        s.frames,
        s.take_bytes as f64 / 1e6,
        s.score_files.join(", ")
    );
}

/// Prints a report as text, or as pretty JSON with `--json`.
fn print_report<R: serde::Serialize + std::fmt::Display>(
    report: &R,
    json: bool,
) -> Result<(), serde_json::Error> {
    if json {
        println!("{}", serde_json::to_string_pretty(report)?);
    } else {
        println!("{}", report.to_string().trim_end());
    }
    Ok(())
}

fn validate_cmd(raw: &Path, json: bool) -> Outcome {
    let report = ingest::validate::validate_study(raw)?;
    print_report(&report, json)?;
    if report.passed() {
        Ok(())
    } else {
        Err(Failed(format!(
            "{}: validation failed with {} errors",
            raw.display(),
            report.errors
        ))
        .into())
    }
}

fn inspect_cmd(take: &Path, json: bool) -> Outcome {
    let summary = ingest::inspect::summarize(&ingest::take::read_recording(take)?);
    Ok(print_report(&summary, json)?)
}

fn kappa_cmd(inputs: &[PathBuf], json: bool, study: Option<&Path>) -> Outcome {
    let (_, report) = ingest::scores::report::kappa_for(inputs, || load_study(study))?;
    print_report(&report, json)?;
    if report.passed() {
        Ok(())
    } else {
        Err(Failed(format!("score sheets failed with {} errors", report.errors)).into())
    }
}

fn release_cmd(raw: &Path, version: &str, out: &Path, previous: Option<&Path>) -> Outcome {
    let options = ReleaseOptions {
        version,
        out,
        previous,
        source_date_epoch: release::source_date_epoch()?,
    };
    let s = release::build_release(raw, &options, &progress::Bars::new())?;
    print_release(&s);
    Ok(())
}

fn print_release(s: &release::ReleaseSummary) {
    println!(
        "wrote {}: {} files; {} users, {} frames; Θ_union {} of {} mesh points; kappa {}{}",
        s.dir.display(),
        s.files,
        s.users,
        s.frames,
        s.union_points,
        s.mesh_points,
        s.kappa.map_or("undefined".into(), |k| format!("{k:.3}")),
        s.bump.map_or(String::new(), |b| format!(
            "; {} bump",
            format!("{b:?}").to_lowercase()
        ))
    );
}

fn export_cmd(request: &ExportRequest) -> Outcome {
    let s = export(request)?;
    let (train, test) = s.users.iter().fold((0, 0), |(a, b), (_, r)| match r {
        Role::Train => (a + 1, b),
        Role::Test => (a, b + 1),
    });
    println!(
        "wrote {}: {} rows; {train} train and {test} test users",
        s.out.display(),
        s.rows
    );
    Ok(())
}

fn plot_cmd(release: &Path, user: &str, out: &Path) -> Outcome {
    for file in datasets::plot::plot_user(release, user, out)? {
        println!("wrote {}", file.display());
    }
    Ok(())
}

fn info_cmd(release: &Path, json: bool) -> Outcome {
    print_report(&release::info::release_info(release)?, json)?;
    Ok(())
}

fn eval_cmd(request: &EvalRequest, json: bool) -> Outcome {
    print_report(&evaluate(request)?, json)?;
    Ok(())
}

fn diff_cmd(old: &Path, new: &Path, json: bool) -> Outcome {
    let (old, new) = (
        release::read::Release::open(old)?,
        release::read::Release::open(new)?,
    );
    let change = release::diff::diff(&old.facts()?, &new.facts()?);
    let content = release::compare::compare(&old, &new)?;
    let bump = release::required_bump(&change);
    if json {
        let value =
            serde_json::json!({ "diff": change, "content": content, "required_bump": bump });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!("{}", change.to_string().trim_end());
        let bump = bump.map_or("none".to_string(), |b| format!("{b:?}").to_lowercase());
        println!(
            "required bump: {bump}\n\n{}",
            content.to_string().trim_end()
        );
    }
    Ok(())
}

fn verify_cmd(release: &Path, json: bool) -> Outcome {
    let report = datasets::release::verify::verify_release(release)?;
    print_report(&report, json)?;
    if report.passed() {
        Ok(())
    } else {
        Err(Failed(format!(
            "{}: {} problems",
            release.display(),
            report.problems.len()
        ))
        .into())
    }
}

fn from_fit_cmd(angles: &Path, out: &Path, params: SvmParams, study: Option<&Path>) -> Outcome {
    let study = load_study(study)?;
    let model = FromModel::fit_recording(angles, &study, &params)?;
    model.save(out)?;
    println!(
        "wrote {}: {} training frames ({} excluded), {} support vectors, rho {:.6}, {} iterations",
        out.display(),
        model.n_train,
        model.n_excluded,
        model.support_vectors.len(),
        model.rho,
        model.iterations
    );
    Ok(())
}

fn from_grid_cmd(model: &Path, mesh: Mesh, out: &Path) -> Outcome {
    if out.extension().and_then(|e| e.to_str()) != Some("parquet") {
        return Err(Failed(format!(
            "{}: --out must name a .parquet file",
            out.display()
        ))
        .into());
    }
    if (0..4).any(|d| mesh.min[d] > mesh.max[d]) {
        return Err(Failed("--min must not exceed --max in any DOF".into()).into());
    }
    let model = FromModel::load(model)?;
    let decision = model.grid(&mesh);
    write_grid(out, &mesh, &model.dofs, &decision)?;
    let inside = decision.iter().filter(|&&v| v > 0.0).count();
    println!(
        "wrote {}: {} mesh points, {inside} inside the fROM",
        out.display(),
        decision.len()
    );
    Ok(())
}

fn load_study(path: Option<&Path>) -> Result<Study, ingest::IngestError> {
    match path {
        Some(path) => Study::load(path),
        None => datasets::recipes::datagrace(),
    }
}

fn angles_cmd(take: &Path, convention: ConventionArg, out: &Path, study: Option<&Path>) -> Outcome {
    let extension = out.extension().and_then(|e| e.to_str());
    if !matches!(extension, Some("csv" | "parquet")) {
        return Err(Failed(format!(
            "{}: --out must name a .csv or .parquet file",
            out.display()
        ))
        .into());
    }
    let study = load_study(study)?;
    let convention = match convention {
        ConventionArg::Isb => Convention::Isb,
        ConventionArg::Keyvanian => Convention::Keyvanian,
    };
    let series =
        ingest::angles::recording_angles(&ingest::take::read_recording(take)?, &study, convention)?;
    if extension == Some("parquet") {
        datasets::angles_parquet::write_angles_parquet(&series, out)?;
    } else {
        ingest::angles::write_angles_csv(&series, out)?;
    }
    println!(
        "wrote {}: {} frames, {} usable ({} missing, {} implausible, {} at gimbal lock)",
        out.display(),
        series.frames.len(),
        series.usable_frames(),
        series.count(|f| f.missing),
        series.count(|f| f.implausible),
        series.count(|f| f.gimbal_lock)
    );
    Ok(())
}

/// Marks a directory as the demo's own, so a later demo may replace it.
const DEMO_MARKER: &str = ".datagrace-demo";

/// Clears `out` if an earlier demo made it; refuses any other non-empty directory.
fn demo_dir(out: &Path) -> Outcome {
    let marker = out.join(DEMO_MARKER);
    if marker.exists() {
        std::fs::remove_dir_all(out)?;
    } else if out.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        return Err(Failed(format!(
            "{}: not empty and not made by `datagrace demo`; choose another --out",
            out.display()
        ))
        .into());
    }
    std::fs::create_dir_all(out)?;
    std::fs::write(
        &marker,
        "made by `datagrace demo`; replaced by the next demo\n",
    )?;
    Ok(())
}

/// The main job on the embedded default: synth → validate → kappa → release → verify.
fn demo(out: &Path) -> Outcome {
    demo_dir(out)?;
    let raw = out.join("raw");
    print_synth(&synth::synthesize(&SynthOptions::default(), &raw)?);
    let report = ingest::validate::validate_study(&raw)?;
    let frames: usize = report.takes.iter().map(|t| t.frames).sum();
    let usable: usize = report
        .takes
        .iter()
        .filter_map(|t| t.angles)
        .map(|a| a.usable)
        .sum();
    println!(
        "validated: {} takes, {frames} frames, {usable} with usable angles; {} errors, {} warnings",
        report.takes.len(),
        report.errors,
        report.warnings
    );
    if !report.passed() {
        println!("{report}");
        return Err(Failed("the default study failed validation".into()).into());
    }
    let (_, kappa) = ingest::scores::report::kappa_for(
        std::slice::from_ref(&raw),
        datasets::recipes::datagrace,
    )?;
    let instruments: Vec<String> = kappa
        .agreement
        .iter()
        .filter_map(|a| match &a.scope {
            ingest::scores::kappa::Scope::Instrument(id) => Some(format!(
                "{id} {}",
                a.kappa
                    .kappa
                    .map_or("undefined".into(), |k| format!("{k:.3}"))
            )),
            _ => None,
        })
        .collect();
    println!(
        "scores: {} users, kappa {} ({} errors, {} warnings)",
        kappa.users,
        instruments.join(", "),
        kappa.errors,
        kappa.warnings
    );
    if !kappa.passed() {
        println!("{kappa}");
        return Err(Failed("the default study's score sheets failed".into()).into());
    }
    let options = ReleaseOptions {
        version: "1.0.0",
        out: &out.join("releases"),
        previous: None,
        source_date_epoch: release::source_date_epoch()?,
    };
    let release = release::build_release(&raw, &options, &progress::Bars::new())?;
    print_release(&release);
    let verified = datasets::release::verify::verify_release(&release.dir)?;
    println!(
        "{}",
        verified.to_string().lines().last().unwrap_or_default()
    );
    if !verified.passed() {
        return Err(Failed(verified.to_string()).into());
    }
    println!(
        "the raw study is in {}, the release in {}",
        raw.display(),
        release.dir.display()
    );
    Ok(())
}
