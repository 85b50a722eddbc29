//! What every fuzz target shares: an allocator that turns a runaway allocation into a
//! crash libFuzzer reports (a small input must never make datagrace reserve gigabytes,
//! and reserved-but-untouched memory never shows in RSS), a way to hand an input to the
//! readers, which take paths, and the study QC and the checks run against.

use ingest::study::Study;

use schema::Convention;
use takes::Take;
use ingest::FileError;

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

/// No single allocation may exceed this, nor all live allocations together.
pub const MAX_ALLOCATION: usize = 256 << 20;
pub const MAX_LIVE: usize = 1 << 30;

pub struct CappedAllocator;

static LIVE: AtomicUsize = AtomicUsize::new(0);

fn refuse(size: usize) -> ! {
    let live = LIVE.load(Ordering::Relaxed);
    let _ = writeln!(
        std::io::stderr(),
        "datagrace-fuzz: allocation of {size} bytes with {live} bytes live exceeds the cap"
    );
    std::process::abort()
}

unsafe impl GlobalAlloc for CappedAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        if layout.size() > MAX_ALLOCATION || live > MAX_LIVE {
            refuse(layout.size());
        }
        System.alloc(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        System.dealloc(ptr, layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let grown = new_size.saturating_sub(layout.size());
        let live = LIVE.fetch_add(grown, Ordering::Relaxed) + grown;
        if new_size > MAX_ALLOCATION || live > MAX_LIVE {
            refuse(new_size);
        }
        LIVE.fetch_sub(layout.size().saturating_sub(new_size), Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: CappedAllocator = CappedAllocator;

/// Writes `data` to a file named `name` in this process's scratch directory and returns
/// its path; the readers recognise some formats by extension.
pub fn as_file(name: &str, data: &[u8]) -> PathBuf {
    thread_local! {
        static DIR: tempfile::TempDir = tempfile::tempdir().expect("a scratch directory");
    }
    let path = DIR.with(|d| d.path().join(name));
    std::fs::write(&path, data).expect("the scratch file is written");
    path
}

/// The DataGRACE study, which QC and the score checks are run against.
pub fn study() -> &'static Study {
    static STUDY: OnceLock<Study> = OnceLock::new();
    STUDY.get_or_init(|| {
        let text = include_str!("../../ingest/recipes/datagrace/study.toml");
        Study::from_toml(text, Path::new("study.toml")).expect("the recipe parses")
    })
}

/// A take target: `data` as a file named `name` either reads as a take, on which QC and
/// the ISB joint angles then run, or is refused with an error.
pub fn take(name: &str, data: &[u8], read: fn(&Path) -> Result<Take, FileError>) {
    if let Ok(take) = read(&as_file(name, data)) {
        let _ = ingest::qc::check_take(&take, study());
        let _ = ingest::angles::take_angles(&take, study(), Convention::Isb);
    }
}
