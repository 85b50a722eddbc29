//! The release tables as Arrow record batches, against the schemas of `schema::tables`.

use super::RecordedTake;
use crate::splits::Assignment;
use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt32Array,
    UInt64Array, UInt8Array,
};
use arrow_schema::{ArrowError, Schema};
use from::grid::Mesh;
use from::labels::Labelling;
use from::svm::OneClassSvm;
use ingest::study::Study;
use ingest::RawStudy;
use schema::serde_name;
use scores::kappa::ScopeAgreement;
use scores::{ScoreSet, ScoreVector};
use std::sync::Arc;

pub type Batch = Result<RecordBatch, ArrowError>;

fn strings<S: AsRef<str>>(values: impl IntoIterator<Item = S>) -> ArrayRef {
    Arc::new(StringArray::from_iter_values(values))
}

fn f64s(values: impl IntoIterator<Item = f64>) -> ArrayRef {
    Arc::new(Float64Array::from_iter_values(values))
}

fn bools(values: impl IntoIterator<Item = bool>) -> ArrayRef {
    Arc::new(BooleanArray::from_iter(values.into_iter().map(Some)))
}

fn batch(schema: &Arc<Schema>, columns: Vec<ArrayRef>) -> Batch {
    RecordBatch::try_new(schema.clone(), columns)
}

pub fn participants(schema: &Arc<Schema>, raw: &RawStudy) -> Batch {
    let p = &raw.participants;
    batch(
        schema,
        vec![
            strings(p.iter().map(|x| x.participant_id.0.clone())),
            strings(p.iter().map(|x| serde_name(&x.sex))),
            strings(p.iter().map(|x| x.age_band.clone())),
            f64s(p.iter().map(|x| x.height_cm)),
            strings(p.iter().map(|x| serde_name(&x.handedness))),
        ],
    )
}

/// A resistance band as `from→to strength placement`.
pub fn band_text(b: &ingest::study::Band) -> String {
    format!(
        "{}→{} {} {}",
        b.from,
        b.to,
        serde_name(&b.strength),
        serde_name(&b.placement)
    )
}

pub fn conditions(schema: &Arc<Schema>, study: &Study) -> Batch {
    let c = &study.conditions;
    let joined = |items: Vec<String>| items.join("; ");
    batch(
        schema,
        vec![
            strings(c.iter().map(|x| x.id.0.clone())),
            strings(c.iter().map(|x| x.label.clone())),
            strings(
                c.iter()
                    .map(|x| joined(x.bands.iter().map(band_text).collect())),
            ),
            strings(c.iter().map(|x| {
                joined(
                    x.restricts
                        .iter()
                        .map(|r| format!("{}:{}", serde_name(&r.motion), serde_name(&r.effect)))
                        .collect(),
                )
            })),
            strings(c.iter().map(|x| x.clinical_patterns.join("; "))),
        ],
    )
}

pub fn sessions(schema: &Arc<Schema>, raw: &RawStudy) -> Batch {
    let s = &raw.sessions;
    batch(
        schema,
        vec![
            strings(
                s.iter()
                    .map(|x| format!("{}-{}", x.participant_id, x.condition_id)),
            ),
            strings(s.iter().map(|x| x.participant_id.0.clone())),
            strings(s.iter().map(|x| x.condition_id.0.clone())),
            Arc::new(UInt32Array::from_iter_values(s.iter().map(|x| x.order))),
            strings(s.iter().map(|x| serde_name(&x.status))),
            strings(s.iter().map(|x| x.reason.clone())),
            strings(s.iter().map(|x| x.duplicate_of.clone())),
        ],
    )
}

/// user_id, participant_id and condition_id, each user's repeated for its `rows`.
fn user_columns<'a>(
    rows: impl Iterator<Item = (&'a RecordedTake, usize)> + Clone,
) -> Vec<ArrayRef> {
    let expand = |f: &dyn Fn(&RecordedTake) -> String| -> ArrayRef {
        strings(rows.clone().flat_map(|(t, n)| std::iter::repeat_n(f(t), n)))
    };
    vec![
        expand(&|t| t.user.to_string()),
        expand(&|t| t.user.participant.0.clone()),
        expand(&|t| t.user.condition.0.clone()),
    ]
}

pub fn takes(schema: &Arc<Schema>, takes: &[RecordedTake]) -> Batch {
    let mut columns = user_columns(takes.iter().map(|t| (t, 1)));
    columns.extend([
        strings(takes.iter().map(|t| t.take_file.clone())),
        strings(takes.iter().map(|t| t.sha256.clone())),
        strings(takes.iter().map(|t| t.format.clone())),
        f64s(takes.iter().map(|t| t.rate_hz)),
        Arc::new(UInt64Array::from_iter_values(
            takes.iter().map(|t| t.frames),
        )) as ArrayRef,
        Arc::new(UInt64Array::from_iter_values(
            takes.iter().map(|t| t.usable_frames),
        )),
    ]);
    batch(schema, columns)
}

pub fn marker_qc(schema: &Arc<Schema>, takes: &[RecordedTake]) -> Batch {
    let findings: Vec<_> = takes.iter().flat_map(|t| &t.findings).collect();
    let mut columns = user_columns(takes.iter().map(|t| (t, t.findings.len())));
    columns.extend([
        strings(findings.iter().map(|f| f.severity.name())),
        strings(findings.iter().map(|f| f.check.name())),
        Arc::new(StringArray::from_iter(
            findings.iter().map(|f| f.marker.clone()),
        )) as ArrayRef,
        Arc::new(Int64Array::from_iter(
            findings.iter().map(|f| f.first_frame),
        )),
        Arc::new(Int64Array::from_iter(findings.iter().map(|f| f.last_frame))),
        f64s(findings.iter().map(|f| f.value)),
        f64s(findings.iter().map(|f| f.threshold)),
        strings(findings.iter().map(|f| f.unit())),
        strings(findings.iter().map(|f| f.message.clone())),
    ]);
    batch(schema, columns)
}

pub fn scores(schema: &Arc<Schema>, study: &Study, set: &ScoreSet) -> Batch {
    let instrument_of = |item: &str| {
        study
            .items()
            .find(|(_, _, i)| i.id == item)
            .map_or(String::new(), |(inst, _, _)| inst.id.clone())
    };
    let s = &set.scores;
    batch(
        schema,
        vec![
            strings(
                s.iter()
                    .map(|x| format!("{}-{}", x.participant, x.condition)),
            ),
            strings(s.iter().map(|x| x.participant.0.clone())),
            strings(s.iter().map(|x| x.condition.0.clone())),
            strings(s.iter().map(|x| x.rater.as_str())),
            strings(s.iter().map(|x| instrument_of(&x.item))),
            strings(s.iter().map(|x| x.item.clone())),
            Arc::new(UInt8Array::from_iter_values(s.iter().map(|x| x.score))),
            bools(s.iter().map(|x| x.from_shortcut)),
        ],
    )
}

pub fn score_vectors(schema: &Arc<Schema>, vectors: &[ScoreVector]) -> Batch {
    let rows: Vec<(&ScoreVector, usize)> = vectors
        .iter()
        .flat_map(|v| (0..v.items.len()).map(move |k| (v, k)))
        .collect();
    batch(
        schema,
        vec![
            strings(
                rows.iter()
                    .map(|(v, _)| format!("{}-{}", v.participant, v.condition)),
            ),
            strings(rows.iter().map(|(v, _)| v.participant.0.clone())),
            strings(rows.iter().map(|(v, _)| v.condition.0.clone())),
            strings(rows.iter().map(|(v, k)| v.items[*k].clone())),
            Arc::new(UInt32Array::from_iter_values(
                rows.iter().map(|(_, k)| *k as u32),
            )),
            Arc::new(UInt8Array::from_iter_values(
                rows.iter().map(|(v, k)| v.scores[*k]),
            )),
            f64s(rows.iter().map(|(v, k)| v.sigma[*k])),
        ],
    )
}

pub fn agreement(schema: &Arc<Schema>, rows: &[ScopeAgreement]) -> Batch {
    batch(
        schema,
        vec![
            strings(rows.iter().map(|r| r.scope.kind())),
            strings(rows.iter().map(|r| r.scope.id())),
            Arc::new(UInt64Array::from_iter_values(
                rows.iter().map(|r| r.kappa.n as u64),
            )),
            f64s(rows.iter().map(|r| r.kappa.observed)),
            f64s(rows.iter().map(|r| r.kappa.expected)),
            Arc::new(Float64Array::from_iter(rows.iter().map(|r| r.kappa.kappa))),
            Arc::new(Float64Array::from_iter(
                rows.iter().map(|r| r.kappa.kappa_linear),
            )),
            Arc::new(Float64Array::from_iter(
                rows.iter().map(|r| r.kappa.kappa_quadratic),
            )),
            Arc::new(StringArray::from_iter(rows.iter().map(|r| r.band))),
        ],
    )
}

pub fn from_models(schema: &Arc<Schema>, takes: &[RecordedTake], models: &[OneClassSvm]) -> Batch {
    let mut columns = user_columns(takes.iter().zip(models).map(|(t, m)| (t, m.support.len())));
    let rows: Vec<(&OneClassSvm, usize)> = models
        .iter()
        .flat_map(|m| (0..m.support.len()).map(move |k| (m, k)))
        .collect();
    columns.push(Arc::new(UInt32Array::from_iter_values(
        rows.iter().map(|(_, k)| *k as u32),
    )));
    for d in 0..4 {
        columns.push(f64s(rows.iter().map(|(m, k)| m.support[*k][d])));
    }
    columns.extend([
        f64s(rows.iter().map(|(m, k)| m.coef[*k])),
        f64s(rows.iter().map(|(m, _)| m.rho)),
        f64s(rows.iter().map(|(m, _)| m.gamma)),
        f64s(rows.iter().map(|(m, _)| m.nu)),
    ]);
    batch(schema, columns)
}

pub fn grid(
    schema: &Arc<Schema>,
    mesh: &Mesh,
    labelling: &Labelling,
    ids: std::ops::Range<usize>,
) -> Batch {
    let s = mesh.steps;
    let axes: Vec<Vec<f64>> = (0..4).map(|d| mesh.axis(d)).collect();
    let strides = [s * s * s, s * s, s, 1];
    let mut columns: Vec<ArrayRef> = vec![Arc::new(UInt32Array::from_iter_values(
        ids.clone().map(|i| i as u32),
    ))];
    for d in 0..4 {
        columns.push(f64s(ids.clone().map(|i| axes[d][i / strides[d] % s])));
    }
    columns.push(bools(ids.map(|i| labelling.contains(i as u32))));
    batch(schema, columns)
}

pub fn splits(schema: &Arc<Schema>, rows: &[Assignment]) -> Batch {
    batch(
        schema,
        vec![
            strings(rows.iter().map(|a| a.scheme.name())),
            Arc::new(UInt32Array::from_iter(rows.iter().map(|a| a.seed))),
            Arc::new(UInt32Array::from_iter_values(rows.iter().map(|a| a.fold))),
            strings(rows.iter().map(|a| a.user.to_string())),
            strings(rows.iter().map(|a| a.user.participant.0.clone())),
            strings(rows.iter().map(|a| a.user.condition.0.clone())),
        ],
    )
}
