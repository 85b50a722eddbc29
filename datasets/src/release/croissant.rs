//! croissant.json: Croissant 1.0 metadata (mlcommons.org/croissant/1.0) with the RAI
//! extension — a FileObject with SHA-256 per file, a RecordSet per table with typed,
//! unit-carrying fields, and the responsible-AI fields, inter-rater agreement as numbers.

use super::datasheet::{agreement_line, personal_information, raters, synthetic_line};
use super::Content;
use arrow_schema::DataType;
use ingest::angle_series::dof_columns;
use schema::manifest::FileEntry;
use serde_json::{json, Map, Value};

pub const CROISSANT_SPEC: &str = "http://mlcommons.org/croissant/1.0";
pub const RAI_SPEC: &str = "http://mlcommons.org/croissant/RAI/1.0";
/// The namespace of properties Croissant has no term for (agreement as numbers).
pub const DATAGRACE_NS: &str = "https://datagrace.github.io/ns/";

/// `files`: the files the metadata describes (tables and the datasheet), already written.
pub fn render(c: &Content, version: &str, date: Option<&str>, files: &[FileEntry]) -> String {
    let info = &c.raw.study.study;
    let d = &c.raw.study.dataset;
    let mut doc = Map::new();
    doc.insert("@context".into(), context());
    doc.insert("@type".into(), json!("sc:Dataset"));
    doc.insert("conformsTo".into(), json!([CROISSANT_SPEC, RAI_SPEC]));
    doc.insert("name".into(), json!(info.dataset_id));
    doc.insert("alternateName".into(), json!(info.name));
    let description = match synthetic_line(d) {
        Some(line) => format!("{} {}", line.replace("**", ""), info.description),
        None => info.description.clone(),
    };
    doc.insert("description".into(), json!(description));
    doc.insert("version".into(), json!(version));
    doc.insert("isLiveDataset".into(), json!(false));
    if !d.creators.is_empty() {
        let creators: Vec<Value> = d
            .creators
            .iter()
            .map(|name| json!({"@type": "sc:Person", "name": name}))
            .collect();
        doc.insert("creator".into(), Value::Array(creators));
    }
    let optional = [
        ("datePublished", date.map(str::to_string)),
        (
            "license",
            d.license
                .as_ref()
                .map(|l| format!("https://spdx.org/licenses/{l}.html")),
        ),
        ("url", d.url.clone()),
        ("citeAs", d.citation.clone()),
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

/// The RAI fields: the study's statements where it makes them, measured facts otherwise;
/// a field the study leaves out is left out.
fn rai(c: &Content) -> Vec<(&'static str, String)> {
    let study = &c.raw.study;
    let d = &study.dataset;
    let instruments: Vec<&str> = study.instruments.iter().map(|i| i.name.as_str()).collect();
    let agreement: Vec<String> = c
        .headline_agreement()
        .map(|a| format!("{}: {}", a.scope.label(), agreement_line(a)))
        .collect();
    let formats: std::collections::BTreeSet<&str> =
        c.takes.iter().map(|t| t.format.as_str()).collect();
    let raters = raters(c);
    let collected = d
        .collected
        .as_ref()
        .map_or(String::new(), |p| format!(" Collected {p}."));
    let mut out = vec![
        (
            "rai:dataCollection",
            format!(
                "{} participants × {} conditions of study.toml, {} arm, marker set {}; {} users \
                 with a usable take ({}).{collected}",
                c.raw.participants.len(),
                study.conditions.len(),
                schema::serde_name(&study.study.arm),
                study.markers.set,
                c.takes.len(),
                formats.into_iter().collect::<Vec<_>>().join(", ")
            ),
        ),
        (
            "rai:dataCollectionRawData",
            format!(
                "Takes (takes table, with the SHA-256 of every source file) and item-level \
                 score sheets of the raters {}.",
                raters.join(", ")
            ),
        ),
        (
            "rai:dataAnnotationProtocol",
            format!(
                "Item-level scores of {} for every session by the raters {}.{}",
                instruments.join("; "),
                raters.join(" and "),
                d.annotators
                    .as_ref()
                    .map_or(String::new(), |a| format!(" {a}"))
            ),
        ),
        (
            "rai:annotationsPerItem",
            format!("{} ({})", raters.len(), raters.join(", ")),
        ),
        (
            "rai:dataAnnotationAnalysis",
            format!(
                "Cohen's kappa between the raters — {}.",
                agreement.join("; ")
            ),
        ),
        (
            "rai:dataPreprocessingProtocol",
            format!(
                "Marker QC (docs/qc.md); joint angles in degrees, convention {} \
                 (docs/kinematics.md); implausible, gimbal-locked and incomplete frames flagged \
                 and not fitted; one-class SVM fROM per user on a {}^4 joint grid (docs/from.md).",
                schema::serde_name(&study.kinematics.convention),
                c.mesh.steps
            ),
        ),
        ("rai:personalSensitiveInformation", personal_information(c)),
    ];
    let joined = |items: &[String]| (!items.is_empty()).then(|| items.join(" "));
    let uses = match (joined(&d.intended_uses), joined(&d.out_of_scope_uses)) {
        (Some(u), Some(o)) => Some(format!("{u} Out of scope: {o}")),
        (u, o) => u.or(o.map(|o| format!("Out of scope: {o}"))),
    };
    let stated = [
        ("rai:annotatorDemographics", d.annotators.clone()),
        ("rai:dataLimitations", joined(&d.limitations)),
        ("rai:dataBiases", joined(&d.biases)),
        ("rai:dataUseCases", uses),
        ("rai:dataReleaseMaintenancePlan", d.maintenance.clone()),
    ];
    out.extend(stated.into_iter().filter_map(|(k, v)| Some((k, v?))));
    out
}

fn agreement(c: &Content) -> Value {
    Value::Array(
        c.headline_agreement()
            .map(|a| {
                let (scope, id) = (a.scope.kind(), a.scope.id());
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
