//! Rules a parsed study.toml must satisfy beyond its types. Each failure is the key path
//! of the offending value and the rule it breaks.

use super::{Instrument, Study};
use std::collections::BTreeMap;

pub(super) type Failure = (String, String);

pub(super) fn check(study: &Study) -> Result<(), Failure> {
    check_info(study)?;
    check_conditions(study)?;
    check_instruments(study)?;
    check_markers(study)?;
    check_qc(study)?;
    check_release(study)?;
    check_free_text(study)
}

/// The study's prose enters the release (datasheet, Croissant, tables): none of it may
/// look like personal data. `dataset.creators`, `citation` and `contact` name people on
/// purpose, and are not read.
fn check_free_text(study: &Study) -> Result<(), Failure> {
    for (path, text) in prose(study) {
        let hits = crate::pii::scan(text, crate::pii::Text::Prose);
        if !hits.is_empty() {
            return fail(
                path,
                format!(
                    "the text looks like it holds {}; it enters the release's datasheet and \
                     Croissant: write it without personal data (docs/raw-study.md)",
                    hits.join(" and ")
                ),
            );
        }
    }
    Ok(())
}

/// Every free text of study.toml with its key path.
fn prose(study: &Study) -> Vec<(String, &str)> {
    let mut out = vec![
        ("study.name".to_string(), study.study.name.as_str()),
        (
            "study.description".to_string(),
            study.study.description.as_str(),
        ),
    ];
    let d = &study.dataset;
    let single = [
        ("generator", &d.generator),
        ("collected", &d.collected),
        ("funding", &d.funding),
        ("ethics", &d.ethics),
        ("consent", &d.consent),
        ("annotators", &d.annotators),
        ("maintenance", &d.maintenance),
    ];
    for (key, text) in single {
        if let Some(text) = text {
            out.push((format!("dataset.{key}"), text.as_str()));
        }
    }
    let lists = [
        ("intended_uses", &d.intended_uses),
        ("out_of_scope_uses", &d.out_of_scope_uses),
        ("limitations", &d.limitations),
        ("biases", &d.biases),
    ];
    for (key, texts) in lists {
        for (k, text) in texts.iter().enumerate() {
            out.push((format!("dataset.{key}[{k}]"), text.as_str()));
        }
    }
    for (c, condition) in study.conditions.iter().enumerate() {
        out.push((format!("conditions[{c}].label"), condition.label.as_str()));
        for (k, p) in condition.clinical_patterns.iter().enumerate() {
            out.push((
                format!("conditions[{c}].clinical_patterns[{k}]"),
                p.as_str(),
            ));
        }
    }
    for (i, inst) in study.instruments.iter().enumerate() {
        out.push((format!("instruments[{i}].name"), inst.name.as_str()));
        for (s, sub) in inst.subtests.iter().enumerate() {
            if let Some(label) = &sub.label {
                out.push((
                    format!("instruments[{i}].subtests[{s}].label"),
                    label.as_str(),
                ));
            }
            for (k, item) in sub.items.iter().enumerate() {
                out.push((
                    format!("instruments[{i}].subtests[{s}].items[{k}].label"),
                    item.label.as_str(),
                ));
            }
        }
    }
    out
}

fn fail<T>(path: impl Into<String>, rule: impl Into<String>) -> Result<T, Failure> {
    Err((path.into(), rule.into()))
}

/// Finds the first repeated value; returns (first index, repeat index).
fn first_duplicate<'a>(values: impl IntoIterator<Item = &'a str>) -> Option<(usize, usize)> {
    let mut seen = BTreeMap::new();
    for (i, v) in values.into_iter().enumerate() {
        if let Some(&first) = seen.get(v) {
            return Some((first, i));
        }
        seen.insert(v, i);
    }
    None
}

/// An SPDX licence id: letters, digits, `.`, `-` and `+`, such as `CC-BY-4.0`.
fn is_spdx_id(id: &str) -> bool {
    !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '+'))
}

fn check_info(study: &Study) -> Result<(), Failure> {
    if let Some(license) = study.dataset.license.as_deref().filter(|l| !is_spdx_id(l)) {
        return fail(
            "dataset.license",
            format!(
                "`{license}` is not an SPDX licence id such as `CC-BY-4.0` (spdx.org/licenses)"
            ),
        );
    }
    if study.dataset.generator.is_some() && !study.dataset.synthetic {
        return fail(
            "dataset.generator",
            "a generator is named but `synthetic` is not true: say `synthetic = true`, or drop the generator",
        );
    }
    let id = &study.study.dataset_id;
    let slug = !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_');
    if !slug {
        return fail(
            "study.dataset_id",
            format!("`{id}` must be a non-empty lowercase slug (a-z, 0-9, '-', '_')"),
        );
    }
    Ok(())
}

fn check_conditions(study: &Study) -> Result<(), Failure> {
    if study.conditions.is_empty() {
        return fail("conditions", "a study needs at least one condition");
    }
    let ids = study.conditions.iter().map(|c| c.id.0.as_str());
    if let Some((first, dup)) = first_duplicate(ids) {
        let id = &study.conditions[dup].id;
        return fail(
            format!("conditions[{dup}].id"),
            format!("duplicate condition id `{id}` (first declared at conditions[{first}].id)"),
        );
    }
    for (c, condition) in study.conditions.iter().enumerate() {
        if condition.id.0.trim().is_empty() {
            return fail(format!("conditions[{c}].id"), "condition id is empty");
        }
        for (b, band) in condition.bands.iter().enumerate() {
            for (key, anchor) in [("from", &band.from), ("to", &band.to)] {
                if !study.anchors.contains_key(anchor) {
                    let known: Vec<_> = study.anchors.keys().map(String::as_str).collect();
                    return fail(
                        format!("conditions[{c}].bands[{b}].{key}"),
                        format!(
                            "anchor `{anchor}` is not declared in [anchors] (declared: {})",
                            known.join(", ")
                        ),
                    );
                }
            }
        }
        let motions: Vec<String> = condition
            .restricts
            .iter()
            .map(|r| format!("{:?}", r.motion))
            .collect();
        if let Some((first, dup)) = first_duplicate(motions.iter().map(String::as_str)) {
            return fail(
                format!("conditions[{c}].restricts[{dup}].motion"),
                format!("motion already restricted at conditions[{c}].restricts[{first}]"),
            );
        }
    }
    Ok(())
}

fn check_instruments(study: &Study) -> Result<(), Failure> {
    let ids = study.instruments.iter().map(|i| i.id.as_str());
    if let Some((first, dup)) = first_duplicate(ids) {
        return fail(
            format!("instruments[{dup}].id"),
            format!("duplicate instrument id (first declared at instruments[{first}].id)"),
        );
    }
    let item_paths: Vec<(String, &str)> = study
        .instruments
        .iter()
        .enumerate()
        .flat_map(|(i, inst)| {
            inst.subtests.iter().enumerate().flat_map(move |(s, sub)| {
                sub.items.iter().enumerate().map(move |(k, item)| {
                    (
                        format!("instruments[{i}].subtests[{s}].items[{k}].id"),
                        item.id.as_str(),
                    )
                })
            })
        })
        .collect();
    if let Some((first, dup)) = first_duplicate(item_paths.iter().map(|(_, id)| *id)) {
        return fail(
            item_paths[dup].0.clone(),
            format!(
                "duplicate item id `{}` (first declared at {})",
                item_paths[dup].1, item_paths[first].0
            ),
        );
    }
    for (i, inst) in study.instruments.iter().enumerate() {
        check_instrument(i, inst)?;
    }
    Ok(())
}

fn check_scale(path: String, scale: &[u8]) -> Result<(), Failure> {
    if scale.is_empty() || scale.windows(2).any(|w| w[0] >= w[1]) {
        return fail(
            path,
            format!("scale {scale:?} must list at least one score, strictly increasing"),
        );
    }
    Ok(())
}

fn check_instrument(i: usize, inst: &Instrument) -> Result<(), Failure> {
    check_scale(format!("instruments[{i}].scale"), &inst.scale)?;
    if inst.subtests.is_empty() {
        return fail(
            format!("instruments[{i}].subtests"),
            "an instrument needs subtests",
        );
    }
    let subtest_ids = inst.subtests.iter().map(|s| s.id.as_str());
    if let Some((first, dup)) = first_duplicate(subtest_ids) {
        return fail(
            format!("instruments[{i}].subtests[{dup}].id"),
            format!(
                "duplicate subtest id (first declared at instruments[{i}].subtests[{first}].id)"
            ),
        );
    }
    for (s, sub) in inst.subtests.iter().enumerate() {
        let at = format!("instruments[{i}].subtests[{s}]");
        if sub.items.is_empty() {
            return fail(format!("{at}.items"), "a subtest needs items");
        }
        for (k, item) in sub.items.iter().enumerate() {
            if let Some(scale) = &item.scale {
                check_scale(format!("{at}.items[{k}].scale"), scale)?;
            }
        }
        let sum: u32 = sub.items.iter().map(|it| u32::from(it.max(inst))).sum();
        if sum != sub.max {
            return fail(
                format!("{at}.max"),
                format!(
                    "subtest `{}` declares max {} but its {} items' maxima sum to {sum}",
                    sub.id,
                    sub.max,
                    sub.items.len()
                ),
            );
        }
        let needs = if sub.shortcut == Some(super::Shortcut::Lyle) {
            2
        } else {
            1
        };
        if sub.shortcut.is_some() && sub.items.len() < needs {
            return fail(
                format!("{at}.shortcut"),
                format!("Lyle's shortcut needs at least {needs} items"),
            );
        }
    }
    if let Some(max) = inst.max {
        let sum: u32 = inst.subtests.iter().map(|s| s.max).sum();
        if sum != max {
            return fail(
                format!("instruments[{i}].max"),
                format!(
                    "instrument `{}` declares max {max} but its subtests' maxima sum to {sum}",
                    inst.id
                ),
            );
        }
    }
    Ok(())
}

fn check_markers(study: &Study) -> Result<(), Failure> {
    let markers = &study.markers;
    let labels = markers.labels.iter().map(String::as_str);
    if let Some((first, dup)) = first_duplicate(labels) {
        return fail(
            format!("markers.labels[{dup}]"),
            format!(
                "duplicate marker label `{}` (first at markers.labels[{first}])",
                markers.labels[dup]
            ),
        );
    }
    let mut placed: BTreeMap<&str, String> = BTreeMap::new();
    for (bone, on_bone) in &markers.segments {
        for (k, label) in on_bone.iter().enumerate() {
            let path = format!("markers.segments.{bone}[{k}]");
            if !markers.labels.contains(label) {
                return fail(path, format!("marker `{label}` is not in markers.labels"));
            }
            if let Some(prev) = placed.insert(label, path.clone()) {
                return fail(
                    path,
                    format!("marker `{label}` is already placed at {prev}"),
                );
            }
        }
    }
    for (k, label) in markers.labels.iter().enumerate() {
        if !placed.contains_key(label.as_str()) {
            return fail(
                format!("markers.labels[{k}]"),
                format!("marker `{label}` sits on no segment; add it to [markers.segments]"),
            );
        }
    }
    Ok(())
}

fn check_qc(study: &Study) -> Result<(), Failure> {
    let qc = &study.qc;
    if !(qc.min_marker_coverage > 0.0 && qc.min_marker_coverage <= 1.0) {
        return fail("qc.min_marker_coverage", "must be a fraction in (0, 1]");
    }
    let positive = [
        ("qc.max_gap_warning_s", qc.max_gap_warning_s),
        ("qc.max_gap_error_s", qc.max_gap_error_s),
        ("qc.slippage_mm", qc.slippage_mm),
        ("qc.swap_velocity_mm_s", qc.swap_velocity_mm_s),
        ("qc.quaternion_norm_tolerance", qc.quaternion_norm_tolerance),
        ("qc.frame_rate_tolerance", qc.frame_rate_tolerance),
    ];
    for (path, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return fail(path, format!("must be a positive number, got {value}"));
        }
    }
    if qc.max_gap_error_s < qc.max_gap_warning_s {
        return fail(
            "qc.max_gap_error_s",
            "must not be below qc.max_gap_warning_s",
        );
    }
    check_interval("qc.upper_arm_length_mm", qc.upper_arm_length_mm)
}

fn check_interval(path: &str, [lo, hi]: [f64; 2]) -> Result<(), Failure> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return fail(path, format!("[{lo}, {hi}] must be finite with min < max"));
    }
    Ok(())
}

fn check_release(study: &Study) -> Result<(), Failure> {
    let policy = &study.release;
    for (path, kappa) in [
        ("release.min_kappa", policy.min_kappa),
        ("release.min_kappa_error", policy.min_kappa_error),
    ] {
        if !(-1.0..=1.0).contains(&kappa) {
            return fail(path, format!("kappa {kappa} is outside [-1, 1]"));
        }
    }
    if policy.min_kappa_error > policy.min_kappa {
        return fail(
            "release.min_kappa_error",
            "the refusal threshold must not exceed the warning threshold release.min_kappa",
        );
    }
    if policy.benchmark_holdout_participants == 0 {
        return fail(
            "release.benchmark_holdout_participants",
            "the benchmark split must hold out at least one participant",
        );
    }
    for (k, marker) in policy.required_markers.iter().enumerate() {
        if !study.markers.labels.contains(marker) {
            return fail(
                format!("release.required_markers[{k}]"),
                format!("required marker `{marker}` is not in markers.labels"),
            );
        }
    }
    for dof in schema::Dof::ALL {
        check_interval(
            &format!("release.plausible_ranges.{}", dof.key()),
            policy.plausible_ranges.range(dof),
        )?;
    }
    Ok(())
}
