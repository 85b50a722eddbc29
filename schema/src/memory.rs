//! Memory read at random, backed by huge pages: a working set of tens of MB read at
//! random positions (the SVM's kernel columns, GRACE's Θ_union and labels) misses the
//! TLB on every read with 4 KiB pages.

/// Asks Linux to back the whole 2 MiB pages inside `memory` by huge pages. A hint, given
/// before the memory is first written; if it is refused, the pages are ordinary ones.
pub fn advise_huge_pages<T>(memory: &[T]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = memory.as_ptr() as usize;
        let end = start + std::mem::size_of_val(memory);
        let (first, last) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if last > first {
            // SAFETY: the range lies inside `memory`'s allocation, which this process owns;
            // MADV_HUGEPAGE changes how its pages are backed, never their contents.
            unsafe {
                libc::madvise(
                    first as *mut libc::c_void,
                    last - first,
                    libc::MADV_HUGEPAGE,
                );
            }
        }
    }
}

/// An empty vector with room for `len` items, its memory advised as above.
pub fn huge_page_vec<T>(len: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(len);
    advise_huge_pages(v.spare_capacity_mut());
    v
}
