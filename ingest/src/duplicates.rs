//! The same recording under two users leaks a test user's frames into training. Two checks
//! across a study's takes: identical files (SHA-256 of the bytes), and near-duplicates —
//! one take's joint-angle sequence found inside another's, as when a take is trimmed,
//! copied from a longer one, or re-exported in another length unit (angles do not change
//! with the unit). The fingerprint is the set of hashes of every run of [`WINDOW`]
//! consecutive usable frames, each angle rounded to 0.01°; a take is a near-duplicate of
//! another when at least [`SHARED`] of its runs occur in the other. A re-export at another
//! frame rate resamples the frames and is not found (docs/qc.md).

use crate::angle_series::AngleSeries;
use schema::UserId;
use std::collections::{BTreeMap, BTreeSet};

/// Consecutive frames per run: 0.2 s at 120 Hz.
pub const WINDOW: usize = 24;
/// The share of the shorter take's runs that must occur in the other take.
pub const SHARED: f64 = 0.5;

/// A take as the duplicate checks see it.
#[derive(Debug, Clone)]
pub struct TakePrint {
    pub take_file: String,
    pub user: UserId,
    pub sha256: String,
    /// Hashes of the take's runs of usable frames, ascending and each once (constant runs
    /// left out: a motionless stretch says nothing about where it was recorded).
    pub runs: Vec<u64>,
}

impl TakePrint {
    pub fn new(take_file: &str, user: UserId, sha256: String, series: &AngleSeries) -> TakePrint {
        TakePrint {
            take_file: take_file.to_string(),
            user,
            sha256,
            runs: runs(series),
        }
    }
}

fn runs(series: &AngleSeries) -> Vec<u64> {
    let frames: Vec<[i64; 4]> = series
        .values
        .iter()
        .zip(&series.flags)
        .filter(|(_, f)| f.usable())
        .map(|(v, _)| v.map(|a| (a * 100.0).round() as i64))
        .collect();
    // Each run's hash is a polynomial in its frames' hashes, rolled one frame at a time:
    // one hash per frame rather than one over 24 frames per run.
    let hashes: Vec<u64> = frames.iter().map(frame_hash).collect();
    let drop_weight = (1..WINDOW).fold(1u64, |w, _| w.wrapping_mul(RUN_BASE));
    let (mut rolling, mut repeats) = (0u64, 0usize);
    let mut out = Vec::new();
    for (i, frame) in frames.iter().enumerate() {
        if i >= WINDOW {
            rolling = rolling.wrapping_sub(hashes[i - WINDOW].wrapping_mul(drop_weight));
        }
        rolling = rolling.wrapping_mul(RUN_BASE).wrapping_add(hashes[i]);
        // Frames in a row equal to the one before: a run of one frame repeated is skipped.
        repeats = if i > 0 && frames[i - 1] == *frame {
            repeats + 1
        } else {
            0
        };
        if i + 1 >= WINDOW && repeats < WINDOW - 1 {
            out.push(mix(rolling));
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// An odd multiplier for the runs' polynomial hash (the golden ratio's, as in Fibonacci
/// hashing).
const RUN_BASE: u64 = 0x9e37_79b9_7f4a_7c15;

fn frame_hash(frame: &[i64; 4]) -> u64 {
    frame
        .iter()
        .fold(0x243f_6a88_85a3_08d3, |h, &a| mix(h ^ a as u64))
}

/// SplitMix64's finaliser: every input bit reaches every output bit. Fixed, so that a
/// run hashes alike in every take and on every machine.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Two users' takes that hold the same recording.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedTake {
    pub first: (String, UserId),
    pub second: (String, UserId),
    /// `None` for identical files; otherwise the share of the shorter take's runs found in
    /// the other.
    pub shared: Option<f64>,
}

impl std::fmt::Display for SharedTake {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ((a, u), (b, v)) = (&self.first, &self.second);
        match self.shared {
            None => write!(f, "`{a}` ({u}) and `{b}` ({v}) are the same file (SHA-256)"),
            Some(share) => write!(
                f,
                "`{a}` ({u}) and `{b}` ({v}) hold the same recording: {:.0} % of the shorter \
                 take's {WINDOW}-frame runs of joint angles occur in the other (trimmed, \
                 copied or re-exported)",
                share * 100.0
            ),
        }
    }
}

/// Every pair of takes of different users that are the same file or hold the same
/// recording, in the takes' order.
pub fn shared_takes(takes: &[TakePrint]) -> Vec<SharedTake> {
    // (run, take) sorted by run: takes sharing a run sit side by side.
    let mut runs: Vec<(u64, usize)> = takes
        .iter()
        .enumerate()
        .flat_map(|(i, t)| t.runs.iter().map(move |r| (*r, i)))
        .collect();
    runs.sort_unstable();
    let mut common: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for holders in runs.chunk_by(|a, b| a.0 == b.0).filter(|h| h.len() > 1) {
        for (k, &(_, i)) in holders.iter().enumerate() {
            for &(_, j) in &holders[k + 1..] {
                *common.entry((i, j)).or_default() += 1;
            }
        }
    }
    // Only pairs that share a run or a file can be reported: comparing every pair would
    // cost users².
    let mut candidates: BTreeSet<(usize, usize)> =
        common.keys().copied().filter(|(i, j)| i < j).collect();
    let mut by_digest: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, t) in takes.iter().enumerate() {
        by_digest.entry(t.sha256.as_str()).or_default().push(i);
    }
    for same in by_digest.values() {
        for (k, &i) in same.iter().enumerate() {
            candidates.extend(same[k + 1..].iter().map(|&j| (i, j)));
        }
    }
    let mut out = Vec::new();
    for (i, j) in candidates {
        let (a, b) = (&takes[i], &takes[j]);
        if a.user == b.user {
            continue;
        }
        let shorter = a.runs.len().min(b.runs.len());
        let share = common
            .get(&(i, j))
            .map_or(0.0, |n| *n as f64 / shorter.max(1) as f64);
        let shared = if a.sha256 == b.sha256 {
            None
        } else if share >= SHARED {
            Some(share)
        } else {
            continue;
        };
        out.push(SharedTake {
            first: (a.take_file.clone(), a.user.clone()),
            second: (b.take_file.clone(), b.user.clone()),
            shared,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle_series::FrameFlags;
    use schema::Convention;
    use schema::{ConditionId, ParticipantId};

    fn user(p: &str) -> UserId {
        UserId {
            participant: ParticipantId(p.into()),
            condition: ConditionId("C1".into()),
        }
    }

    /// A wandering arm: `frames` frames from `start` of one fixed trajectory.
    fn series(start: usize, frames: usize, seed: f64) -> AngleSeries {
        let values: Vec<[f64; 4]> = (start..start + frames)
            .map(|k| {
                let t = k as f64 / 120.0;
                [
                    40.0 * (t * seed).sin(),
                    60.0 + 30.0 * (t * 0.7 * seed).cos(),
                    10.0 * (t * 1.3).sin(),
                    90.0 + 20.0 * (t * 0.9 + seed).sin(),
                ]
            })
            .collect();
        AngleSeries {
            convention: Convention::Isb,
            frames: (0..frames as i64).collect(),
            times: (0..frames).map(|k| k as f64 / 120.0).collect(),
            flags: vec![FrameFlags::default(); values.len()],
            values,
        }
    }

    fn print(file: &str, p: &str, sha: &str, s: &AngleSeries) -> TakePrint {
        TakePrint::new(file, user(p), sha.into(), s)
    }

    #[test]
    fn the_same_file_under_two_users_is_found_by_digest() {
        let s = series(0, 600, 1.0);
        let found = shared_takes(&[
            print("a.csv", "P01", "x", &s),
            print("b.csv", "P02", "x", &s),
        ]);
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].shared, None);
        assert!(found[0].to_string().contains("same file"), "{}", found[0]);
    }

    #[test]
    fn each_run_hashes_as_the_polynomial_of_its_frames_and_a_still_run_is_left_out() {
        let mut s = series(0, 300, 1.0);
        // 40 identical frames: 17 runs of one frame repeated, none of them kept.
        for k in 100..140 {
            s.values[k] = s.values[100];
        }
        let frames: Vec<[i64; 4]> = s
            .values
            .iter()
            .map(|v| v.map(|a| (a * 100.0).round() as i64))
            .collect();
        let want: BTreeSet<u64> = frames
            .windows(WINDOW)
            .filter(|w| w.iter().any(|f| *f != w[0]))
            .map(|w| {
                mix(w.iter().fold(0u64, |h, f| {
                    h.wrapping_mul(RUN_BASE).wrapping_add(frame_hash(f))
                }))
            })
            .collect();
        assert_eq!(want.len(), 300 - WINDOW + 1 - 17);
        assert_eq!(runs(&s), want.into_iter().collect::<Vec<_>>());
    }

    #[test]
    fn a_trimmed_copy_is_found_and_other_recordings_are_not() {
        let whole = series(0, 1200, 1.0);
        let trimmed = series(300, 600, 1.0);
        let other = series(0, 1200, 1.37);
        let found = shared_takes(&[
            print("a.csv", "P01", "x", &whole),
            print("b.csv", "P02", "y", &trimmed),
            print("c.csv", "P03", "z", &other),
        ]);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].second.0, "b.csv");
        assert!(found[0].shared.unwrap() > 0.95);
    }
}
