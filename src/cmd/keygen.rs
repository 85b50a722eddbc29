//! `datagrace keygen --public datagrace.pub --secret datagrace.key`: a minisign key pair
//! for signing releases (the same files `minisign -G` writes).

use super::sign::PASSWORD_VAR;
use super::Outcome;
use datasets::release::signing::generate_keys;
use std::path::PathBuf;

/// Make a minisign key pair to sign releases with. The secret key is protected by a
/// password (from DATAGRACE_KEY_PASSWORD, or asked twice on the terminal) unless
/// --no-password; it is written readable by its owner only. Neither file is overwritten.
#[derive(clap::Args)]
pub struct Args {
    /// Where the public key goes: give it to those who verify (`verify --trusted-key`).
    #[arg(long, value_name = "FILE")]
    public: PathBuf,
    /// Where the secret key goes: keep it with whoever signs releases.
    #[arg(long, value_name = "FILE")]
    secret: PathBuf,
    /// Leave the secret key unprotected (as `minisign -G -W`), e.g. for a CI secret store
    /// that protects it already.
    #[arg(long)]
    no_password: bool,
}

pub fn run(a: Args) -> Outcome {
    let password = if a.no_password {
        None
    } else {
        Some(match std::env::var(PASSWORD_VAR) {
            Ok(p) => p,
            Err(_) => ask_twice()?,
        })
    };
    let id = generate_keys(&a.public, &a.secret, password)?;
    println!(
        "wrote {} and {}: key {id}",
        a.public.display(),
        a.secret.display()
    );
    Ok(())
}

fn ask_twice() -> Result<String, super::Failure> {
    let ask = |prompt: &str| {
        rpassword::prompt_password(prompt).map_err(|e| {
            super::Failure::Usage(format!(
                "no terminal to ask for the secret key's password ({e}): set {PASSWORD_VAR}, \
                 or give --no-password"
            ))
        })
    };
    let first = ask("Password for the secret key: ")?;
    if first != ask("The same password again: ")? {
        return Err(super::Failure::Usage("the two passwords differ".into()));
    }
    Ok(first)
}
