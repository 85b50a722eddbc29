//! `datagrace verify RELEASE`: a release against its manifest, and its leakage proof;
//! optionally pinned to the release a CI job expects, and reported in a CI's own form.

use super::{print_verdict, Failure, Outcome};
use release_reader::ci_report::{github_annotations, junit_xml};
use release_reader::signature::TrustedKeys;
use release_reader::verify::{verify_release, Expected};
use schema::counted;
use schema::version::Version;
use std::path::PathBuf;

/// How the verdict is printed.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Form {
    /// Human text.
    Text,
    /// The report as JSON (the same as --json).
    Json,
    /// GitHub Actions annotations: `::error file=…::…` per problem.
    Github,
    /// A JUnit XML report written to --out (one test case per file); text on stdout.
    Junit,
}

/// Check a release against its manifest: hashes, sizes, rows, schemas, no extra files,
/// that its splits do not leak, and optionally that it is the release a job pins or that
/// a trusted key signed it.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory (holds manifest.json and SHA256SUMS).
    release: PathBuf,
    /// Print the report as JSON.
    #[arg(long, conflicts_with = "format")]
    json: bool,
    /// Report form: text, json, github (annotations) or junit (XML to --out).
    #[arg(long, value_enum, default_value = "text")]
    format: Form,
    /// The JUnit XML file of --format junit.
    #[arg(long, required_if_eq("format", "junit"))]
    out: Option<PathBuf>,
    /// Fail unless the release is this version (X.Y.Z).
    #[arg(long, value_name = "X.Y.Z")]
    expect_version: Option<Version>,
    /// Fail unless manifest.json has this SHA-256 (as `release` and `info` print it).
    #[arg(long, value_name = "SHA256")]
    expect_manifest: Option<String>,
    /// Fail unless manifest.json.minisig is a signature of this release by this key: a
    /// minisign public key file (.pub) or the key's base64 line. Repeat it to trust
    /// several keys (while one is rotated).
    #[arg(long = "trusted-key", value_name = "PUB")]
    trusted_key: Vec<String>,
    /// As --trusted-key, for every key in FILE (.pub files one after another, or one
    /// base64 key per line; `#` lines are comments).
    #[arg(long = "trusted-keys", value_name = "FILE")]
    trusted_keys: Option<PathBuf>,
}

pub fn run(a: Args) -> Outcome {
    if let Some(sha) = a.expect_manifest.as_deref() {
        if sha.len() != 64 || !sha.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(Failure::Usage(format!(
                "--expect-manifest `{sha}` is not a SHA-256 (64 hex digits); `datagrace info` \
                 prints the release's"
            )));
        }
    }
    let mut keys = TrustedKeys::from_keys(&a.trusted_key)?;
    if let Some(file) = &a.trusted_keys {
        keys.extend(TrustedKeys::from_file(file)?);
    }
    let mut report = verify_release(&a.release)?;
    report.expect(&Expected {
        version: a.expect_version.map(|v| v.to_string()),
        manifest_sha256: a.expect_manifest.map(|s| s.to_ascii_lowercase()),
    });
    if !keys.is_empty() {
        report.check_signature(&a.release, &keys);
    }
    let summary = || {
        format!(
            "{}: {}",
            a.release.display(),
            counted(report.problems.len(), "problem")
        )
    };
    let form = if a.json { Form::Json } else { a.format };
    match form {
        Form::Text => print_verdict(&report, false, report.passed(), summary),
        Form::Json => print_verdict(&report, true, report.passed(), summary),
        Form::Github => {
            print!("{}", github_annotations(&report));
            if report.passed() {
                Ok(())
            } else {
                Err(Failure::found(summary()))
            }
        }
        Form::Junit => {
            let out = a
                .out
                .as_deref()
                .expect("clap requires --out with --format junit");
            schema::output::write_atomically(out, |w| {
                std::io::Write::write_all(w, junit_xml(&report).as_bytes())
            })?;
            print_verdict(&report, false, report.passed(), summary)
        }
    }
}
