//! croissant.json: Croissant 1.0 metadata (mlcommons.org/croissant/1.0) with the RAI
//! extension — a FileObject with SHA-256 per file, a RecordSet per table with typed,
//! unit-carrying fields, and the responsible-AI fields, inter-rater agreement as numbers.

use super::datasheet::{agreement_line, scope_name};
use super::manifest::FileEntry;
use super::Content;
use arrow_schema::DataType;
use ingest::angles::dof_columns;
use ingest::scores::kappa::Scope;
use serde_json::{json, Map, Value};

pub const CROISSANT_SPEC: &str = "http://mlcommons.org/croissant/1.0";
pub const RAI_SPEC: &str = "http://mlcommons.org/croissant/RAI/1.0";
/// The namespace of properties Croissant has no term for (agreement as numbers).
pub const DATAGRACE_NS: &str = "https://datagrace.github.io/ns/";

/// `files`: the files the metadata describes (tables and the datasheet), already written.
pub fn render(c: &Content, version: &str, date: Option<&str>, files: &[FileEntry]) -> String {
    let info = &c.raw.study.study;
    let mut doc = Map::new();
    doc.insert("@context".into(), context());
    doc.insert("@type".into(), json!("sc:Dataset"));
    doc.insert("conformsTo".into(), json!([CROISSANT_SPEC, RAI_SPEC]));
    doc.insert("name".into(), json!(info.dataset_id));
    doc.insert("alternateName".into(), json!(info.name));
    doc.insert("description".into(), json!(info.description));
    doc.insert("version".into(), json!(version));
    let optional = [
        ("datePublished", date.map(str::to_string)),
        ("license", info.license.clone()),
        ("url", info.url.clone()),
        ("citeAs", info.cite_as.clone()),
    ];
    for (key, value) in optional {
        if let Some(v) = value {
            doc.insert(key.into(), json!(v));
        }
    }
    doc.insert(
        "distribution".into(),
        Value::Array(files.iter().map(file_object).collect()),
    );
    doc.insert("recordSet".into(), Value::Array(record_sets(c, files)));
    for (key, value) in rai(c) {
        doc.insert(key.into(), json!(value));
    }
    doc.insert("datagrace:interRaterAgreement".into(), agreement(c));
    serde_json::to_string_pretty(&Value::Object(doc)).expect("JSON values serialise") + "\n"
}

fn context() -> Value {
    let mut ctx = json!({
        "@language": "en",
        "@vocab": "https://schema.org/",
        "sc": "https://schema.org/",
        "cr": "http://mlcommons.org/croissant/",
        "rai": "http://mlcommons.org/croissant/RAI/",
        "dct": "http://purl.org/dc/terms/",
        "datagrace": DATAGRACE_NS,
        "data": { "@id": "cr:data", "@type": "@json" },
        "dataType": { "@id": "cr:dataType", "@type": "@vocab" },
        "examples": { "@id": "cr:examples", "@type": "@json" },
        "conformsTo": "dct:conformsTo",
        "equivalentProperty": "cr:equivalentProperty",
        "samplingRate": "cr:samplingRate",
    });
    for term in [
        "citeAs",
        "column",
        "extract",
        "field",
        "fileObject",
        "fileProperty",
        "fileSet",
        "format",
        "includes",
        "isLiveDataset",
        "jsonPath",
        "key",
        "md5",
        "parentField",
        "path",
        "recordSet",
        "references",
        "regex",
        "repeated",
        "replace",
        "separator",
        "source",
        "subField",
        "transform",
    ] {
        ctx[term] = json!(format!("cr:{term}"));
    }
    ctx
}

fn encoding(path: &str) -> &'static str {
    if path.ends_with(".parquet") {
        "application/x-parquet"
    } else {
        "text/markdown"
    }
}

fn file_object(f: &FileEntry) -> Value {
    json!({
        "@type": "cr:FileObject",
        "@id": f.path,
        "name": f.path,
        "contentUrl": f.path,
        "encodingFormat": encoding(&f.path),
        "contentSize": format!("{} B", f.bytes),
        "sha256": f.sha256,
    })
}

fn data_type(ty: &DataType) -> &'static str {
    match ty {
        DataType::Utf8 => "sc:Text",
        DataType::Boolean => "sc:Boolean",
        DataType::Float32 | DataType::Float64 => "sc:Float",
        _ => "sc:Integer",
    }
}

fn record_sets(c: &Content, files: &[FileEntry]) -> Vec<Value> {
    let dofs = dof_columns(c.raw.study.kinematics.convention);
    files
        .iter()
        .filter_map(|f| {
            let table = schema::Table::from_file_name(&f.path)?;
            let schema = table.schema(&dofs);
            let fields: Vec<Value> = schema
                .fields()
                .iter()
                .map(|field| {
                    let meta = field.metadata();
                    let mut v = json!({
                        "@type": "cr:Field",
                        "@id": format!("{table}/{}", field.name()),
                        "name": field.name(),
                        "description": meta.get("description").cloned().unwrap_or_default(),
                        "dataType": data_type(field.data_type()),
                        "source": {
                            "fileObject": { "@id": f.path },
                            "extract": { "column": field.name() },
                        },
                    });
                    if let Some(unit) = meta.get("unit").filter(|u| !u.is_empty()) {
                        v["unitText"] = json!(unit);
                    }
                    v
                })
                .collect();
            Some(json!({
                "@type": "cr:RecordSet",
                "@id": table.name(),
                "name": table.name(),
                "description": table.description(),
                "field": fields,
            }))
        })
        .collect()
}

fn rai(c: &Content) -> Vec<(&'static str, String)> {
    let study = &c.raw.study;
    let instruments: Vec<&str> = study.instruments.iter().map(|i| i.name.as_str()).collect();
    let agreement: Vec<String> = c
        .headline_agreement()
        .map(|a| format!("{}: {}", scope_name(&a.scope), agreement_line(a)))
        .collect();
    vec![
        (
            "rai:dataCollection",
            format!(
                "{} participants each emulated {} mobility conditions with resistance bands \
                 in a randomised order while their {} arm was recorded with OptiTrack \
                 Motive (marker set {}); {} users with a usable take.",
                c.raw.participants.len(),
                study.conditions.len(),
                schema::serde_name(&study.study.arm),
                study.markers.set,
                c.takes.len()
            ),
        ),
        ("rai:dataCollectionType", "Experiments".to_string()),
        (
            "rai:dataCollectionRawData",
            "Motive skeleton exports (takes table, with SHA-256 of every source file) and \
             item-level OT score sheets."
                .to_string(),
        ),
        (
            "rai:dataAnnotationProtocol",
            format!(
                "Two occupational therapists scored every session item by item: the live \
                 rater ran the session, the video rater scored the recording blind to the \
                 study purpose. Instruments: {}.",
                instruments.join("; ")
            ),
        ),
        (
            "rai:annotationsPerItem",
            "2 (live and video rater)".to_string(),
        ),
        (
            "rai:annotatorDemographics",
            "Two occupational therapists.".to_string(),
        ),
        (
            "rai:dataAnnotationAnalysis",
            format!("Cohen's kappa, live vs video — {}.", agreement.join("; ")),
        ),
        (
            "rai:dataPreprocessingProtocol",
            "Marker QC (docs/qc.md); ISB shoulder angles and elbow flexion in degrees \
             (docs/kinematics.md); implausible, gimbal-locked and incomplete frames flagged \
             and not fitted; one-class SVM fROM per user on a 40^4 joint grid (docs/from.md)."
                .to_string(),
        ),
        (
            "rai:personalSensitiveInformation",
            "Participants are pseudonymous (P01…). Only allow-listed demographics are \
             released: sex, five-year age band, height, handedness. No names, dates of birth \
             or record numbers. Health-related scores describe emulated, not real, \
             impairment."
                .to_string(),
        ),
        (
            "rai:dataLimitations",
            "Impairment is emulated with resistance bands by unimpaired participants; few \
             participants; right arm only; fROM models reflect one exploration task."
                .to_string(),
        ),
        (
            "rai:dataUseCases",
            "Learning fROM from clinical scores for robot-assisted caregiving; evaluation \
             with the splits of splits.parquet. Not for clinical diagnosis."
                .to_string(),
        ),
    ]
}

fn agreement(c: &Content) -> Value {
    Value::Array(
        c.headline_agreement()
            .map(|a| {
                let (scope, id) = match &a.scope {
                    Scope::Overall => ("overall", String::new()),
                    other => ("instrument", scope_name(other)),
                };
                json!({
                    "scope": scope,
                    "id": id,
                    "n": a.kappa.n,
                    "observedAgreement": a.kappa.observed,
                    "expectedAgreement": a.kappa.expected,
                    "kappa": a.kappa.kappa,
                    "kappaLinear": a.kappa.kappa_linear,
                    "kappaQuadratic": a.kappa.kappa_quadratic,
                    "band": a.band,
                })
            })
            .collect(),
    )
}
