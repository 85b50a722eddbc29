//! Cohen's kappa (docs/design.md §6): unweighted, linear and quadratic, over an explicit label set
//! (an instrument's full scale), computed as scikit-learn's `cohen_kappa_score` does —
//! weights on label indices, κ = 1 − Σ w·O / Σ w·E — so the numbers agree. A kappa whose
//! expected disagreement is zero (one category everywhere) is undefined: `None`.

use super::{ItemScore, ScoreSet};
use ingest::study::Study;
use schema::agreement::Scope;
use schema::Severity;
use schema::{ConditionId, ParticipantId, Rater};
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weights {
    Unweighted,
    Linear,
    Quadratic,
}

/// Agreement between two raters over paired ratings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Kappa {
    pub n: usize,
    /// Observed agreement p_o (exact matches).
    pub observed: f64,
    /// Agreement expected by chance p_e.
    pub expected: f64,
    pub kappa: Option<f64>,
    pub kappa_linear: Option<f64>,
    pub kappa_quadratic: Option<f64>,
}

/// κ for one weighting; `labels` fixes the categories (ratings outside it are ignored, as
/// scikit-learn does).
pub fn cohen_kappa(a: &[u8], b: &[u8], labels: &[u8], weights: Weights) -> Option<f64> {
    let (confusion, n) = confusion(a, b, labels);
    if n == 0.0 {
        return None;
    }
    let k = labels.len();
    let rows: Vec<f64> = (0..k).map(|i| confusion[i].iter().sum()).collect();
    let cols: Vec<f64> = (0..k)
        .map(|j| (0..k).map(|i| confusion[i][j]).sum())
        .collect();
    let (mut observed, mut expected) = (0.0, 0.0);
    for i in 0..k {
        for j in 0..k {
            let d = i.abs_diff(j) as f64;
            let w = match weights {
                Weights::Unweighted => f64::from(u8::from(i != j)),
                Weights::Linear => d,
                Weights::Quadratic => d * d,
            };
            observed += w * confusion[i][j];
            expected += w * rows[i] * cols[j] / n;
        }
    }
    (expected != 0.0).then(|| 1.0 - observed / expected)
}

fn confusion(a: &[u8], b: &[u8], labels: &[u8]) -> (Vec<Vec<f64>>, f64) {
    let k = labels.len();
    let mut m = vec![vec![0.0; k]; k];
    let mut n = 0.0;
    for (x, y) in a.iter().zip(b) {
        if let (Some(i), Some(j)) = (
            labels.iter().position(|l| l == x),
            labels.iter().position(|l| l == y),
        ) {
            m[i][j] += 1.0;
            n += 1.0;
        }
    }
    (m, n)
}

pub fn agreement(a: &[u8], b: &[u8], labels: &[u8]) -> Kappa {
    let (m, n) = confusion(a, b, labels);
    let k = labels.len();
    let observed = if n > 0.0 {
        (0..k).map(|i| m[i][i]).sum::<f64>() / n
    } else {
        f64::NAN
    };
    let expected = if n > 0.0 {
        (0..k)
            .map(|i| m[i].iter().sum::<f64>() * (0..k).map(|r| m[r][i]).sum::<f64>())
            .sum::<f64>()
            / (n * n)
    } else {
        f64::NAN
    };
    Kappa {
        n: n as usize,
        observed,
        expected,
        kappa: cohen_kappa(a, b, labels, Weights::Unweighted),
        kappa_linear: cohen_kappa(a, b, labels, Weights::Linear),
        kappa_quadratic: cohen_kappa(a, b, labels, Weights::Quadratic),
    }
}

/// Landis & Koch (1977) strength of agreement.
pub fn landis_koch(kappa: f64) -> &'static str {
    match kappa {
        k if k < 0.0 => "poor",
        k if k <= 0.20 => "slight",
        k if k <= 0.40 => "fair",
        k if k <= 0.60 => "moderate",
        k if k <= 0.80 => "substantial",
        _ => "almost perfect",
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScopeAgreement {
    #[serde(flatten)]
    pub scope: Scope,
    #[serde(flatten)]
    pub kappa: Kappa,
    /// Landis & Koch band of the unweighted kappa; `None` when it is undefined.
    pub band: Option<&'static str>,
    /// From the release policy: `error` below `min_kappa_error`, `warning` below
    /// `min_kappa` (instrument, participant and overall scopes; items are not gated).
    pub gate: Option<Severity>,
}

/// Live–video agreement at every scope: overall, per instrument, per participant (all
/// items and conditions), per item (across users). Labels are the full scale: the item's
/// for an item, the union of its items' scales for an instrument, all scales overall.
pub fn agreement_table(study: &Study, set: &ScoreSet) -> Vec<ScopeAgreement> {
    let pairs = rater_pairs(study, set);
    let scale_of: Vec<(usize, &[u8])> = study
        .instruments
        .iter()
        .enumerate()
        .flat_map(|(i, inst)| {
            inst.subtests
                .iter()
                .flat_map(move |sub| sub.items.iter().map(move |item| (i, item.scale(inst))))
        })
        .collect();
    let union = |of_instrument: Option<usize>| -> Vec<u8> {
        let mut all: Vec<u8> = scale_of
            .iter()
            .filter(|(i, _)| of_instrument.is_none_or(|want| *i == want))
            .flat_map(|(_, scale)| scale.iter().copied())
            .collect();
        all.sort();
        all.dedup();
        all
    };
    let policy = &study.release;
    let gate = |k: &Kappa| {
        k.kappa.and_then(|v| {
            if v < policy.min_kappa_error {
                Some(Severity::Error)
            } else if v < policy.min_kappa {
                Some(Severity::Warning)
            } else {
                None
            }
        })
    };
    let scope_row = |scope: Scope, (a, b): (Vec<u8>, Vec<u8>), labels: &[u8], gated: bool| {
        let kappa = agreement(&a, &b, labels);
        ScopeAgreement {
            scope,
            band: kappa.kappa.map(landis_koch),
            gate: if gated { gate(&kappa) } else { None },
            kappa,
        }
    };
    let ratings = |pairs: &mut dyn Iterator<Item = &RaterPair>| -> (Vec<u8>, Vec<u8>) {
        pairs.map(|p| (p.live, p.video)).unzip()
    };
    let mut table = Vec::new();
    let all_labels = union(None);
    table.push(scope_row(
        Scope::Overall,
        ratings(&mut pairs.iter()),
        &all_labels,
        true,
    ));
    for (i, inst) in study.instruments.iter().enumerate() {
        let of_inst = &mut pairs.iter().filter(|p| scale_of[p.item].0 == i);
        table.push(scope_row(
            Scope::Instrument(inst.id.clone()),
            ratings(of_inst),
            &union(Some(i)),
            true,
        ));
    }
    // The pairs are in (participant, condition, item) order: one run per participant.
    for run in pairs.chunk_by(|x, y| x.participant == y.participant) {
        table.push(scope_row(
            Scope::Participant(run[0].participant.to_string()),
            ratings(&mut run.iter()),
            &all_labels,
            true,
        ));
    }
    let mut by_item = vec![(Vec::new(), Vec::new()); scale_of.len()];
    for p in &pairs {
        by_item[p.item].0.push(p.live);
        by_item[p.item].1.push(p.video);
    }
    for ((_, _, item), (ratings, (_, scale))) in
        study.items().zip(by_item.into_iter().zip(&scale_of))
    {
        table.push(scope_row(
            Scope::Item(item.id.clone()),
            ratings,
            scale,
            false,
        ));
    }
    table
}

/// A (participant, condition, item) both raters scored.
struct RaterPair<'s> {
    participant: &'s str,
    /// The item's place in study order.
    item: usize,
    live: u8,
    video: u8,
}

/// Every item both raters scored, by participant and condition, then in study item order:
/// the live and video sheets of each session side by side in `set`'s order, joined on
/// the item.
fn rater_pairs<'s>(study: &Study, set: &'s ScoreSet) -> Vec<RaterPair<'s>> {
    let order: BTreeMap<&str, usize> = study
        .items()
        .enumerate()
        .map(|(i, (_, _, item))| (item.id.as_str(), i))
        .collect();
    let mut pairs = Vec::new();
    fn session(s: &ItemScore) -> (&ParticipantId, &ConditionId) {
        (&s.participant, &s.condition)
    }
    for scores in set.scores.chunk_by(|a, b| session(a) == session(b)) {
        let video_from = scores.partition_point(|s| s.rater == Rater::Live);
        let (live, video) = scores.split_at(video_from);
        let mut video = video.iter().peekable();
        for a in live {
            let Some(&item) = order.get(a.item.as_str()) else {
                continue;
            };
            let video_order = |s: &&ItemScore| order.get(s.item.as_str()).copied();
            while video.next_if(|b| video_order(b) < Some(item)).is_some() {}
            if let Some(b) = video.next_if(|b| video_order(b) == Some(item)) {
                pairs.push(RaterPair {
                    participant: a.participant.0.as_str(),
                    item,
                    live: a.score,
                    video: b.score,
                });
            }
        }
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values from scikit-learn 1.9 `cohen_kappa_score`.
    const A: [u8; 16] = [0, 1, 2, 3, 3, 2, 1, 0, 3, 3, 2, 2, 1, 3, 0, 3];
    const B: [u8; 16] = [0, 1, 2, 3, 2, 2, 1, 1, 3, 3, 1, 2, 1, 3, 0, 2];

    fn close(got: Option<f64>, want: f64) {
        let got = got.expect("defined");
        assert!((got - want).abs() < 1e-10, "{got} vs {want}");
    }

    #[test]
    fn kappa_agrees_with_scikit_learn() {
        for labels in [&[0, 1, 2, 3][..], &[0, 1, 2, 3, 4]] {
            close(
                cohen_kappa(&A, &B, labels, Weights::Unweighted),
                0.6649214659685864,
            );
            close(
                cohen_kappa(&A, &B, labels, Weights::Linear),
                0.7894736842105263,
            );
            close(
                cohen_kappa(&A, &B, labels, Weights::Quadratic),
                0.889273356401384,
            );
        }
    }

    #[test]
    fn a_missing_middle_category_changes_only_the_weighted_kappas() {
        let c = [0, 2, 3, 3, 0, 2, 3, 0, 2, 3];
        let d = [0, 2, 3, 2, 0, 3, 3, 0, 2, 3];
        // Labels as observed (scikit-learn's default) …
        close(
            cohen_kappa(&c, &d, &[0, 2, 3], Weights::Unweighted),
            0.696969696969697,
        );
        close(
            cohen_kappa(&c, &d, &[0, 2, 3], Weights::Linear),
            0.7777777777777778,
        );
        close(
            cohen_kappa(&c, &d, &[0, 2, 3], Weights::Quadratic),
            0.855072463768116,
        );
        // … and the full scale, as datagrace uses.
        close(
            cohen_kappa(&c, &d, &[0, 1, 2, 3], Weights::Unweighted),
            0.696969696969697,
        );
        close(
            cohen_kappa(&c, &d, &[0, 1, 2, 3], Weights::Linear),
            0.8484848484848485,
        );
        close(
            cohen_kappa(&c, &d, &[0, 1, 2, 3], Weights::Quadratic),
            0.9358974358974359,
        );
    }

    #[test]
    fn two_point_scales_weigh_alike() {
        let (e, f) = ([0, 2, 2, 2, 0, 2], [0, 2, 0, 2, 0, 2]);
        for w in [Weights::Unweighted, Weights::Linear, Weights::Quadratic] {
            close(cohen_kappa(&e, &f, &[0, 2], w), 0.6666666666666667);
            close(cohen_kappa(&e, &f, &[0, 1, 2], w), 0.6666666666666667);
        }
    }

    #[test]
    fn one_category_everywhere_is_undefined_not_one() {
        let k = agreement(&[2, 2, 2], &[2, 2, 2], &[0, 1, 2]);
        assert_eq!(
            (k.kappa, k.kappa_linear, k.kappa_quadratic),
            (None, None, None)
        );
        assert_eq!((k.observed, k.expected, k.n), (1.0, 1.0, 3));
        assert_eq!(agreement(&[], &[], &[0, 1]).kappa, None);
    }

    #[test]
    fn observed_and_expected_agreement_give_kappa() {
        let k = agreement(&A, &B, &[0, 1, 2, 3]);
        assert!((k.observed - 12.0 / 16.0).abs() < 1e-12);
        let from_parts = (k.observed - k.expected) / (1.0 - k.expected);
        assert!((from_parts - k.kappa.unwrap()).abs() < 1e-12);
    }

    #[test]
    fn bands_follow_landis_and_koch() {
        let bands: Vec<_> = [-0.1, 0.1, 0.3, 0.5, 0.7, 0.9].map(landis_koch).to_vec();
        assert_eq!(
            bands,
            [
                "poor",
                "slight",
                "fair",
                "moderate",
                "substantial",
                "almost perfect"
            ]
        );
    }
}
