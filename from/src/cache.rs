//! The SVM's kernel-column cache: full columns, least recently used evicted, bounded in
//! bytes as libsvm's `Cache` is. The columns live in one slab of slots allocated once and
//! left untouched until a column is written into a slot, so a column costs its kernel
//! values and nothing else: no allocation, no zeroing, and (on Linux, where the slab asks
//! for transparent huge pages) one page fault per 2 MiB instead of one per 4 KiB — on a
//! 15 k-frame fit, allocating and zeroing each column took a third of the time.

use crate::kernel::KernelColumns;
use crate::svm::Point;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::mem::MaybeUninit;

/// Where a column is held.
#[derive(Clone, Copy)]
pub struct Slot(usize);

pub struct ColumnCache {
    kernel: KernelColumns,
    /// `slots × len` kernel values; slot `s` is initialised once `column_in[s]` is some.
    slab: Box<[MaybeUninit<f32>]>,
    /// The slot holding each column.
    slot_of: Vec<Option<usize>>,
    /// The column each slot holds, and when it was last used.
    column_in: Vec<Option<(usize, u64)>>,
    /// Held slots by last use, oldest first: eviction without a scan.
    recency: BTreeMap<u64, usize>,
    /// Slots never written yet, the next one first.
    fresh: usize,
    clock: u64,
    pub peak_bytes: usize,
}

impl ColumnCache {
    pub fn new(x: &[Point], gamma: f64, cache_mb: f64) -> Self {
        let len = x.len();
        let column_bytes = 4 * len;
        // At least two columns: each SMO step needs the pair. More than `len` cannot be asked.
        let slots = ((cache_mb * 1048576.0) as usize / column_bytes.max(1))
            .max(2)
            .min(len.max(2));
        let slab = Box::new_uninit_slice(slots * len);
        schema::memory::advise_huge_pages(&slab);
        ColumnCache {
            kernel: KernelColumns::new(x, gamma),
            slab,
            slot_of: vec![None; len],
            column_in: vec![None; slots],
            recency: BTreeMap::new(),
            fresh: 0,
            clock: 0,
            peak_bytes: 0,
        }
    }

    fn len(&self) -> usize {
        self.slot_of.len()
    }

    /// Column `i`, computed if it is not held.
    pub fn get(&mut self, i: usize) -> Slot {
        if let Some(s) = self.slot_of[i] {
            self.touch(s);
            return Slot(s);
        }
        let s = self.take_slot(i);
        let len = self.len();
        self.kernel
            .fill_column(i, &mut self.slab[s * len..(s + 1) * len]);
        Slot(s)
    }

    /// The kernel values of a held column.
    pub fn column(&self, Slot(s): Slot) -> &[f32] {
        let len = self.len();
        debug_assert!(self.column_in[s].is_some());
        let values = &self.slab[s * len..(s + 1) * len];
        // SAFETY: a `Slot` is only handed out by `get` or `prefetch`, after its values were
        // all written by `fill_column`, and a slot is rewritten whole before reuse.
        unsafe { &*(values as *const [MaybeUninit<f32>] as *const [f32]) }
    }

    /// Computes the columns of `indices` (none of them held, no index twice) on all
    /// threads, each in a slot of its own.
    pub fn prefetch(&mut self, indices: &[usize]) {
        let len = self.len();
        let mut wanted: Vec<(usize, usize)> =
            indices.iter().map(|&i| (self.take_slot(i), i)).collect();
        wanted.sort_unstable();
        let mut wanted = wanted.into_iter().peekable();
        let mut jobs = Vec::with_capacity(indices.len());
        for (s, values) in self.slab.chunks_mut(len.max(1)).enumerate() {
            if let Some(&(_, i)) = wanted.peek().filter(|(ws, _)| *ws == s) {
                jobs.push((i, values));
                wanted.next();
            }
        }
        let kernel = &self.kernel;
        jobs.into_par_iter()
            .for_each(|(i, values)| kernel.fill_column(i, values));
    }

    /// How many columns one `prefetch` may ask for without evicting its own.
    pub fn slots(&self) -> usize {
        self.column_in.len()
    }

    fn touch(&mut self, s: usize) {
        let (_, used) = self.column_in[s].as_mut().expect("a held slot");
        self.recency.remove(used);
        self.clock += 1;
        *used = self.clock;
        self.recency.insert(self.clock, s);
    }

    /// A slot for column `i`: a fresh one while any is left, else the least recently
    /// used one's.
    fn take_slot(&mut self, i: usize) -> usize {
        let s = if self.fresh < self.column_in.len() {
            self.fresh += 1;
            self.fresh - 1
        } else {
            let (_, s) = self
                .recency
                .pop_first()
                .expect("a full cache holds columns");
            let (victim, _) = self.column_in[s].take().expect("a held slot");
            self.slot_of[victim] = None;
            s
        };
        self.clock += 1;
        self.column_in[s] = Some((i, self.clock));
        self.slot_of[i] = Some(s);
        self.recency.insert(self.clock, s);
        self.peak_bytes = self.peak_bytes.max(self.recency.len() * 4 * self.len());
        s
    }
}
