//! An epoch's order: a uniformly random permutation of its draws, made in parallel and the
//! same for any thread count (Sanders' algorithm: every draw goes to a random one of
//! [`BUCKETS`] buckets, each bucket is shuffled on its own, the buckets follow each other).
//! Each fixed-size piece of the input and each bucket has its own generator, forked from
//! one seed the epoch's generator gives.

use rayon::prelude::*;
use schema::rng::Rng;
use std::ops::Range;

/// Buckets of the permutation; at 42 M draws each is 5 MB, shuffled in the cache.
const BUCKETS: usize = 64;
/// Draws one task sends to buckets.
const PIECE: usize = 1 << 20;

/// The `n` items in a uniformly random order, written into `out` (whose allocation an
/// epoch reuses from the last). `items(range)` gives the items at those positions of
/// their first order, which is never held whole: each is made where it lands.
pub fn shuffle_into<T, I>(
    n: usize,
    items: impl Fn(Range<usize>) -> I + Sync,
    rng: &mut Rng,
    out: &mut Vec<T>,
) where
    T: Copy + Send + Sync,
    I: Iterator<Item = T>,
{
    let seed = Rng::new(rng.next_u64());
    let pieces = || {
        (0..n.div_ceil(PIECE))
            .into_par_iter()
            .map(|p| (p, p * PIECE..n.min((p + 1) * PIECE)))
    };
    let bucket_of = |p: usize| {
        let mut rng = seed.fork(p as u64);
        move || rng.below(BUCKETS)
    };
    // Each piece's count per bucket, then where each piece's part of each bucket starts.
    let counts: Vec<[usize; BUCKETS]> = pieces()
        .map(|(p, piece)| {
            let mut next = bucket_of(p);
            let mut counts = [0; BUCKETS];
            piece.for_each(|_| counts[next()] += 1);
            counts
        })
        .collect();
    let mut starts = vec![[0; BUCKETS]; counts.len()];
    let mut bounds = vec![0; BUCKETS + 1];
    let mut at = 0;
    for b in 0..BUCKETS {
        for (p, c) in counts.iter().enumerate() {
            starts[p][b] = at;
            at += c[b];
        }
        bounds[b + 1] = at;
    }
    out.clear();
    let Some(first) = items(0..n.min(1)).next() else {
        return;
    };
    out.resize(n, first);
    let target = Target(out.as_mut_ptr());
    pieces()
        .zip(starts.par_iter_mut())
        .for_each(|((p, piece), next_at)| {
            let mut next = bucket_of(p);
            for item in items(piece) {
                let b = next();
                // SAFETY: the ranges `starts[p][b] .. + counts[p][b]` of all pieces and
                // buckets tile `out` without overlap, and piece p writes only its own.
                unsafe { target.write(next_at[b], item) };
                next_at[b] += 1;
            }
        });
    let mut buckets = Vec::with_capacity(BUCKETS);
    let mut rest = &mut out[..];
    for b in 0..BUCKETS {
        let (bucket, tail) = rest.split_at_mut(bounds[b + 1] - bounds[b]);
        buckets.push(bucket);
        rest = tail;
    }
    buckets
        .into_par_iter()
        .enumerate()
        .for_each(|(b, bucket)| seed.fork((1 << 32) | b as u64).shuffle(bucket));
}

/// `out`'s buffer, written by several tasks at disjoint positions.
#[derive(Clone, Copy)]
struct Target<T>(*mut T);

// SAFETY: the tasks write disjoint positions (see `shuffle_into`).
unsafe impl<T: Send> Send for Target<T> {}
unsafe impl<T: Send> Sync for Target<T> {}

impl<T> Target<T> {
    /// # Safety
    /// `at` is in bounds and no other task writes it.
    unsafe fn write(self, at: usize, item: T) {
        unsafe { self.0.add(at).write(item) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_permutation_the_same_on_any_thread_count_and_near_uniform() {
        let items: Vec<u32> = (0..3 * PIECE as u32 + 17).collect();
        let shuffled = |rng: &mut Rng| {
            let mut out = Vec::new();
            shuffle_into(items.len(), |r| items[r].iter().copied(), rng, &mut out);
            out
        };
        let order = shuffled(&mut Rng::new(5));
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(order, one.install(|| shuffled(&mut Rng::new(5))));
        assert_ne!(order, shuffled(&mut Rng::new(6)));
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, items);
        // Each piece's draws spread over the whole order: their mean position is the middle
        // (its sd is 0.0003 of the length for a piece of 2^20).
        let n = items.len() as f64;
        let mut at = vec![0usize; items.len()];
        order
            .iter()
            .enumerate()
            .for_each(|(i, &v)| at[v as usize] = i);
        for piece in at.chunks_exact(PIECE) {
            let mean = piece.iter().map(|&a| a as f64).sum::<f64>() / piece.len() as f64;
            assert!((mean / n - 0.5).abs() < 0.005, "{}", mean / n);
        }
    }
}
