//! Defects a real capture has, planned per take and recorded in truth/defects.csv so QC
//! can be scored against them: occlusion gaps (empty cells), a marker swap (two labels
//! exchanged for a while), skin slippage (a marker drifting on its bone and back), and
//! dropped frames (rows missing from the export).

use super::body::MarkerPlacement;
use nalgebra::Vector3;
use schema::rng::Rng;
use schema::Bone;

/// Frame ranges are inclusive capture-frame indices.
#[derive(Debug, Clone, PartialEq)]
pub enum Defect {
    Gap {
        marker: usize,
        first: u32,
        last: u32,
    },
    Swap {
        a: usize,
        b: usize,
        first: u32,
        last: u32,
    },
    Slippage {
        marker: usize,
        first: u32,
        last: u32,
        peak_mm: Vector3<f64>,
    },
    DroppedFrame {
        frame: u32,
    },
}

#[derive(Debug, Clone, Default)]
pub struct DefectPlan {
    /// Per marker, sorted disjoint gaps.
    gaps: Vec<Vec<(u32, u32)>>,
    swap: Option<(usize, usize, u32, u32)>,
    slip: Option<(usize, u32, u32, Vector3<f64>)>,
    dropped: Vec<u32>,
}

/// Longest occlusion the generator makes: long enough to warn, short enough that the
/// skeleton solve bridges it (DataGRACE's study.toml refuses required-marker gaps over 2 s).
const MAX_GAP_S: f64 = 1.5;

/// Measurement noise of a labelled marker, mm (per axis, Gaussian).
pub const MARKER_NOISE_MM: f64 = 0.5;

fn is_distal(bone: Bone) -> bool {
    matches!(bone, Bone::LFArm | Bone::RFArm | Bone::LHand | Bone::RHand)
}

/// Gap length in frames; no gap is longer than 2.5 % of the take.
fn gap_length(rng: &mut Rng, rate: f64, frames: u32) -> u32 {
    let r = rng.unit();
    let length = if r < 0.7 {
        rng.uniform(1.0, 12.0)
    } else if r < 0.95 {
        rng.uniform(13.0, 60.0)
    } else {
        rng.uniform(61.0, MAX_GAP_S * rate)
    };
    (length as u32).clamp(1, (frames / 40).max(1))
}

impl DefectPlan {
    pub fn draw(markers: &[MarkerPlacement], frames: u32, rate: f64, rng: &mut Rng) -> DefectPlan {
        let gaps = markers
            .iter()
            .map(|m| {
                let mean =
                    if is_distal(m.bone) { 4.0 } else { 1.5 } * frames as f64 / (60.0 * rate);
                let mut gaps: Vec<(u32, u32)> = (0..rng.poisson(mean))
                    .map(|_| {
                        let first = rng.below(frames as usize) as u32;
                        (
                            first,
                            (first + gap_length(rng, rate, frames) - 1).min(frames - 1),
                        )
                    })
                    .collect();
                gaps.sort();
                merge(gaps)
            })
            .collect();
        let swap = rng
            .chance(0.4)
            .then(|| swap_pair(markers, rng))
            .flatten()
            .map(|(a, b)| {
                let len = rng.uniform(0.2, 1.5) * rate;
                let first = rng.below((frames as f64 - len).max(1.0) as usize) as u32;
                (a, b, first, (first + len as u32).min(frames - 1))
            });
        let slip = rng.chance(0.5).then(|| {
            let arm: Vec<usize> = (0..markers.len())
                .filter(|&i| markers[i].bone.side().is_some())
                .collect();
            let marker = arm[rng.below(arm.len())];
            let len = rng.uniform(1.0, 3.0) * rate;
            let first = rng.below((frames as f64 - len).max(1.0) as usize) as u32;
            let dir = Vector3::from_fn(|_, _| rng.normal()).normalize();
            (
                marker,
                first,
                (first + len as u32).min(frames - 1),
                dir * rng.uniform(12.0, 25.0),
            )
        });
        let mut dropped: Vec<u32> = (0..rng.poisson(0.8))
            .map(|_| 1 + rng.below(frames as usize - 2) as u32)
            .collect();
        dropped.sort();
        dropped.dedup();
        DefectPlan {
            gaps,
            swap,
            slip,
            dropped,
        }
    }

    pub fn is_dropped(&self, frame: u32) -> bool {
        self.dropped.binary_search(&frame).is_ok()
    }

    pub fn is_occluded(&self, marker: usize, frame: u32) -> bool {
        let gaps = &self.gaps[marker];
        let i = gaps.partition_point(|&(first, _)| first <= frame);
        i > 0 && gaps[i - 1].1 >= frame
    }

    /// Which marker's trajectory is written under `marker`'s label at `frame`.
    pub fn source_of(&self, marker: usize, frame: u32) -> usize {
        match self.swap {
            Some((a, b, first, last)) if (first..=last).contains(&frame) => {
                if marker == a {
                    b
                } else if marker == b {
                    a
                } else {
                    marker
                }
            }
            _ => marker,
        }
    }

    /// Displacement of a marker on its bone at `frame` (raised-cosine rise and fall).
    pub fn slip(&self, marker: usize, frame: u32) -> Vector3<f64> {
        match self.slip {
            Some((m, first, last, peak)) if m == marker && (first..=last).contains(&frame) => {
                let phase = (frame - first) as f64 / (last - first).max(1) as f64;
                peak * 0.5 * (1.0 - (std::f64::consts::TAU * phase).cos())
            }
            _ => Vector3::zeros(),
        }
    }

    pub fn defects(&self) -> Vec<Defect> {
        let mut out: Vec<Defect> = self
            .gaps
            .iter()
            .enumerate()
            .flat_map(|(marker, gaps)| {
                gaps.iter().map(move |&(first, last)| Defect::Gap {
                    marker,
                    first,
                    last,
                })
            })
            .collect();
        out.extend(
            self.swap
                .map(|(a, b, first, last)| Defect::Swap { a, b, first, last }),
        );
        out.extend(
            self.slip
                .map(|(marker, first, last, peak_mm)| Defect::Slippage {
                    marker,
                    first,
                    last,
                    peak_mm,
                }),
        );
        out.extend(
            self.dropped
                .iter()
                .map(|&frame| Defect::DroppedFrame { frame }),
        );
        out
    }
}

fn merge(sorted: Vec<(u32, u32)>) -> Vec<(u32, u32)> {
    let mut out: Vec<(u32, u32)> = Vec::with_capacity(sorted.len());
    for (first, last) in sorted {
        match out.last_mut() {
            Some(prev) if first <= prev.1 + 1 => prev.1 = prev.1.max(last),
            _ => out.push((first, last)),
        }
    }
    out
}

/// Two markers on one arm bone, the pair a labeller most easily confuses.
fn swap_pair(markers: &[MarkerPlacement], rng: &mut Rng) -> Option<(usize, usize)> {
    let pairs: Vec<(usize, usize)> = (0..markers.len())
        .flat_map(|a| (a + 1..markers.len()).map(move |b| (a, b)))
        .filter(|&(a, b)| markers[a].bone == markers[b].bone && markers[a].bone.side().is_some())
        .collect();
    (!pairs.is_empty()).then(|| pairs[rng.below(pairs.len())])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlapping_gaps_merge() {
        assert_eq!(
            merge(vec![(1, 5), (4, 9), (11, 12), (13, 13)]),
            [(1, 9), (11, 13)]
        );
    }

    #[test]
    fn occlusion_lookup_matches_the_planned_gaps() {
        let plan = DefectPlan {
            gaps: vec![vec![(10, 12), (40, 40)]],
            ..DefectPlan::default()
        };
        let occluded: Vec<u32> = (0..50).filter(|&f| plan.is_occluded(0, f)).collect();
        assert_eq!(occluded, [10, 11, 12, 40]);
    }

    #[test]
    fn a_swap_exchanges_two_labels_only_inside_its_range() {
        let plan = DefectPlan {
            swap: Some((2, 5, 100, 110)),
            ..DefectPlan::default()
        };
        assert_eq!(plan.source_of(2, 105), 5);
        assert_eq!(plan.source_of(5, 100), 2);
        assert_eq!(plan.source_of(2, 111), 2);
        assert_eq!(plan.source_of(3, 105), 3);
    }

    #[test]
    fn slippage_rises_to_its_peak_and_returns() {
        let peak = Vector3::new(0.0, 20.0, 0.0);
        let plan = DefectPlan {
            slip: Some((1, 0, 100, peak)),
            ..DefectPlan::default()
        };
        assert_eq!(plan.slip(1, 0), Vector3::zeros());
        assert!((plan.slip(1, 50) - peak).norm() < 1e-9);
        assert!(plan.slip(1, 100).norm() < 1e-9);
        assert_eq!(plan.slip(0, 50), Vector3::zeros());
    }
}
