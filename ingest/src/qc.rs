//! Marker and take quality control with the thresholds of study.toml (`[qc]`,
//! `release.required_markers`). Every finding says its severity, the check, the marker and
//! frame range it concerns, the measured value and the threshold it broke.

use crate::study::Study;
use schema::Severity;
use serde::Serialize;
use takes::{is_present, MarkerKind, MarkerTrack, Take};

#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    pub severity: Severity,
    pub check: QcCheck,
    pub marker: Option<String>,
    pub first_frame: Option<i64>,
    pub last_frame: Option<i64>,
    pub value: f64,
    pub threshold: f64,
    pub message: String,
}

impl Finding {
    /// The unit of [`Finding::value`] and [`Finding::threshold`]: the check's.
    pub fn unit(&self) -> &'static str {
        self.check.unit()
    }
}

/// How a finding is written out (`validate --json`, a shard's part): its fields, then
/// its check's name and unit as text.
impl Serialize for Finding {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut f = serializer.serialize_struct("Finding", 9)?;
        f.serialize_field("severity", &self.severity)?;
        f.serialize_field("check", self.check.name())?;
        f.serialize_field("marker", &self.marker)?;
        f.serialize_field("first_frame", &self.first_frame)?;
        f.serialize_field("last_frame", &self.last_frame)?;
        f.serialize_field("value", &self.value)?;
        f.serialize_field("threshold", &self.threshold)?;
        f.serialize_field("unit", self.unit())?;
        f.serialize_field("message", &self.message)?;
        f.end()
    }
}

/// The QC checks, each once: its variant, its name, and the unit of its findings' value
/// and threshold.
macro_rules! qc_checks {
    ($($check:ident => $name:literal, $unit:literal;)*) => {
        /// A QC check (docs/qc.md), named as findings and the marker_qc table name it.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum QcCheck {
            $($check,)*
        }

        impl QcCheck {
            /// Every check.
            pub const ALL: &[QcCheck] = &[$(QcCheck::$check,)*];

            /// Its machine-readable name: `gap`, `coverage`, `swap`, ….
            pub fn name(self) -> &'static str {
                match self {
                    $(QcCheck::$check => $name,)*
                }
            }

            /// The unit of its findings' value and threshold (`mm`, `s`, `fraction`, …;
            /// none for a quaternion's norm).
            pub fn unit(self) -> &'static str {
                match self {
                    $(QcCheck::$check => $unit,)*
                }
            }
        }
    };
}

qc_checks! {
    FrameCount => "frame_count", "frames";
    DuplicateFrame => "duplicate_frame", "frame";
    FrameOrder => "frame_order", "frame";
    DroppedFrames => "dropped_frames", "frames";
    TimeOrder => "time_order", "s";
    RateMismatch => "rate_mismatch", "Hz";
    RequiredMarker => "required_marker", "markers";
    Coverage => "coverage", "fraction";
    Gap => "gap", "s";
    Slippage => "slippage", "mm";
    Swap => "swap", "frames";
    VelocitySpike => "velocity_spike", "mm/s";
    UnitSanity => "unit_sanity", "mm";
    QuaternionNorm => "quaternion_norm", "";
}

impl QcCheck {
    /// The check of this name, as a release or a shard writes it.
    pub fn parse(name: &str) -> Option<QcCheck> {
        QcCheck::ALL.iter().copied().find(|c| c.name() == name)
    }
}

impl std::fmt::Display for QcCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Per labelled marker: how much of the take it covers and where it is missing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarkerCoverage {
    pub label: String,
    pub coverage: f64,
    /// Runs of missing frames, as (first, last) frame numbers.
    #[serde(skip_serializing)]
    pub gaps: Vec<(i64, i64)>,
    pub gap_count: usize,
    pub longest_gap_frames: usize,
    pub longest_gap_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TakeQc {
    pub markers: Vec<MarkerCoverage>,
    pub findings: Vec<Finding>,
}

impl TakeQc {
    pub fn errors(&self) -> usize {
        errors_among(self.findings.iter().map(|f| f.severity))
    }

    pub fn warnings(&self) -> usize {
        self.findings.len() - self.errors()
    }
}

/// How many of these severities are errors.
pub fn errors_among(severities: impl Iterator<Item = Severity>) -> usize {
    severities.filter(|&s| s == Severity::Error).count()
}

/// A finding under construction.
fn finding(
    severity: Severity,
    check: QcCheck,
    value: f64,
    threshold: f64,
    message: String,
) -> Finding {
    Finding {
        severity,
        check,
        marker: None,
        first_frame: None,
        last_frame: None,
        value,
        threshold,
        message,
    }
}

impl Finding {
    fn on(mut self, marker: &str) -> Finding {
        self.marker = Some(marker.to_string());
        self
    }

    fn frames(mut self, first: i64, last: i64) -> Finding {
        self.first_frame = Some(first);
        self.last_frame = Some(last);
        self
    }
}

pub fn check_take(take: &Take, study: &Study) -> TakeQc {
    let mut findings = Vec::new();
    check_frames(take, study, &mut findings);
    let markers = check_markers(take, study, &mut findings);
    if take
        .markers
        .iter()
        .any(|m| m.kind == MarkerKind::BoneMarker)
    {
        check_against_solver(take, study, &mut findings);
    } else {
        check_segments(take, study, &mut findings);
    }
    check_velocity(take, study, &mut findings);
    check_units(take, study, &mut findings);
    check_quaternions(take, study, &mut findings);
    findings.sort_by_key(|f| (f.severity, f.first_frame));
    TakeQc { markers, findings }
}

fn check_frames(take: &Take, study: &Study, out: &mut Vec<Finding>) {
    let frames = &take.frames;
    if let Some(declared) = take.declared_frames {
        if declared != frames.len() as u64 {
            out.push(finding(
                Severity::Warning,
                QcCheck::FrameCount,
                frames.len() as f64,
                declared as f64,
                format!(
                    "the file declares {declared} exported frames but has {} rows; rows are used",
                    frames.len()
                ),
            ));
        }
    }
    let mut steps = Vec::new();
    for (i, w) in frames.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let time_step = take.times[i + 1] - take.times[i];
        if b == a {
            out.push(
                finding(
                    Severity::Error,
                    QcCheck::DuplicateFrame,
                    b as f64,
                    0.0,
                    format!("frame {b} appears twice"),
                )
                .frames(b, b),
            );
        } else if b < a {
            out.push(
                finding(
                    Severity::Error,
                    QcCheck::FrameOrder,
                    b as f64,
                    a as f64,
                    format!("frame {b} follows frame {a}"),
                )
                .frames(a, b),
            );
        } else if b > a + 1 {
            let missing = b - a - 1;
            out.push(
                finding(
                    Severity::Warning,
                    QcCheck::DroppedFrames,
                    missing as f64,
                    0.0,
                    format!("{missing} frame(s) missing between {a} and {b}"),
                )
                .frames(a + 1, b - 1),
            );
        }
        if time_step <= 0.0 {
            out.push(
                finding(
                    Severity::Error,
                    QcCheck::TimeOrder,
                    time_step,
                    0.0,
                    format!("time does not increase at frame {b}"),
                )
                .frames(b, b),
            );
        } else if b > a {
            steps.push(time_step / (b - a) as f64);
        }
    }
    if let Some(step) = median(&mut steps) {
        let measured = 1.0 / step;
        let relative = (measured - take.rate_hz).abs() / take.rate_hz;
        if relative > study.qc.frame_rate_tolerance {
            out.push(finding(
                Severity::Warning,
                QcCheck::RateMismatch,
                measured,
                take.rate_hz,
                format!(
                    "frame times give {measured:.3} Hz; the file declares {} Hz",
                    take.rate_hz
                ),
            ));
        }
    }
}

/// The value at position n/2 of the sorted values (the upper median), found without
/// sorting them all: a take's markers ask for it tens of times over every frame.
fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let middle = values.len() / 2;
    Some(*values.select_nth_unstable_by(middle, f64::total_cmp).1)
}

/// Runs of missing frames of a marker, as (first, last) row indices.
fn gaps_of(m: &MarkerTrack) -> Vec<(usize, usize)> {
    runs(m.position.iter().map(|p| !is_present(p)))
}

fn check_markers(take: &Take, study: &Study, out: &mut Vec<Finding>) -> Vec<MarkerCoverage> {
    let qc = &study.qc;
    let required = &study.release.required_markers;
    for label in required {
        if take.labeled_marker(label).is_none() {
            out.push(
                finding(
                    Severity::Error,
                    QcCheck::RequiredMarker,
                    0.0,
                    1.0,
                    format!("required marker `{label}` is not in the take"),
                )
                .on(label),
            );
        }
    }
    let seconds = |frames: usize| frames as f64 / take.rate_hz;
    take.markers
        .iter()
        .filter(|m| m.kind == MarkerKind::Labeled)
        .map(|m| {
            let is_required = required.contains(&m.label);
            let coverage = m.coverage();
            if coverage < qc.min_marker_coverage {
                let severity = if is_required { Severity::Error } else { Severity::Warning };
                out.push(
                    finding(
                        severity,
                        QcCheck::Coverage,
                        coverage,
                        qc.min_marker_coverage,
                        format!("marker `{}` is present in {:.1}% of frames", m.label, 100.0 * coverage),
                    )
                    .on(&m.label),
                );
            }
            let gaps = gaps_of(m);
            let longest = gaps.iter().copied().max_by_key(|(a, b)| b - a);
            let longest_frames = longest.map_or(0, |(a, b)| b - a + 1);
            if let Some((a, b)) = longest {
                let length = seconds(longest_frames);
                let severity = if is_required && length > qc.max_gap_error_s {
                    Some((Severity::Error, qc.max_gap_error_s))
                } else if length > qc.max_gap_warning_s {
                    Some((Severity::Warning, qc.max_gap_warning_s))
                } else {
                    None
                };
                if let Some((severity, threshold)) = severity {
                    out.push(
                        finding(
                            severity,
                            QcCheck::Gap,
                            length,
                            threshold,
                            format!("marker `{}` is missing for {length:.2} s ({longest_frames} frames)", m.label),
                        )
                        .on(&m.label)
                        .frames(take.frames[a], take.frames[b]),
                    );
                }
            }
            MarkerCoverage {
                label: m.label.clone(),
                coverage,
                gaps: gaps.iter().map(|&(a, b)| (take.frames[a], take.frames[b])).collect(),
                gap_count: gaps.len(),
                longest_gap_frames: longest_frames,
                longest_gap_s: seconds(longest_frames),
            }
        })
        .collect()
}

/// Frame-by-frame distance between two tracks; NaN where either is missing.
fn distances(a: &[[f64; 3]], b: &[[f64; 3]]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            if is_present(p) && is_present(q) {
                distance(p, q)
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// Median of the values that are not NaN.
fn median_present(values: &[f64]) -> Option<f64> {
    let mut present: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    median(&mut present)
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Pairs of labelled markers that ride on one bone.
fn segment_pairs<'a>(take: &'a Take, study: &Study) -> Vec<(&'a MarkerTrack, &'a MarkerTrack)> {
    let mut pairs = Vec::new();
    for labels in study.markers.segments.values() {
        let on: Vec<&MarkerTrack> = labels
            .iter()
            .filter_map(|l| take.labeled_marker(l))
            .collect();
        for (i, a) in on.iter().enumerate() {
            for b in &on[i + 1..] {
                pairs.push((*a, *b));
            }
        }
    }
    pairs
}

/// Runs of consecutive indices where `flag` holds, as (first, last).
fn runs(flags: impl Iterator<Item = bool>) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    let mut last = 0;
    for (i, f) in flags.enumerate() {
        last = i;
        match (f, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i - 1));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, last));
    }
    out
}

fn bone_marker<'a>(take: &'a Take, label: &str) -> Option<&'a MarkerTrack> {
    take.markers
        .iter()
        .find(|m| m.kind == MarkerKind::BoneMarker && m.label == label)
}

/// With the skeleton solver's expected marker positions (Bone Marker columns): a marker
/// that drifts from where its bone puts it has slipped; two markers of one bone that each
/// sit where the other is expected have swapped labels.
fn check_against_solver(take: &Take, study: &Study, out: &mut Vec<Finding>) {
    let limit = study.qc.slippage_mm;
    for m in take
        .markers
        .iter()
        .filter(|m| m.kind == MarkerKind::Labeled)
    {
        let Some(expected) = bone_marker(take, &m.label) else {
            continue;
        };
        let residual = distances(&m.position, &expected.position);
        let Some(reference) = median_present(&residual) else {
            continue;
        };
        for (s, e) in runs(residual.iter().map(|x| x - reference > limit)) {
            let worst = residual[s..=e]
                .iter()
                .fold(0.0, |a: f64, x| a.max(x - reference));
            out.push(
                finding(
                    Severity::Warning,
                    QcCheck::Slippage,
                    worst,
                    limit,
                    format!("marker `{}` sits {worst:.1} mm further from its solved position than usual", m.label),
                )
                .on(&m.label)
                .frames(take.frames[s], take.frames[e]),
            );
        }
    }
    for (a, b) in segment_pairs(take, study) {
        let (Some(ea), Some(eb)) = (bone_marker(take, &a.label), bone_marker(take, &b.label))
        else {
            continue;
        };
        let swapped = (0..take.frame_count()).map(|i| {
            let [pa, pb, qa, qb] = [
                &a.position[i],
                &b.position[i],
                &ea.position[i],
                &eb.position[i],
            ];
            [pa, pb, qa, qb].iter().all(|p| is_present(p))
                && distance(pa, qb) + distance(pb, qa) < 0.5 * (distance(pa, qa) + distance(pb, qb))
        });
        for (s, e) in runs(swapped) {
            push_swap(take, a, b, s, e, out);
        }
    }
}

fn push_swap(
    take: &Take,
    a: &MarkerTrack,
    b: &MarkerTrack,
    s: usize,
    e: usize,
    out: &mut Vec<Finding>,
) {
    let pair = format!("{}|{}", a.label, b.label);
    let (first, last) = (take.frames[s], take.frames[e]);
    out.push(
        finding(
            Severity::Warning,
            QcCheck::Swap,
            (e - s + 1) as f64,
            0.0,
            format!("markers {pair} exchange labels from frame {first} to {last}"),
        )
        .on(&pair)
        .frames(first, last),
    );
}

/// Without solver output: intra-segment distances (slippage) and label exchanges (swaps)
/// for each pair of markers on one bone.
fn check_segments(take: &Take, study: &Study, out: &mut Vec<Finding>) {
    let limit = study.qc.slippage_mm;
    for (a, b) in segment_pairs(take, study) {
        let pair = format!("{}|{}", a.label, b.label);
        let d = distances(&a.position, &b.position);
        let Some(reference) = median_present(&d) else {
            continue;
        };
        for (s, e) in runs(d.iter().map(|x| (x - reference).abs() > limit)) {
            let worst = d[s..=e]
                .iter()
                .map(|x| (x - reference).abs())
                .fold(0.0, f64::max);
            out.push(
                finding(
                    Severity::Warning,
                    QcCheck::Slippage,
                    worst,
                    limit,
                    format!(
                        "distance {pair} departs {worst:.1} mm from its median {reference:.1} mm"
                    ),
                )
                .on(&pair)
                .frames(take.frames[s], take.frames[e]),
            );
        }
        for (s, e) in exchanges(a, b) {
            push_swap(take, a, b, s, e, out);
        }
    }
}

/// Frame-index ranges during which two markers carry each other's labels: each exchange
/// is a frame where crossing the labels explains the motion far better than keeping them.
fn exchanges(a: &MarkerTrack, b: &MarkerTrack) -> Vec<(usize, usize)> {
    let mut events = Vec::new();
    for i in 1..a.position.len() {
        let (a0, a1, b0, b1) = (
            &a.position[i - 1],
            &a.position[i],
            &b.position[i - 1],
            &b.position[i],
        );
        if ![a0, a1, b0, b1].iter().all(|p| is_present(p)) {
            continue;
        }
        let straight = distance(a0, a1) + distance(b0, b1);
        let crossed = distance(a0, b1) + distance(b0, a1);
        if straight > 20.0 && crossed < 0.25 * straight {
            events.push(i);
        }
    }
    let end = a.position.len() - 1;
    events
        .chunks(2)
        .map(|c| (c[0], c.get(1).map_or(end, |&e| e - 1)))
        .collect()
}

fn check_velocity(take: &Take, study: &Study, out: &mut Vec<Finding>) {
    let limit = study.qc.swap_velocity_mm_s;
    for m in take
        .markers
        .iter()
        .filter(|m| m.kind == MarkerKind::Labeled)
    {
        let mut spikes = Vec::new();
        for i in 1..m.position.len() {
            let (p, q) = (&m.position[i - 1], &m.position[i]);
            let dt = take.times[i] - take.times[i - 1];
            if is_present(p) && is_present(q) && dt > 0.0 {
                let speed = distance(p, q) / dt;
                if speed > limit {
                    spikes.push((i, speed));
                }
            }
        }
        if let Some(&(first, _)) = spikes.first() {
            let last = spikes.last().unwrap().0;
            let fastest = spikes.iter().map(|s| s.1).fold(0.0, f64::max);
            out.push(
                finding(
                    Severity::Warning,
                    QcCheck::VelocitySpike,
                    fastest,
                    limit,
                    format!("marker `{}` jumps faster than {limit} mm/s in {} frame(s), up to {fastest:.0} mm/s", m.label, spikes.len()),
                )
                .on(&m.label)
                .frames(take.frames[first], take.frames[last]),
            );
        }
    }
}

/// Upper-arm length from the humerus and forearm bone origins, or from the shoulder and
/// elbow markers: it tells whether the declared length unit is believable.
fn check_units(take: &Take, study: &Study, out: &mut Vec<Finding>) {
    let a = &study.kinematics.alignment;
    let side = if a.humerus.bone.side() == Some(schema::Side::Left) {
        'L'
    } else {
        'R'
    };
    let bone_pair = take.skeletons().into_iter().find_map(|asset| {
        Some((
            take.bone(asset, a.humerus.bone.motive_name())?,
            take.bone(asset, a.forearm.bone.motive_name())?,
        ))
    });
    let (mut lengths, source): (Vec<f64>, &str) = if let Some((upper, fore)) = bone_pair {
        (
            upper
                .position
                .iter()
                .zip(&fore.position)
                .map(|(p, q)| distance(p, q))
                .collect(),
            "bones",
        )
    } else {
        let (sho, elb) = (
            take.labeled_marker(&format!("{side}SHO")),
            take.labeled_marker(&format!("{side}ELB")),
        );
        let (Some(sho), Some(elb)) = (sho, elb) else {
            return;
        };
        (
            sho.position
                .iter()
                .zip(&elb.position)
                .map(|(p, q)| distance(p, q))
                .collect(),
            "markers",
        )
    };
    lengths.retain(|x| !x.is_nan());
    let Some(length) = median(&mut lengths) else {
        return;
    };
    let [lo, hi] = study.qc.upper_arm_length_mm;
    if !(lo..=hi).contains(&length) {
        let declared = take.declared_unit.name();
        let shown = length / take.declared_unit.to_mm();
        out.push(finding(
            Severity::Error,
            QcCheck::UnitSanity,
            length,
            if length < lo { lo } else { hi },
            format!(
                "the upper arm ({source}) measures {shown:.4} {declared}, i.e. {length:.1} mm, outside [{lo}, {hi}] mm: \
                 are the Length Units right?"
            ),
        ));
    }
}

fn check_quaternions(take: &Take, study: &Study, out: &mut Vec<Finding>) {
    let tolerance = study.qc.quaternion_norm_tolerance;
    for track in take.bones.iter().chain(&take.rigid_bodies) {
        let worst = track
            .rotation
            .iter()
            .enumerate()
            .filter(|(_, q)| is_present(q))
            .map(|(i, q)| (i, (q.iter().map(|x| x * x).sum::<f64>().sqrt() - 1.0).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, deviation)) = worst.filter(|w| w.1 > tolerance) {
            let name = format!("{}:{}", track.asset, track.name);
            out.push(
                finding(
                    Severity::Warning,
                    QcCheck::QuaternionNorm,
                    deviation,
                    tolerance,
                    format!("`{name}` has a quaternion whose norm is off 1 by {deviation:.2e}"),
                )
                .on(&name)
                .frames(take.frames[i], take.frames[i]),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use takes::{LengthUnit, TakeFormat};

    const RATE: f64 = 120.0;

    fn study() -> Study {
        crate::recipes::datagrace().unwrap()
    }

    /// A take of `frames` (numbers as written) at 120 Hz with every required marker
    /// present and at rest: marker k at 50·k mm along x, the elbow 300 mm below the
    /// shoulder, so the upper arm measures a believable length.
    fn take(frames: Vec<i64>) -> Take {
        let rows = frames.len();
        let required = study().release.required_markers;
        let home = |k: usize, label: &str| match label {
            "RELB" => [0.0, -300.0, 0.0],
            "RSHO" => [0.0, 0.0, 0.0],
            _ => [50.0 * (k + 1) as f64, 0.0, 0.0],
        };
        let markers = required
            .iter()
            .enumerate()
            .map(|(k, label)| MarkerTrack {
                asset: None,
                label: label.clone(),
                kind: MarkerKind::Labeled,
                position: vec![home(k, label); rows],
            })
            .collect();
        Take {
            path: "t.csv".into(),
            format: TakeFormat::Trc,
            rate_hz: RATE,
            declared_frames: None,
            declared_unit: LengthUnit::Millimeters,
            start_time: None,
            times: frames.iter().map(|&f| f as f64 / RATE).collect(),
            frames,
            bones: vec![],
            rigid_bodies: vec![],
            markers,
            quality_columns: 0,
            warnings: vec![],
            subject_arms: Default::default(),
        }
    }

    /// Occludes marker `label` on `rows`.
    fn occlude(t: &mut Take, label: &str, rows: std::ops::Range<usize>) {
        let m = t.markers.iter_mut().find(|m| m.label == label).unwrap();
        m.position[rows].fill([f64::NAN; 3]);
    }

    fn checks(qc: &TakeQc) -> Vec<&str> {
        qc.findings.iter().map(|f| f.check.name()).collect()
    }

    fn the<'a>(qc: &'a TakeQc, check: &str) -> &'a Finding {
        qc.findings
            .iter()
            .find(|f| f.check.name() == check)
            .unwrap_or_else(|| panic!("no `{check}` finding in {:?}", checks(qc)))
    }

    #[test]
    fn the_median_is_the_middle_of_the_sorted_values() {
        for n in [1usize, 2, 3, 10, 1001] {
            let values: Vec<f64> = (0..n).map(|k| ((k * 7919) % 1013) as f64 - 500.0).collect();
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            assert_eq!(
                median(&mut values.clone()),
                Some(sorted[n / 2]),
                "{n} values"
            );
        }
        assert_eq!(median(&mut []), None);
    }

    #[test]
    fn runs_are_inclusive_row_ranges_including_one_at_the_end() {
        let flags = [false, true, true, false, true, false, true, true];
        assert_eq!(runs(flags.into_iter()), [(1, 2), (4, 4), (6, 7)]);
        assert_eq!(runs([false, false].into_iter()), []);
    }

    #[test]
    fn a_clean_take_has_no_findings_and_full_coverage() {
        let qc = check_take(&take((0..240).collect()), &study());
        assert_eq!(checks(&qc), Vec::<&str>::new());
        assert!(qc
            .markers
            .iter()
            .all(|m| m.coverage == 1.0 && m.gap_count == 0));
    }

    #[test]
    fn a_gap_is_reported_in_frame_numbers_and_graded_by_length() {
        let mut t = take((1000..1360).collect());
        // 0.6 s of RELB missing (rows 10..=81): longer than the 0.5 s warning, shorter
        // than the 2 s error for a required marker.
        occlude(&mut t, "RELB", 10..82);
        let qc = check_take(&t, &study());
        let gap = the(&qc, "gap");
        assert_eq!(gap.severity, Severity::Warning);
        assert_eq!(gap.marker.as_deref(), Some("RELB"));
        assert_eq!((gap.first_frame, gap.last_frame), (Some(1010), Some(1081)));
        assert!((gap.value - 72.0 / RATE).abs() < 1e-12);
        let relb = qc.markers.iter().find(|m| m.label == "RELB").unwrap();
        assert_eq!(relb.gaps, [(1010, 1081)]);
        assert_eq!(relb.longest_gap_frames, 72);
        assert!((relb.coverage - 288.0 / 360.0).abs() < 1e-12);
        // 80% coverage of a required marker is below the 90% minimum: an error.
        assert_eq!(the(&qc, "coverage").severity, Severity::Error);
    }

    #[test]
    fn a_long_gap_of_a_required_marker_is_an_error() {
        let mut t = take((0..600).collect());
        occlude(&mut t, "C7", 100..400); // 2.5 s
        let qc = check_take(&t, &study());
        assert_eq!(the(&qc, "gap").severity, Severity::Error);
        assert_eq!(the(&qc, "gap").threshold, 2.0);
    }

    #[test]
    fn a_missing_required_marker_is_an_error_naming_it() {
        let mut t = take((0..120).collect());
        t.markers.retain(|m| m.label != "RWRA");
        let qc = check_take(&t, &study());
        let f = the(&qc, "required_marker");
        assert_eq!(
            (f.severity, f.marker.as_deref()),
            (Severity::Error, Some("RWRA"))
        );
    }

    #[test]
    fn frame_numbering_defects_are_told_apart() {
        let dropped = check_take(&take(vec![0, 1, 2, 5, 6]), &study());
        let f = the(&dropped, "dropped_frames");
        assert_eq!((f.severity, f.value), (Severity::Warning, 2.0));
        assert_eq!((f.first_frame, f.last_frame), (Some(3), Some(4)));

        let mut twice = take(vec![0, 1, 1, 2]);
        twice.times = vec![0.0, 1.0 / RATE, 2.0 / RATE, 3.0 / RATE];
        assert_eq!(
            the(&check_take(&twice, &study()), "duplicate_frame").severity,
            Severity::Error
        );

        let backwards = check_take(&take(vec![0, 2, 1, 3]), &study());
        let f = the(&backwards, "frame_order");
        assert_eq!((f.first_frame, f.last_frame), (Some(2), Some(1)));
        assert!(checks(&backwards).contains(&"time_order"));
    }

    #[test]
    fn a_declared_frame_count_or_rate_the_rows_contradict_is_a_warning() {
        let mut t = take((0..100).collect());
        t.declared_frames = Some(830);
        t.rate_hz = 100.0;
        let qc = check_take(&t, &study());
        let count = the(&qc, "frame_count");
        assert_eq!((count.value, count.threshold), (100.0, 830.0));
        let rate = the(&qc, "rate_mismatch");
        assert!((rate.value - RATE).abs() < 1e-9, "{}", rate.value);
        assert_eq!(rate.threshold, 100.0);
    }

    #[test]
    fn a_marker_faster_than_the_swap_velocity_is_flagged_on_its_frames() {
        let mut t = take((0..120).collect());
        // 100 mm in one frame at 120 Hz is 12 m/s, three times the 4 m/s limit.
        t.markers[3].position[50][0] += 100.0;
        let qc = check_take(&t, &study());
        let f = the(&qc, "velocity_spike");
        assert_eq!(f.marker.as_deref(), Some(t.markers[3].label.as_str()));
        assert_eq!((f.first_frame, f.last_frame), (Some(50), Some(51)));
        assert!((f.value - 12_000.0).abs() < 1e-6, "{}", f.value);
    }
}
