//! datasheet.md: the sections of "Datasheets for Datasets" (Gebru et al. 2021), filled
//! from study.toml and from what the release measured.

use super::tables::band_text;
use super::Content;
use crate::splits::Scheme;
use ingest::qc::Severity;
use ingest::scores::kappa::{Scope, ScopeAgreement};
use schema::raw::SessionStatus;
use schema::serde_name;
use std::collections::BTreeMap;
use std::fmt::Write;

pub fn render(c: &Content, version: &str, date: Option<&str>) -> String {
    let mut md = String::new();
    let study = &c.raw.study;
    let _ = writeln!(md, "# Datasheet: {} {version}\n", study.study.name);
    if let Some(d) = date {
        let _ = writeln!(md, "Released {d}.\n");
    }
    section(&mut md, "Motivation", &motivation(c));
    section(&mut md, "Composition", &composition(c));
    section(&mut md, "Collection process", &collection(c));
    section(
        &mut md,
        "Preprocessing, cleaning and labelling",
        &preprocessing(c),
    );
    section(&mut md, "Uses", &uses(c));
    section(&mut md, "Distribution", &distribution(c));
    section(&mut md, "Maintenance", MAINTENANCE);
    md.truncate(md.trim_end().len());
    md.push('\n');
    md
}

fn section(md: &mut String, title: &str, body: &str) {
    let _ = writeln!(md, "## {title}\n\n{}\n", body.trim_end());
}

fn motivation(c: &Content) -> String {
    format!(
        "{}\n\nThe dataset supports learning a person's functional range of motion (fROM) \
         from clinical scores for robot-assisted caregiving: each user's joint-space fROM, \
         completed by a one-class SVM, is paired with the user's item-level OT score \
         vector σ.\n",
        c.raw.study.study.description
    )
}

fn composition(c: &Content) -> String {
    let study = &c.raw.study;
    let mut s = String::new();
    let participants = c.raw.participants.len();
    let excluded: Vec<_> = c
        .raw
        .sessions
        .iter()
        .filter(|x| x.status == SessionStatus::Excluded)
        .collect();
    let _ = writeln!(
        s,
        "- {participants} participants × {} conditions; {} users (participant-condition \
         pairs) with a usable take.",
        study.conditions.len(),
        c.takes.len()
    );
    for x in &excluded {
        let _ = writeln!(
            s,
            "- Excluded: {}-{} — {}.",
            x.participant_id, x.condition_id, x.reason
        );
    }
    let _ = writeln!(
        s,
        "- {} frames of {} arm joint angles, {} of them usable for fROM fitting.",
        c.frames(),
        serde_name(&study.study.arm),
        c.usable_frames()
    );
    let _ = writeln!(s, "- Demographics: {}.", demographics(c));
    let _ = writeln!(s, "\nConditions (resistance-band configurations):\n");
    for cond in &study.conditions {
        let bands: Vec<String> = cond.bands.iter().map(band_text).collect();
        let _ = writeln!(
            s,
            "- {} {}: {}; resembles {}.",
            cond.id,
            cond.label,
            if bands.is_empty() {
                "no bands".to_string()
            } else {
                bands.join(", ")
            },
            cond.clinical_patterns.join("; ")
        );
    }
    let _ = writeln!(
        s,
        "\nTables: {}. Every column carries a unit and a description in its Arrow field \
         metadata.",
        schema::Table::ALL.map(|t| t.name()).join(", ")
    );
    s
}

fn demographics(c: &Content) -> String {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for p in &c.raw.participants {
        *counts.entry(serde_name(&p.sex)).or_default() += 1;
    }
    let sexes: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    let mut bands: Vec<&str> = c
        .raw
        .participants
        .iter()
        .map(|p| p.age_band.as_str())
        .collect();
    bands.sort_unstable();
    bands.dedup();
    format!("{}; age bands {}", sexes.join(", "), bands.join(", "))
}

fn collection(c: &Content) -> String {
    let study = &c.raw.study;
    let mut s = String::new();
    let formats: BTreeMap<&str, usize> = c.takes.iter().fold(BTreeMap::new(), |mut m, t| {
        *m.entry(t.format.as_str()).or_default() += 1;
        m
    });
    let formats: Vec<String> = formats.iter().map(|(f, n)| format!("{n} × {f}")).collect();
    let _ = writeln!(
        s,
        "Motion capture: OptiTrack Motive skeleton exports ({}), marker set {}. Each \
         participant performed every condition in a randomised order (sessions table).",
        formats.join(", "),
        study.markers.set
    );
    let _ = writeln!(
        s,
        "\nMarker QC ({} findings):\n",
        c.takes.iter().map(|t| t.qc.findings.len()).sum::<usize>()
    );
    for ((check, severity), n) in qc_summary(c) {
        let _ = writeln!(s, "- {check} ({severity}): {n}");
    }
    let _ = writeln!(
        s,
        "\nScores: {} item scores by two occupational therapists per session — `live` (ran \
         the session) and `video` (a second OT, blind to the study purpose, scoring the \
         recording). Instruments: {}.",
        c.scores.scores.len(),
        study
            .instruments
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    );
    s
}

fn qc_summary(c: &Content) -> BTreeMap<(&'static str, &'static str), usize> {
    let mut m = BTreeMap::new();
    for f in c.takes.iter().flat_map(|t| &t.qc.findings) {
        let severity = if f.severity == Severity::Error {
            "error"
        } else {
            "warning"
        };
        *m.entry((f.check, severity)).or_default() += 1;
    }
    m
}

/// `κ 0.912 (almost perfect), linear 0.95, quadratic 0.97, n 1204`.
pub fn agreement_line(a: &ScopeAgreement) -> String {
    let num = |v: Option<f64>| v.map_or("undefined".to_string(), |k| format!("{k:.3}"));
    format!(
        "κ {}{}, linear {}, quadratic {}, n {}",
        num(a.kappa.kappa),
        a.band.map_or(String::new(), |b| format!(" ({b})")),
        num(a.kappa.kappa_linear),
        num(a.kappa.kappa_quadratic),
        a.kappa.n
    )
}

pub fn scope_name(scope: &Scope) -> String {
    match scope {
        Scope::Overall => "all items".to_string(),
        Scope::Instrument(i) | Scope::Participant(i) | Scope::Item(i) => i.clone(),
    }
}

fn preprocessing(c: &Content) -> String {
    let study = &c.raw.study;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "- Angles: convention `{}` (docs/kinematics.md), degrees; frames with a missing \
         bone, at gimbal lock or outside the plausible ranges of study.toml are flagged and \
         not used for fitting.",
        serde_name(&study.kinematics.convention)
    );
    let _ = writeln!(
        s,
        "- fROM: one-class SVM per user (RBF, γ {}, ν {}); Θ_bound mesh {}⁴ = {} points; \
         Θ_union (inside at least one user's fROM) {} points; labels for every user × \
         Θ_union point.",
        c.models.first().map_or(0.0, |m| m.gamma),
        c.models.first().map_or(0.0, |m| m.nu),
        c.mesh.steps,
        c.mesh.len(),
        c.labelling.union.len()
    );
    let _ = writeln!(
        s,
        "- Score vectors σ: the `{}` rater's item scores divided by each item's maximum; \
         ARAT items skipped by Lyle's shortcut are filled and marked.",
        study.release.sigma_rater
    );
    let _ = writeln!(
        s,
        "\nInter-rater agreement (Cohen's kappa, live vs video):\n"
    );
    for a in c.headline_agreement() {
        let _ = writeln!(s, "- {}: {}", scope_name(&a.scope), agreement_line(a));
    }
    s
}

fn uses(c: &Content) -> String {
    let mut s = String::from(
        "Learning a map from clinical scores σ to fROM membership of joint configurations \
         (the classification set: [σ_u ; θ] → label). Splits (splits.parquet, \
         docs/splits.md), proven free of leakage when built and by `datagrace verify`:\n\n",
    );
    for scheme in Scheme::ALL {
        let folds: std::collections::BTreeSet<_> = c
            .splits
            .iter()
            .filter(|a| a.scheme == scheme)
            .map(|a| (a.seed, a.fold))
            .collect();
        let _ = writeln!(s, "- {}: {} folds", scheme.name(), folds.len());
    }
    let _ = writeln!(
        s,
        "\nNot for clinical diagnosis: conditions are emulated with resistance bands by \
         unimpaired participants, and the fROM models are fitted to a short exploration \
         task."
    );
    s
}

fn distribution(c: &Content) -> String {
    let info = &c.raw.study.study;
    let mut s = String::from(
        "Parquet tables with manifest.json, SHA256SUMS (`sha256sum -c SHA256SUMS`), \
         croissant.json and this datasheet; `datagrace verify` checks them all.\n",
    );
    if let Some(l) = &info.license {
        let _ = writeln!(s, "\nLicence: {l}.");
    }
    if let Some(u) = &info.url {
        let _ = writeln!(s, "\nPublished at {u}.");
    }
    if let Some(cite) = &info.cite_as {
        let _ = writeln!(s, "\nCite as: {cite}");
    }
    s.push_str(
        "\nPersonal information: participants are pseudonymous (P01…); only allow-listed \
         demographics (sex, five-year age band, height, handedness) are released.\n",
    );
    s
}

const MAINTENANCE: &str = "Versions follow semantic versioning (docs/release.md): major for \
removed tables, changed schemas or removed users; minor for added data; patch for \
corrections. A published version is never overwritten; CHANGELOG.md records every change.\n";
