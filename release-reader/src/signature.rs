//! A release's signature: `manifest.json.minisig`, a minisign signature (Ed25519 over the
//! BLAKE2b-512 of manifest.json) by a key the consumer trusts. The manifest covers every
//! other file by SHA-256 and size, so a signature over it is one over the release. The
//! signature is the one file a release may hold beside those its manifest lists.
//! Parsing and checking are minisign-verify's (the reference implementation's author's
//! verifier, no dependencies of its own); datagrace adds the file's limits, the keys and
//! the trusted comment's claims.

use crate::problem::{Problem, ProblemKind};
use crate::{files, ReaderError};
use minisign_verify::{Error as MinisignError, PublicKey, Signature};
use schema::manifest::{Manifest, MANIFEST, SIGNATURE};
use serde::Serialize;
use std::path::Path;

/// A minisign signature file is about 300 bytes; anything past this is not one.
pub const SIGNATURE_MAX_BYTES: u64 = 4096;
/// A file of trusted public keys: a few lines per key.
const KEYS_MAX_BYTES: u64 = 1 << 20;

/// What a release's signature was found to be.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum SignatureStatus {
    /// No manifest.json.minisig.
    Unsigned,
    /// Signed, and no key was given to check it with.
    NotChecked,
    /// Made by the trusted key `key_id` over this manifest.json.
    Verified {
        key_id: String,
        trusted_comment: String,
    },
    /// Checked and refused: the problem says why.
    Refused,
}

impl std::fmt::Display for SignatureStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SignatureStatus::Unsigned => write!(f, "unsigned"),
            SignatureStatus::NotChecked => write!(f, "signed, not checked (no --trusted-key)"),
            SignatureStatus::Verified { key_id, .. } => {
                write!(f, "signed by trusted key {key_id}, verified")
            }
            SignatureStatus::Refused => write!(f, "refused"),
        }
    }
}

/// A trusted minisign public key and where it was read.
#[derive(Debug, Clone)]
pub struct TrustedKey {
    pub source: String,
    pub key_id: String,
    key: PublicKey,
}

/// The public keys a consumer trusts (several while a key is rotated).
#[derive(Debug, Clone, Default)]
pub struct TrustedKeys(pub Vec<TrustedKey>);

impl TrustedKeys {
    /// Each of `keys`: a minisign public key file (`minisign -G`'s or `datagrace keygen`'s
    /// .pub) or the key itself as its base64 line (`minisign -P`).
    pub fn from_keys(keys: &[String]) -> Result<TrustedKeys, ReaderError> {
        let mut out = Vec::new();
        for given in keys {
            let path = Path::new(given);
            if path.exists() {
                out.extend(keys_in_file(path)?);
            } else {
                out.push(parse_key(given, given).map_err(|why| {
                    ReaderError::refused(
                        path,
                        format!("neither a public key file nor a minisign public key: {why}"),
                    )
                })?);
            }
        }
        Ok(TrustedKeys(out))
    }

    /// Every key in the file at `path`: minisign .pub files one after another, or one
    /// base64 key per line; blank lines, `#` lines and `untrusted comment:` lines skipped.
    pub fn from_file(path: &Path) -> Result<TrustedKeys, ReaderError> {
        keys_in_file(path).map(TrustedKeys)
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn extend(&mut self, other: TrustedKeys) {
        self.0.extend(other.0);
    }

    fn ids(&self) -> String {
        let ids: Vec<&str> = self.0.iter().map(|k| k.key_id.as_str()).collect();
        ids.join(", ")
    }
}

fn keys_in_file(path: &Path) -> Result<Vec<TrustedKey>, ReaderError> {
    let (file, bytes) = files::open_regular(path)?;
    if bytes > KEYS_MAX_BYTES {
        return Err(ReaderError::refused(
            path,
            format!("is {bytes} bytes: not a file of public keys"),
        ));
    }
    let mut text = String::new();
    std::io::Read::read_to_string(&mut std::io::Read::take(file, KEYS_MAX_BYTES), &mut text)
        .map_err(|e| ReaderError::io(path, e))?;
    let mut keys = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("untrusted comment:") {
            continue;
        }
        let source = format!("{}:{}", path.display(), k + 1);
        keys.push(parse_key(line, &source).map_err(|why| {
            let line = schema::error::Location::Line(k as u64 + 1);
            ReaderError::invalid(path, line, format!("not a minisign public key: {why}"))
        })?);
    }
    if keys.is_empty() {
        return Err(ReaderError::refused(path, "holds no public key"));
    }
    Ok(keys)
}

fn parse_key(base64: &str, source: &str) -> Result<TrustedKey, String> {
    let key = PublicKey::from_base64(base64.trim()).map_err(|e| e.to_string())?;
    Ok(TrustedKey {
        source: source.to_string(),
        key_id: key_id_of(base64.trim()).ok_or("no key id")?,
        key,
    })
}

/// The key id minisign prints (16 hex digits, most significant first): bytes 2..10 of
/// the decoded key, little-endian.
fn key_id_of(base64: &str) -> Option<String> {
    let bytes = decode_base64(base64)?;
    key_id_hex(bytes.get(2..10)?)
}

fn key_id_hex(le: &[u8]) -> Option<String> {
    let id: [u8; 8] = le.try_into().ok()?;
    Some(format!("{:016X}", u64::from_le_bytes(id)))
}

fn decode_base64(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let text = text.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    for chunk in text.chunks(4) {
        let mut acc = 0u32;
        for &c in chunk {
            acc = (acc << 6) | value(c)?;
        }
        acc <<= 6 * (4 - chunk.len() as u32);
        let bytes = acc.to_be_bytes();
        out.extend_from_slice(&bytes[1..chunk.len()]);
    }
    Some(out)
}

/// The signature file's text, within its limits: a regular file (never a symlink or a
/// FIFO), at most [`SIGNATURE_MAX_BYTES`], UTF-8.
fn read_signature(dir: &Path) -> Result<Option<String>, Problem> {
    let problem = |m: String| Problem::new(SIGNATURE, ProblemKind::Signature, m);
    match std::fs::symlink_metadata(dir.join(SIGNATURE)) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        _ => {}
    }
    files::read_text(dir, SIGNATURE, SIGNATURE_MAX_BYTES)
        .map(Some)
        .map_err(|e| problem(format!("cannot be read as a signature: {e}")))
}

/// The trusted comment datagrace signs with: what the signature vouches for, readable by
/// `minisign -V`.
pub fn trusted_comment(manifest: &Manifest, manifest_sha256: &str) -> String {
    format!(
        "datagrace release {} {} manifest.json sha256 {manifest_sha256}",
        manifest.dataset_id, manifest.version
    )
}

/// Checks the signature of the release at `dir` against `keys`: made by one of them,
/// over `manifest_text` (manifest.json as verified), and, when its trusted comment is
/// datagrace's, naming this release. Without keys, only notes whether it is signed.
pub fn check_signature(
    dir: &Path,
    manifest: Option<&Manifest>,
    manifest_text: &str,
    keys: &TrustedKeys,
) -> (SignatureStatus, Option<Problem>) {
    let problem = |m: String| Some(Problem::new(SIGNATURE, ProblemKind::Signature, m));
    let text = match read_signature(dir) {
        Err(p) => return (SignatureStatus::Refused, Some(p)),
        Ok(None) if keys.is_empty() => return (SignatureStatus::Unsigned, None),
        Ok(None) => {
            let m = format!(
                "missing: the release is not signed, and verify was asked for a signature by \
                 a trusted key ({}); get the signature from the publisher, or a release that has one",
                keys.ids()
            );
            return (SignatureStatus::Refused, problem(m));
        }
        Ok(Some(_)) if keys.is_empty() => return (SignatureStatus::NotChecked, None),
        Ok(Some(text)) => text,
    };
    let signature = match Signature::decode(&text) {
        Ok(s) => s,
        Err(e) => {
            let m =
                format!("not a minisign signature ({e}): sign the release again (datagrace sign)");
            return (SignatureStatus::Refused, problem(m));
        }
    };
    let mut last = None;
    for key in &keys.0 {
        match key.key.verify(manifest_text.as_bytes(), &signature, false) {
            Ok(()) => {
                return match lie(&signature, manifest, manifest_text) {
                    Some(m) => (SignatureStatus::Refused, problem(m)),
                    None => (
                        SignatureStatus::Verified {
                            key_id: key.key_id.clone(),
                            trusted_comment: signature.trusted_comment().to_string(),
                        },
                        None,
                    ),
                };
            }
            Err(MinisignError::UnexpectedKeyId) => {}
            Err(e) => last = Some((key, e)),
        }
    }
    let m = match last {
        Some((key, MinisignError::UnexpectedAlgorithm | MinisignError::UnsupportedAlgorithm)) => {
            format!(
                "made with an algorithm datagrace does not accept (key {}): only prehashed \
                 Ed25519 (minisign's default) is; sign again with minisign ≥ 0.8 or datagrace sign",
                key.key_id
            )
        }
        Some((key, _)) => format!(
            "does not match manifest.json (checked with trusted key {}): the manifest was \
             changed after it was signed, or the signature is another release's; fetch the \
             release again",
            key.key_id
        ),
        None => format!(
            "made by key {}, which is none of the trusted keys ({}): the release was not signed \
             by whom you trust; if the publisher rotated keys, add the new public key",
            signature_key_id(&text).unwrap_or_else(|| "?".into()),
            keys.ids()
        ),
    };
    (SignatureStatus::Refused, problem(m))
}

/// The key id a signature names (its second line, bytes 2..10).
fn signature_key_id(text: &str) -> Option<String> {
    let line = text.lines().nth(1)?;
    key_id_hex(decode_base64(line.trim())?.get(2..10)?)
}

/// When the trusted comment is datagrace's, what it claims that is not this release.
fn lie(signature: &Signature, manifest: Option<&Manifest>, manifest_text: &str) -> Option<String> {
    let comment = signature.trusted_comment();
    let claims = comment.strip_prefix("trusted comment: ").unwrap_or(comment);
    if !claims.starts_with("datagrace release ") {
        return None;
    }
    let manifest = manifest?;
    let expected = trusted_comment(manifest, &schema::digest::text_sha256(manifest_text));
    (claims != expected).then(|| {
        format!(
            "its trusted comment says `{claims}`, but {MANIFEST} is `{expected}`: a signature \
             that lies about the release it is for is refused"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A public key `datagrace keygen` wrote; minisign's own comment names its id.
    const PUBLIC: &str = "untrusted comment: minisign public key: 1596F22AE8693C11\n\
                          RWQRPGnoKvKWFadV7D2uQavXQpB+qTOwyL24apmeIICkziWT192x3IvW\n";

    #[test]
    fn a_keys_id_is_the_one_minisign_prints() {
        let line = PUBLIC.lines().nth(1).unwrap();
        let keys = TrustedKeys::from_keys(&[line.to_string()]).unwrap();
        assert_eq!(keys.0[0].key_id, "1596F22AE8693C11");
    }

    #[test]
    fn a_keys_file_skips_comments_and_names_a_bad_line() {
        let dir = tempfile_dir();
        let path = dir.join("trusted.pub");
        std::fs::write(&path, format!("# the lab's keys\n\n{PUBLIC}")).unwrap();
        let keys = TrustedKeys::from_file(&path).unwrap();
        assert_eq!(keys.0.len(), 1);
        std::fs::write(&path, format!("{PUBLIC}RWQnot-a-key\n")).unwrap();
        let e = TrustedKeys::from_file(&path).unwrap_err().to_string();
        assert!(e.contains("line 3: not a minisign public key"), "{e}");
        std::fs::write(&path, "# nothing\n").unwrap();
        let e = TrustedKeys::from_file(&path).unwrap_err().to_string();
        assert!(e.contains("holds no public key"), "{e}");
    }

    fn tempfile_dir() -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("datagrace-keys-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }
}
