//! A take's QC findings on a timeline: one lane per check, a bar per finding from its
//! first to its last frame, coloured by severity. The release report and the raw-study
//! report draw the same figure.

use super::svg::{escape, px, Axes, Figure};
use schema::agreement::Severity;
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq)]
pub struct QcMark {
    pub severity: Severity,
    pub check: String,
    pub marker: String,
    /// Frames of the take, from 0; a finding about the whole take has none.
    pub frames: Option<(i64, i64)>,
    pub message: String,
}

/// One take's findings, with how long the take is.
#[derive(Debug, Clone, PartialEq)]
pub struct QcTake {
    pub user: String,
    pub frames: u64,
    /// Frame rate, when known: the axis is then in seconds, else in frames.
    pub rate_hz: Option<f64>,
    pub marks: Vec<QcMark>,
}

const LANE: f64 = 15.0;

pub fn colour(severity: Severity) -> &'static str {
    match severity {
        Severity::Error => "#cf222e",
        Severity::Warning => "#d4a72c",
    }
}

/// Counts per check and severity, as the figure's text alternative gives them.
pub fn summary(marks: &[QcMark]) -> String {
    let mut counts: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    for m in marks {
        *counts.entry((&m.check, m.severity.name())).or_default() += 1;
    }
    let parts: Vec<String> = counts
        .iter()
        .map(|((check, severity), n)| format!("{check} ({severity}) {n}"))
        .collect();
    parts.join(", ")
}

/// The timeline figure of `take`, `width` px wide; a sentence when it has no findings.
pub fn timeline(take: &QcTake, width: f64) -> String {
    if take.marks.is_empty() {
        return format!(
            "<p class=\"note\">QC: no findings over the take's {} frames.</p>",
            take.frames
        );
    }
    let lanes: Vec<&str> = {
        let mut l: Vec<&str> = take.marks.iter().map(|m| m.check.as_str()).collect();
        l.sort();
        l.dedup();
        l
    };
    let (scale, unit) = match take.rate_hz {
        Some(rate) if rate > 0.0 => (1.0 / rate, "time (s)"),
        _ => (1.0, "frame"),
    };
    let span = take.frames.max(1) as f64 * scale;
    let height = 24.0 + LANE * lanes.len() as f64 + 36.0;
    let area = (110.0, 22.0, width - 130.0, LANE * lanes.len() as f64);
    let axes = Axes::new(area, (0.0, span), (0.0, lanes.len() as f64));
    let title = format!("QC findings of {}", take.user);
    let desc = format!(
        "{} findings over {} frames: {}.",
        take.marks.len(),
        take.frames,
        summary(&take.marks)
    );
    let mut fig = Figure::new(width, height, &title, &desc);
    fig.text(area.0, 13.0, "title", &title);
    for (k, lane) in lanes.iter().enumerate() {
        let y = area.1 + LANE * k as f64;
        if k % 2 == 1 {
            fig.rect(area.0, y, area.2, LANE, r##"fill="#f6f8fa""##);
        }
        fig.text(area.0 - 8.0, y + LANE * 0.7, "label end", lane);
    }
    for m in &take.marks {
        let k = lanes.iter().position(|l| *l == m.check).unwrap_or(0);
        let (first, last) = m.frames.unwrap_or((0, take.frames as i64 - 1));
        let x0 = axes.x.at(first as f64 * scale);
        let x1 = axes.x.at((last + 1) as f64 * scale).max(x0 + 2.0);
        let y = area.1 + LANE * k as f64 + 2.0;
        let what = if m.marker.is_empty() {
            m.message.clone()
        } else {
            format!("{}: {}", m.marker, m.message)
        };
        fig.push(&format!(
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{}"><title>{}</title></rect>"#,
            px(x0),
            px(y),
            px(x1 - x0),
            px(LANE - 4.0),
            colour(m.severity),
            escape(&what)
        ));
    }
    axes.draw_x(&mut fig, unit);
    let legend_x = width - 190.0;
    for (k, severity) in Severity::ALL.iter().rev().enumerate() {
        let x = legend_x + 90.0 * k as f64;
        fig.rect(
            x,
            5.0,
            10.0,
            10.0,
            &format!("fill=\"{}\"", colour(*severity)),
        );
        fig.text(x + 14.0, 14.0, "small", severity.name());
    }
    fig.finish()
}
