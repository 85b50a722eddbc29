//! datasheet.md: the sections of "Datasheets for Datasets" (Gebru et al. 2021), filled
//! from study.toml and from what the release measured.

use super::tables::band_text;
use super::Content;
use crate::splits::Scheme;
use ingest::study::DatasetStatement;
use ingest::study::KinematicsSource;
use schema::raw::SessionStatus;
use schema::serde_name;
use scores::kappa::ScopeAgreement;
use std::collections::BTreeMap;
use std::fmt::Write;

pub fn render(c: &Content, version: &str, date: Option<&str>) -> String {
    let mut md = String::new();
    let study = &c.raw.study;
    let _ = writeln!(md, "# Datasheet: {} {version}\n", study.study.name);
    if let Some(line) = synthetic_line(&study.dataset) {
        let _ = writeln!(md, "{line}\n");
    }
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
    section(
        &mut md,
        "Limitations and biases",
        &limitations(&study.dataset),
    );
    section(&mut md, "Distribution", &distribution(c));
    section(&mut md, "Maintenance", &maintenance(&study.dataset));
    md.truncate(md.trim_end().len());
    md.push('\n');
    md
}

/// The first thing a reader of a synthetic release's documents is told.
pub fn synthetic_line(d: &DatasetStatement) -> Option<String> {
    d.synthetic.then(|| {
        format!(
            "**Synthetic data**: made by {}, not recorded; no person took part and every \
             value is generated.",
            d.generator
                .as_deref()
                .unwrap_or("a generator the study does not name")
        )
    })
}

/// The study's answer as a sentence, or that study.toml does not give one.
fn stated(answer: Option<&str>, key: &str) -> String {
    let text = answer.map_or_else(
        || format!("not stated (study.toml `dataset.{key}`)"),
        |a| a.trim().to_string(),
    );
    if text.ends_with(['.', '!', '?']) {
        text
    } else {
        text + "."
    }
}

fn bullets(s: &mut String, title: &str, items: &[String], key: &str) {
    if items.is_empty() {
        let _ = writeln!(s, "- {title}: {}", stated(None, key));
        return;
    }
    let _ = writeln!(s, "- {title}:");
    for item in items {
        let _ = writeln!(s, "  - {item}");
    }
}

fn section(md: &mut String, title: &str, body: &str) {
    let _ = writeln!(md, "## {title}\n\n{}\n", body.trim_end());
}

fn motivation(c: &Content) -> String {
    let d = &c.raw.study.dataset;
    let creators = (!d.creators.is_empty()).then(|| d.creators.join(", "));
    format!(
        "{}\n\n- Created by: {}\n- Funding: {}\n",
        c.raw.study.study.description,
        stated(creators.as_deref(), "creators"),
        stated(d.funding.as_deref(), "funding")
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
    for group in c.raw.duplicate_groups() {
        let users: Vec<String> = group.users.iter().map(ToString::to_string).collect();
        let _ = writeln!(
            s,
            "- Declared duplicates: the takes of {} hold one recording — {}. Each of these \
             users carries it, so a split that puts one in train and another in test leaks it \
             (the participant-level schemes do not, when all are one participant's).",
            users.join(", "),
            group.reasons.join("; ")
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
    format!(
        "{}; age bands {}",
        sexes.join(", "),
        age_bands(c).join(", ")
    )
}

fn collection(c: &Content) -> String {
    let study = &c.raw.study;
    let d = &study.dataset;
    let mut s = String::new();
    let formats: BTreeMap<&str, usize> = c.takes.iter().fold(BTreeMap::new(), |mut m, t| {
        *m.entry(t.format.as_str()).or_default() += 1;
        m
    });
    let formats: Vec<String> = formats.iter().map(|(f, n)| format!("{n} × {f}")).collect();
    if d.synthetic {
        let _ = writeln!(
            s,
            "- Collected, ethics approval and consent: not applicable, the data was generated \
             and no person took part."
        );
    } else {
        let _ = writeln!(
            s,
            "- Collected: {}",
            stated(d.collected.as_deref(), "collected")
        );
        let _ = writeln!(
            s,
            "- Ethics approval: {}",
            stated(d.ethics.as_deref(), "ethics")
        );
        let _ = writeln!(s, "- Consent: {}", stated(d.consent.as_deref(), "consent"));
    }
    let _ = writeln!(
        s,
        "- Takes: {}; marker set {}; each participant's condition order is in the sessions \
         table.",
        formats.join(", "),
        study.markers.set
    );
    let _ = writeln!(
        s,
        "\nMarker QC ({} findings):\n",
        c.takes.iter().map(|t| t.findings.len()).sum::<usize>()
    );
    for ((check, severity), n) in qc_summary(c) {
        let _ = writeln!(s, "- {check} ({severity}): {n}");
    }
    let _ = writeln!(
        s,
        "\nScores: {} item scores from the raters {}; instruments: {}.\n\n- Annotators: {}",
        c.scores.scores.len(),
        raters(c).join(" and "),
        study
            .instruments
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join("; "),
        stated(d.annotators.as_deref(), "annotators")
    );
    s
}

/// The raters whose scores the release holds, by id.
pub fn raters(c: &Content) -> Vec<String> {
    let ids: std::collections::BTreeSet<String> = c
        .scores
        .scores
        .iter()
        .map(|s| format!("`{}`", serde_name(&s.rater)))
        .collect();
    ids.into_iter().collect()
}

fn qc_summary(c: &Content) -> BTreeMap<(&str, &'static str), usize> {
    let mut m = BTreeMap::new();
    for f in c.takes.iter().flat_map(|t| &t.findings) {
        *m.entry((f.check.name(), f.severity.name())).or_default() += 1;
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

fn preprocessing(c: &Content) -> String {
    let study = &c.raw.study;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "- Angles: convention `{}` (docs/kinematics.md), degrees, {}; frames with a missing \
         {}, at gimbal lock or outside the plausible ranges of study.toml are flagged and \
         not used for fitting.",
        serde_name(&study.kinematics.convention),
        match study.kinematics.source {
            KinematicsSource::Bones => "from the skeleton solve's bones",
            KinematicsSource::Markers =>
                "from the markers (Plug-in Gait joint centres and ISB frames, docs/design.md §5)",
        },
        match study.kinematics.source {
            KinematicsSource::Bones => "bone",
            KinematicsSource::Markers => "landmark",
        }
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
        let _ = writeln!(s, "- {}: {}", a.scope.label(), agreement_line(a));
    }
    s
}

fn uses(c: &Content) -> String {
    let d = &c.raw.study.dataset;
    let mut s = String::new();
    bullets(&mut s, "Intended uses", &d.intended_uses, "intended_uses");
    bullets(
        &mut s,
        "Out of scope",
        &d.out_of_scope_uses,
        "out_of_scope_uses",
    );
    let _ = writeln!(
        s,
        "\nThe classification set pairs each user's score vector σ with joint configurations \
         θ and the label of θ in the user's fROM. Splits (splits.parquet, docs/splits.md), \
         proven free of leakage when built and by `datagrace verify`:\n"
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
    s
}

fn limitations(d: &DatasetStatement) -> String {
    let mut s = String::new();
    bullets(&mut s, "Limitations", &d.limitations, "limitations");
    bullets(&mut s, "Known biases", &d.biases, "biases");
    s
}

fn distribution(c: &Content) -> String {
    let d = &c.raw.study.dataset;
    let mut s = String::from(
        "Parquet tables with manifest.json, SHA256SUMS (`sha256sum -c SHA256SUMS`), \
         croissant.json and this datasheet; `datagrace verify` checks them all.\n\n",
    );
    let _ = writeln!(s, "- Licence: {}", stated(d.license.as_deref(), "license"));
    let _ = writeln!(s, "- Published at: {}", stated(d.url.as_deref(), "url"));
    let _ = writeln!(
        s,
        "- Cite as: {}",
        stated(d.citation.as_deref(), "citation")
    );
    let _ = writeln!(s, "- Personal information: {}", personal_information(c));
    s
}

/// What the release holds about people, from its tables.
pub fn personal_information(c: &Content) -> String {
    format!(
        "participants are pseudonymous ids ({}); the only demographics released are the \
         allow-listed columns {} (age bands as the data has them: {}). Free text was checked \
         for names, contact details, dates and addresses.",
        c.raw.participants.len(),
        schema::raw::PARTICIPANT_COLUMNS[1..].join(", "),
        age_bands(c).join(", ")
    )
}

fn age_bands(c: &Content) -> Vec<&str> {
    let mut bands: Vec<&str> = c
        .raw
        .participants
        .iter()
        .map(|p| p.age_band.as_str())
        .collect();
    bands.sort_unstable();
    bands.dedup();
    bands
}

fn maintenance(d: &DatasetStatement) -> String {
    format!(
        "- Maintained by: {}\n- Contact: {}\n- Versions follow semantic versioning \
         (docs/release.md): major for removed tables, changed schemas or removed users; minor \
         for added data; patch for corrections. A published version is never overwritten; \
         CHANGELOG.md records every change.\n",
        stated(d.maintenance.as_deref(), "maintenance"),
        stated(d.contact.as_deref(), "contact")
    )
}
