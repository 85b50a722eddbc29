//! The shared small release of this binary's tests (`demo::fixtures`).

use datasets::release::ReleaseSummary;
pub use demo::fixtures::{small_release, SharedDir};

pub fn shared_release() -> &'static (SharedDir, ReleaseSummary) {
    demo::fixtures::shared_release(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")))
}
/// The exported-table readers of exports' tests, shared.
#[path = "../../../../exports/tests/it/common/read.rs"]
pub mod read;
