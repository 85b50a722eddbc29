//! Signing a release: `manifest.json.minisig`, a minisign signature of manifest.json
//! (which covers every other file by SHA-256 and size) with a trusted comment naming the
//! dataset, the version and the manifest's SHA-256. Keys are minisign's own, so a key
//! made by `minisign -G` signs here and `minisign -Vm manifest.json` checks what is signed
//! here. The format and the cryptography are the `minisign` crate's (Ed25519, scrypt for
//! password-protected secret keys); `release_reader::signature` checks signatures.

use super::refuse;
use crate::DatasetsError;
use minisign::{KeyPair, SecretKey, SecretKeyBox};
use release_reader::signature::trusted_comment;
use schema::digest::text_sha256;
use schema::manifest::{Manifest, MANIFEST, SIGNATURE};
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};

/// A secret key read and, when password-protected, opened.
pub struct SigningKey {
    key: SecretKey,
    pub path: PathBuf,
    /// The key id minisign prints: 16 hex digits.
    pub key_id: String,
}

fn key_id(keynum: &[u8]) -> String {
    let mut le = [0u8; 8];
    le.copy_from_slice(&keynum[..8]);
    format!("{:016X}", u64::from_le_bytes(le))
}

fn minisign_error(path: &Path, what: &str, e: impl std::fmt::Display) -> DatasetsError {
    refuse(path, format!("{what}: {e}"))
}

impl SigningKey {
    /// The minisign secret key at `path`. A password-protected key is opened with
    /// `password()`'s answer (`None`: minisign asks on the terminal).
    pub fn load(
        path: &Path,
        password: impl FnOnce() -> Option<String>,
    ) -> Result<SigningKey, DatasetsError> {
        let text = std::fs::read_to_string(path).map_err(|e| DatasetsError::io(path, e))?;
        let not_a_key = |e| minisign_error(path, "not a minisign secret key", e);
        let boxed = || SecretKeyBox::from_string(&text).map_err(not_a_key);
        let key = match SecretKey::from_unencrypted_box(boxed()?) {
            Ok(key) => key,
            Err(unprotected) => match SecretKey::from_box(boxed()?, password()) {
                Ok(key) => key,
                // Not encrypted, yet not readable unencrypted: an unprotected key as
                // minisign 0.11 writes it (`-G -W`), whose checksum the minisign crate
                // does not accept.
                Err(e) if e.to_string().contains("not encrypted") => {
                    return Err(minisign_error(
                        path,
                        "an unprotected secret key the minisign crate cannot read (as `minisign \
                         -G -W` writes them); protect it with a password (`minisign -C`), or make \
                         one with `datagrace keygen`",
                        unprotected,
                    ))
                }
                Err(e) => {
                    return Err(minisign_error(
                        path,
                        "cannot be opened (a wrong password, or no terminal to ask for one: set \
                         DATAGRACE_KEY_PASSWORD)",
                        e,
                    ))
                }
            },
        };
        Ok(SigningKey {
            key_id: key_id(key.keynum()),
            key,
            path: path.to_path_buf(),
        })
    }
}

/// Signs the release at `dir` (its manifest.json as it is): writes manifest.json.minisig.
/// An existing signature is replaced only with `replace` (a key rotated).
pub fn sign_release(dir: &Path, key: &SigningKey, replace: bool) -> Result<PathBuf, DatasetsError> {
    let out = dir.join(SIGNATURE);
    if !replace && std::fs::symlink_metadata(&out).is_ok() {
        return Err(refuse(
            &out,
            "the release is signed already; give --force to replace the signature (a rotated key)",
        ));
    }
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|e| DatasetsError::io(&path, e))?;
    let manifest: Manifest = serde_json::from_str(&text)
        .map_err(|e| refuse(&path, format!("not a datagrace manifest: {e}")))?;
    let comment = trusted_comment(&manifest, &text_sha256(&text));
    let untrusted = format!("signature from datagrace secret key {}", key.key_id);
    let signature = minisign::sign(
        None,
        &key.key,
        Cursor::new(text.as_bytes()),
        Some(&comment),
        Some(&untrusted),
    )
    .map_err(|e| minisign_error(&key.path, "cannot sign with this key", e))?;
    schema::output::write_atomically(&out, |w| w.write_all(signature.to_string().as_bytes()))?;
    Ok(out)
}

/// A new minisign key pair: the public key at `public`, the secret key at `secret`
/// (owner-readable only), encrypted with `password` unless it is `None` (an unprotected
/// key, as `minisign -G -W`). Neither file may exist. Returns the key id.
pub fn generate_keys(
    public: &Path,
    secret: &Path,
    password: Option<String>,
) -> Result<String, DatasetsError> {
    for path in [public, secret] {
        if std::fs::symlink_metadata(path).is_ok() {
            return Err(refuse(
                path,
                "exists; a key is never overwritten — choose another path",
            ));
        }
    }
    let generated = match password {
        Some(p) => KeyPair::generate_encrypted_keypair(Some(p)),
        None => KeyPair::generate_unencrypted_keypair(),
    };
    let KeyPair { pk, sk } = generated.map_err(|e| minisign_error(secret, "no key pair", e))?;
    let id = key_id(sk.keynum());
    let boxes = pk
        .to_box()
        .and_then(|p| Ok((p, sk.to_box(Some(&format!("datagrace secret key {id}")))?)))
        .map_err(|e| minisign_error(secret, "no key pair", e))?;
    write_private(secret, boxes.1.to_string().as_bytes())?;
    schema::output::write_atomically(public, |w| w.write_all(boxes.0.to_string().as_bytes()))?;
    Ok(id)
}

fn write_private(path: &Path, bytes: &[u8]) -> Result<(), DatasetsError> {
    use std::os::unix::fs::OpenOptionsExt;
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .map_err(|e| DatasetsError::io(path, e))?;
    file.write_all(bytes)
        .and_then(|()| file.sync_all())
        .map_err(|e| DatasetsError::io(path, e))
}
