//! The shared small release of this binary's tests (`demo::fixtures`).

use datasets::release::ReleaseSummary;
pub use demo::fixtures::{damaged_copy, SharedDir};

pub fn shared_release() -> &'static (SharedDir, ReleaseSummary) {
    demo::fixtures::shared_release(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")))
}
pub mod read;
