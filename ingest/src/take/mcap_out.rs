//! Pieces every MCAP datagrace writes shares: JSON timestamps and error conversion.

use std::io;

/// `{sec, nsec}` of seconds from the start of a take.
pub fn time_json(t: f64) -> serde_json::Value {
    let ns = nanoseconds(t);
    serde_json::json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

pub fn nanoseconds(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

pub fn mcap_error(e: mcap::McapError) -> io::Error {
    io::Error::other(e.to_string())
}
