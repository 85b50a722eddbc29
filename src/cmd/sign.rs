//! `datagrace sign RELEASE --key SECRET_KEY`: manifest.json.minisig, a minisign signature
//! of the release by the lab's key, which `verify --trusted-key` and `minisign -Vm` check.

use super::{Failure, Outcome};
use datasets::release::signing::{sign_release, SigningKey};
use release_reader::verify::verify_release;
use std::path::{Path, PathBuf};

/// The environment variable a password-protected secret key's password is read from (CI);
/// without it, the password is asked on the terminal.
pub const PASSWORD_VAR: &str = "DATAGRACE_KEY_PASSWORD";

/// Sign a release: write manifest.json.minisig, a minisign signature of manifest.json
/// (which covers every other file) with a trusted comment naming the dataset, version and
/// manifest SHA-256. The release must verify first; its bytes are not changed.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory.
    release: PathBuf,
    /// The minisign secret key (`datagrace keygen` or `minisign -G`). A password-protected
    /// key's password is read from DATAGRACE_KEY_PASSWORD, or asked on the terminal.
    #[arg(long, value_name = "SECRET_KEY")]
    key: PathBuf,
    /// Replace an existing signature (after a key rotation).
    #[arg(long)]
    force: bool,
}

/// The secret key at `path`, opened with DATAGRACE_KEY_PASSWORD when it is protected.
pub fn load_key(path: &Path) -> Result<SigningKey, Failure> {
    Ok(SigningKey::load(path, || std::env::var(PASSWORD_VAR).ok())?)
}

pub fn run(a: Args) -> Outcome {
    let key = load_key(&a.key)?;
    let report = verify_release(&a.release)?;
    if !report.passed() {
        return Err(Failure::found(format!(
            "{}: does not verify ({} problem(s), first: {}); a damaged release is never signed",
            a.release.display(),
            report.problems.len(),
            report.problems[0]
        )));
    }
    let out = sign_release(&a.release, &key, a.force)?;
    println!("wrote {}: signed by key {}", out.display(), key.key_id);
    Ok(())
}
