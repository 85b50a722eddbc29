//! A release's signature (manifest.json.minisig) checked against a fixed manifest and a
//! trusted key, and the same bytes read as a file of trusted keys: each accepted or
//! refused with a problem, never a panic.
#![no_main]

use datagrace_fuzz::as_file;
use release_reader::signature::{check_signature, TrustedKeys};
use std::sync::OnceLock;

const MANIFEST: &str = "{\"dataset_id\": \"fuzz\", \"version\": \"1.0.0\"}\n";
/// A minisign public key (its base64 line), trusted by the check.
const KEY: &str = "RWQRPGnoKvKWFadV7D2uQavXQpB+qTOwyL24apmeIICkziWT192x3IvW";

fn trusted() -> &'static TrustedKeys {
    static KEYS: OnceLock<TrustedKeys> = OnceLock::new();
    KEYS.get_or_init(|| TrustedKeys::from_keys(&[KEY.to_string()]).expect("a valid key"))
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let signature = as_file("manifest.json.minisig", data);
    let dir = signature.parent().expect("a scratch directory");
    let _ = check_signature(dir, None, MANIFEST, trusted());
    let _ = TrustedKeys::from_file(&as_file("trusted.pub", data));
});
