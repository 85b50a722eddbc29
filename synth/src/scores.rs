//! Item-level ARAT and FMA-UE scores for both raters. The live rater's score follows from
//! the session's joint limits (an item that needs 140° of flexion loses points when the
//! bands take it away); the video rater agrees on most items and differs by one step on
//! a few, as two trained OTs do (κ ≈ 0.9). Lyle's ARAT shortcut holds on every sheet.

use super::limits::JointLimits;
use ingest::study::{Shortcut, Study};
use schema::rng::Rng;

/// Chance that the video rater scores an item one step away from the live rater.
pub const VIDEO_DISAGREEMENT: f64 = 0.025;

/// How much of what an item demands the arm can do: 1 = just enough, above 1 = with room
/// to spare. Items the bands do not touch (hand, wrist, reflexes) need nothing of the
/// shoulder or elbow.
fn capacity(item_id: &str, l: &JointLimits) -> f64 {
    let ratio = |have: f64, need: f64| have / need;
    match item_id {
        // ARAT grasp and grip: lift the object onto a shelf at shoulder height.
        "arat_01" | "arat_02" | "arat_03" | "arat_04" | "arat_05" | "arat_06" | "arat_08"
        | "arat_09" | "arat_10" => ratio(l.flexion_max, 95.0),
        "arat_07" => ratio(l.supination_max, 80.0).min(ratio(l.flexion_max, 80.0)),
        "arat_17" => ratio(l.abduction_max, 130.0)
            .min(ratio(l.external_rotation_max, 60.0))
            .min(ratio(l.elbow_flexion_max, 130.0)),
        "arat_18" => ratio(l.flexion_max, 140.0).min(ratio(l.elbow_flexion_max, 125.0)),
        "arat_19" => ratio(l.elbow_flexion_max, 135.0).min(ratio(l.supination_max, 50.0)),
        "fma_a_flex_syn_abduction" => ratio(l.abduction_max, 95.0),
        "fma_a_flex_syn_external_rotation" => ratio(l.external_rotation_max, 65.0),
        "fma_a_flex_syn_elbow_flexion" => ratio(l.elbow_flexion_max, 130.0),
        "fma_a_flex_syn_supination" | "fma_a_comb_pro_sup_elbow_90" => {
            ratio(l.supination_max, 80.0)
        }
        "fma_a_out_pro_sup_elbow_0" => ratio(l.supination_max, 85.0),
        "fma_a_comb_hand_to_lumbar" => ratio(l.internal_rotation_max, 55.0),
        "fma_a_comb_flexion_0_90" => ratio(l.flexion_max, 95.0),
        "fma_a_out_abduction_0_90" => ratio(l.abduction_max, 95.0),
        "fma_a_out_flexion_90_180" => ratio(l.flexion_max, 165.0),
        "fma_d_time" => ratio(l.flexion_max, 120.0).min(ratio(l.elbow_flexion_max, 120.0)),
        _ => f64::INFINITY,
    }
}

/// The score a rater gives for a capacity: full marks from 0.95, the lowest non-zero
/// score from 0.5, intermediate scores evenly between.
fn score_for(capacity: f64, scale: &[u8]) -> u8 {
    let steps = scale.len() - 1;
    let mut level = 0;
    for k in 1..=steps {
        let need = if steps == 1 {
            0.5
        } else {
            0.5 + 0.45 * (k - 1) as f64 / (steps - 1) as f64
        };
        if capacity >= need {
            level = k;
        }
    }
    scale[level]
}

/// Live and video scores for one session, one per item in `study.items()` order.
pub fn rate_session(study: &Study, limits: &JointLimits, rng: &mut Rng) -> [Vec<u8>; 2] {
    let mut live = Vec::new();
    let mut video = Vec::new();
    for (instrument, _, item) in study.items() {
        let scale = item.scale(instrument);
        // The live OT's judgement of a borderline performance varies a little.
        let seen = capacity(&item.id, limits) * (1.0 + 0.03 * rng.normal());
        let score = score_for(seen, scale);
        live.push(score);
        video.push(if rng.chance(VIDEO_DISAGREEMENT) {
            neighbour(score, scale, rng)
        } else {
            score
        });
    }
    apply_lyle(study, &mut live);
    apply_lyle(study, &mut video);
    [live, video]
}

fn neighbour(score: u8, scale: &[u8], rng: &mut Rng) -> u8 {
    let i = scale.iter().position(|&s| s == score).unwrap_or(0);
    let j = if i == 0 {
        1.min(scale.len() - 1)
    } else if i == scale.len() - 1 || rng.chance(0.5) {
        i - 1
    } else {
        i + 1
    };
    scale[j]
}

/// Makes a sheet consistent with Lyle's shortcut (docs/design.md §6): item 1 at full marks gives the
/// whole subtest full marks; item 1 below full and item 2 at 0 gives the subtest 0 (for the
/// single-item variant both rules look at item 1 alone).
pub fn apply_lyle(study: &Study, scores: &mut [u8]) {
    let mut at = 0;
    for instrument in &study.instruments {
        for sub in &instrument.subtests {
            let n = sub.items.len();
            let items = &mut scores[at..at + n];
            at += n;
            let Some(rule) = sub.shortcut else { continue };
            let top = sub.items[0].max(instrument);
            let zero = match rule {
                Shortcut::Lyle => items[0] < top && items[1] == 0,
                Shortcut::LyleSingleItem => items[0] == 0,
            };
            if items[0] == top {
                for (s, item) in items.iter_mut().zip(&sub.items) {
                    *s = item.max(instrument);
                }
            } else if zero {
                items.iter_mut().for_each(|s| *s = 0);
            }
        }
    }
}

/// Which items of a sheet an OT leaves blank because the shortcut decided the subtest.
pub fn shortcut_blanks(study: &Study, scores: &[u8]) -> Vec<bool> {
    let mut blanks = vec![false; scores.len()];
    let mut at = 0;
    for instrument in &study.instruments {
        for sub in &instrument.subtests {
            let n = sub.items.len();
            if let Some(rule) = sub.shortcut {
                let items = &scores[at..at + n];
                let top = sub.items[0].max(instrument);
                let decided_by = match rule {
                    Shortcut::Lyle if items[0] == top => Some(1),
                    Shortcut::Lyle if items[1] == 0 => Some(2),
                    Shortcut::LyleSingleItem if items[0] == top || items[0] == 0 => Some(1),
                    _ => None,
                };
                if let Some(k) = decided_by {
                    blanks[at + k..at + n].iter_mut().for_each(|b| *b = true);
                }
            }
            at += n;
        }
    }
    blanks
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids(study: &Study) -> Vec<String> {
        study.items().map(|(_, _, i)| i.id.clone()).collect()
    }

    #[test]
    fn scores_map_capacity_onto_the_items_scale() {
        assert_eq!(score_for(1.0, &[0, 1, 2, 3]), 3);
        assert_eq!(score_for(0.8, &[0, 1, 2, 3]), 2);
        assert_eq!(score_for(0.55, &[0, 1, 2, 3]), 1);
        assert_eq!(score_for(0.3, &[0, 1, 2, 3]), 0);
        assert_eq!(score_for(0.9, &[0, 1, 2]), 1);
        assert_eq!(score_for(0.9, &[0, 2]), 2);
    }

    #[test]
    fn an_unrestricted_arm_scores_at_the_ceiling() {
        let study = ingest::recipes::datagrace().unwrap();
        let limits = JointLimits::unimpaired(&mut Rng::new(4));
        let [live, _] = rate_session(&study, &limits, &mut Rng::new(5));
        let maxima: Vec<u8> = study
            .items()
            .map(|(inst, _, item)| item.max(inst))
            .collect();
        assert_eq!(live, maxima);
    }

    #[test]
    fn severely_limited_flexion_costs_the_overhead_items() {
        let study = ingest::recipes::datagrace().unwrap();
        let base = JointLimits::unimpaired(&mut Rng::new(4));
        let limits = base.under(&study.conditions[2], 1.2);
        let [live, _] = rate_session(&study, &limits, &mut Rng::new(5));
        let ids = ids(&study);
        let of = |id: &str| live[ids.iter().position(|i| i == id).unwrap()];
        assert!(of("fma_a_out_flexion_90_180") < 2);
        assert!(of("arat_18") < 3);
        assert_eq!(of("fma_c_mass_flexion"), 2);
    }

    #[test]
    fn one_impairment_narrows_the_range_and_lowers_the_scores() {
        // take.rs draws a session's severity once and hands the same limits to the motion
        // and to the raters, so σ carries what the fROM shows.
        let study = ingest::recipes::datagrace().unwrap();
        let base = JointLimits::unimpaired(&mut Rng::new(4));
        for condition in &study.conditions[1..] {
            let totals: Vec<u32> = [0.7, 1.0, 1.3]
                .iter()
                .map(|&severity| {
                    let limits = base.under(condition, severity);
                    let [live, _] = rate_session(&study, &limits, &mut Rng::new(5));
                    live.iter().map(|&s| u32::from(s)).sum()
                })
                .collect();
            assert!(totals[0] > totals[2], "{}: {totals:?}", condition.id);
            assert!(
                totals[0] >= totals[1] && totals[1] >= totals[2],
                "{totals:?}"
            );
            let (mild, severe) = (base.under(condition, 0.7), base.under(condition, 1.3));
            assert!(severe.flexion_max < mild.flexion_max);
        }
    }

    #[test]
    fn lyle_shortcut_fills_and_zeroes_subtests() {
        let study = ingest::recipes::datagrace().unwrap();
        let mut sheet: Vec<u8> = study
            .items()
            .map(|(inst, _, item)| item.max(inst))
            .collect();
        sheet[1] = 1; // grasp: item 1 full → item 2 restored to full marks
        sheet[6] = 2; // grip: item 1 below full…
        sheet[7] = 0; // …and item 2 zero → subtest 0
        sheet[10] = 0; // gross movement: item 1 zero → subtest 0
        apply_lyle(&study, &mut sheet);
        assert_eq!(&sheet[..13], &[3, 3, 3, 3, 3, 3, 0, 0, 0, 0, 0, 0, 0]);
        let blanks = shortcut_blanks(&study, &sheet);
        assert_eq!(
            &blanks[..13],
            &[false, true, true, true, true, true, false, false, true, true, false, true, true]
        );
        assert!(blanks[13..].iter().all(|b| !b));
    }
}
