//! The shared small release of this binary's tests (`synth::fixtures`).

use datasets::release::ReleaseSummary;
pub use synth::fixtures::{small_release, SharedDir};

pub fn shared_release() -> &'static (SharedDir, ReleaseSummary) {
    synth::fixtures::shared_release(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")))
}
