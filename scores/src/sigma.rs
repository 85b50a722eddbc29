//! Each user's score vector σ: the policy rater's score of every item (study.toml
//! `release.sigma_rater`), normalised to [0, 1] by the item's maximum, with subtest and
//! instrument totals beside it, and the items where the raters disagree.

use super::{ItemScore, ScoreSet};
use ingest::study::Study;
use schema::{ConditionId, ParticipantId, Rater};
use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoreVector {
    pub participant: ParticipantId,
    pub condition: ConditionId,
    pub rater: Rater,
    /// Item ids in study order.
    pub items: Vec<String>,
    /// Raw scores, in item order.
    pub scores: Vec<u8>,
    /// σ: each score divided by its item's maximum.
    pub sigma: Vec<f64>,
    /// (instrument.subtest, total, maximum).
    pub subtests: Vec<(String, u32, u32)>,
    /// (instrument, total, maximum).
    pub instruments: Vec<(String, u32, u32)>,
    /// Items where the other rater scored differently: (item, policy score, other score).
    pub disagreements: Vec<(String, u8, u8)>,
}

/// σ for every (participant, condition) the policy rater scored completely.
pub fn score_vectors(study: &Study, set: &ScoreSet) -> Vec<ScoreVector> {
    let rater = study.release.sigma_rater;
    let other = if rater == Rater::Live {
        Rater::Video
    } else {
        Rater::Live
    };
    let mut users: Vec<(&ParticipantId, &ConditionId)> = set
        .scores
        .iter()
        .filter(|s| s.rater == rater)
        .map(|s| (&s.participant, &s.condition))
        .collect();
    users.dedup();
    users
        .into_iter()
        .filter_map(|(p, c)| {
            // Both sheets are in study item order, as the walk below: each is read once.
            let (mut policy, mut others) = (set.sheet(p, c, rater), set.sheet(p, c, other));
            let take = |sheet: &mut &[ItemScore], item: &str| match sheet.first() {
                Some(s) if s.item == item => {
                    *sheet = &sheet[1..];
                    Some(s.score)
                }
                _ => None,
            };
            let mut v = ScoreVector {
                participant: p.clone(),
                condition: c.clone(),
                rater,
                items: vec![],
                scores: vec![],
                sigma: vec![],
                subtests: vec![],
                instruments: vec![],
                disagreements: vec![],
            };
            for inst in &study.instruments {
                let mut inst_total = 0;
                for sub in &inst.subtests {
                    let mut total = 0;
                    for item in &sub.items {
                        let score = take(&mut policy, &item.id)?;
                        let max = item.max(inst);
                        v.items.push(item.id.clone());
                        v.scores.push(score);
                        v.sigma.push(f64::from(score) / f64::from(max));
                        total += u32::from(score);
                        if let Some(o) = take(&mut others, &item.id).filter(|&o| o != score) {
                            v.disagreements.push((item.id.clone(), score, o));
                        }
                    }
                    v.subtests
                        .push((format!("{}.{}", inst.id, sub.id), total, sub.max));
                    inst_total += total;
                }
                let max = inst.subtests.iter().map(|s| s.max).sum();
                v.instruments.push((inst.id.clone(), inst_total, max));
            }
            Some(v)
        })
        .collect()
}
