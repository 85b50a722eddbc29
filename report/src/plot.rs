//! `datagrace plot`: figures of a release as SVG files, drawn by the report's SVG writer
//! (`svg.rs`). Per user, 2-D slices of the fROM — the user's SVM decision on a fine grid
//! over Θ_bound with the other two DOFs at the median of the user's usable frames, inside
//! shaded, and the frames on top — and the QC findings of the user's take; for the
//! release, the inter-rater agreement. Each figure carries its numbers as a text
//! alternative and the same input gives the same bytes.

use super::png::{data_uri, Rgba};
use super::svg::{escape, px, Axes, Figure};
use arrow_array::{Array, Float64Array, StringArray};
use release_reader::read::Release;
use release_reader::scan::{cell_at, column, nullable_column, numbered};
use release_views::takes::{read_takes, UserTake};
use release_views::ResearchError;
use schema::agreement::{Scope, Severity};
use schema::output::StagedFile;
use schema::tables::{CHECK, SCOPE, SCOPE_ID, SEVERITY, USER_ID};
use schema::Table;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Cells per axis of a slice.
const CELLS: usize = 120;
/// A slice's plotting area: left, top, width, height (px).
const SLICE_AREA: (f64, f64, f64, f64) = (72.0, 44.0, 420.0, 360.0);
/// Inside the fROM, and the frames drawn on it.
const INSIDE: Rgba = [190, 230, 200, 255];
const FRAME_COLOUR: &str = "#283c96";

/// The pairs of DOFs a user's fROM is sliced on (indices into the release's DOFs).
const SLICES: [(usize, usize); 2] = [(1, 3), (0, 1)];

/// Writes every figure of `user` (and the kappa figure) into `out`; returns the files.
pub fn plot_user(
    release_dir: &Path,
    user: &str,
    out: &Path,
) -> Result<Vec<PathBuf>, ResearchError> {
    let release = Release::open(release_dir)?;
    let take = read_takes(&release, &[user])?.remove(0);
    let dofs = take.dofs.clone();
    let bounds = theta_bound(&release, &dofs)?;
    std::fs::create_dir_all(out).map_err(|e| ResearchError::io(out, e))?;
    let mut written = Vec::new();
    for (a, b) in SLICES {
        let name = format!("{user}_from_{}_{}", short(&dofs[a]), short(&dofs[b]));
        written.push(write_figure(out, &name, slice(&take, &bounds, a, b))?);
    }
    let qc = Bars {
        title: format!("marker QC findings, {user}"),
        value_label: "findings (count)",
        bars: qc_counts(&release, user)?,
        series: &SEVERITIES,
        counts: true,
    };
    written.push(write_figure(out, &format!("{user}_qc"), bar_chart(&qc))?);
    let kappa = Bars {
        title: "inter-rater agreement, live vs video rater".into(),
        value_label: "Cohen's kappa",
        bars: kappa_rows(&release)?,
        series: &WEIGHTING_NAMES,
        counts: false,
    };
    written.push(write_figure(out, "kappa", bar_chart(&kappa))?);
    Ok(written)
}

/// A horizontal bar chart: one labelled bar per row, its value written at its end, and
/// the colour naming its series (a legend says which).
struct Bars {
    title: String,
    value_label: &'static str,
    bars: Vec<Bar>,
    series: &'static [&'static str],
    /// Whole numbers: the values are written without decimals.
    counts: bool,
}

struct Bar {
    label: String,
    value: f64,
    /// Index into [`Bars::series`].
    series: usize,
}

/// Series colours, in order (colour-blind safe: Okabe–Ito blue, orange, bluish green).
const SERIES_COLOURS: [&str; 3] = ["#0072b2", "#e69f00", "#009e73"];

/// The QC bars' series, in legend order; a finding's series is its severity's place here.
const SEVERITY_SERIES: [Severity; 2] = [Severity::Warning, Severity::Error];
const SEVERITIES: [&str; 2] = [SEVERITY_SERIES[0].name(), SEVERITY_SERIES[1].name()];

/// Agreement columns, the legend's name for each, and the suffix of a bar's label.
const WEIGHTINGS: [(&str, &str, &str); 3] = [
    ("kappa", "unweighted", ""),
    ("kappa_linear", "linearly weighted", " (linear)"),
    ("kappa_quadratic", "quadratically weighted", " (quadratic)"),
];
const WEIGHTING_NAMES: [&str; 3] = [WEIGHTINGS[0].1, WEIGHTINGS[1].1, WEIGHTINGS[2].1];

fn short(dof: &str) -> &str {
    dof.strip_suffix("_deg").unwrap_or(dof)
}

/// Writes `figure` as `dir/name.svg`, whole or not at all.
fn write_figure(dir: &Path, name: &str, figure: Figure) -> Result<PathBuf, ResearchError> {
    let path = dir.join(format!("{name}.svg"));
    let staged = StagedFile::beside(&path)?;
    std::fs::File::create(staged.path())
        .and_then(|mut f| f.write_all(figure.standalone().as_bytes()))
        .map_err(|e| ResearchError::io(&path, e))?;
    staged.publish()?;
    Ok(path)
}

/// Per-DOF [min, max] of the release's Θ_bound mesh.
pub(crate) fn theta_bound(
    release: &Release,
    dofs: &[String],
) -> Result<Vec<(f64, f64)>, ResearchError> {
    let columns: Vec<&str> = dofs.iter().map(String::as_str).collect();
    let mut bounds = vec![(f64::INFINITY, f64::NEG_INFINITY); dofs.len()];
    let (path, batches) = release.checked_batches(Table::Grid, &columns)?;
    for batch in batches {
        let batch = batch?;
        for (d, name) in dofs.iter().enumerate() {
            for v in column::<Float64Array>(&path, &batch, name)?.values() {
                bounds[d] = (bounds[d].0.min(*v), bounds[d].1.max(*v));
            }
        }
    }
    if bounds.iter().any(|(lo, hi)| lo > hi) {
        return Err(ResearchError::refused(&path, "the grid table is empty"));
    }
    Ok(bounds)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// The user's fROM on DOFs `a` (x) and `b` (y) over Θ_bound, the other two DOFs at the
/// median of the usable frames: the SVM's inside shaded, the usable frames as dots.
fn slice(take: &UserTake, bounds: &[(f64, f64)], a: usize, b: usize) -> Figure {
    let usable: Vec<[f64; 4]> = take
        .angles
        .iter()
        .zip(&take.usable)
        .filter_map(|(v, u)| v.filter(|_| *u))
        .collect();
    let fixed: [f64; 4] = std::array::from_fn(|d| median(usable.iter().map(|v| v[d]).collect()));
    let ((x0, x1), (y0, y1)) = (bounds[a], bounds[b]);
    let (dx, dy) = ((x1 - x0) / CELLS as f64, (y1 - y0) / CELLS as f64);
    // Rows from the top (high y) down, as the image is drawn.
    let pixels: Vec<Rgba> = (0..CELLS * CELLS)
        .map(|k| {
            let (i, j) = (k % CELLS, CELLS - 1 - k / CELLS);
            let mut p = fixed;
            (p[a], p[b]) = (x0 + (i as f64 + 0.5) * dx, y0 + (j as f64 + 0.5) * dy);
            if take.model.decision(&p) > 0.0 {
                INSIDE
            } else {
                [0, 0, 0, 0]
            }
        })
        .collect();
    let inside = pixels.iter().filter(|p| **p == INSIDE).count();
    let (na, nb) = (short(&take.dofs[a]), short(&take.dofs[b]));
    let others: Vec<String> = (0..4)
        .filter(|d| *d != a && *d != b)
        .map(|d| format!("{} {:.0}°", short(&take.dofs[d]), fixed[d]))
        .collect();
    let title = format!("fROM of {} ({})", take.user_id, others.join(", "));
    let desc = format!(
        "{}'s fROM on {na} (x, {x0:.0}…{x1:.0}°) and {nb} (y, {y0:.0}…{y1:.0}°) with {}: \
         {inside} of {} cells inside (SVM decision > 0); {} usable frames drawn.",
        take.user_id,
        others.join(", "),
        CELLS * CELLS,
        usable.len()
    );
    let area = SLICE_AREA;
    let axes = Axes::new(area, (x0, x1), (y0, y1));
    let mut fig = Figure::new(
        area.0 + area.2 + 24.0,
        area.1 + area.3 + 56.0,
        &title,
        &desc,
    );
    fig.text(area.0, 18.0, "title", &title);
    fig.image(area, &data_uri(CELLS, CELLS, &pixels));
    let dots: String = usable
        .iter()
        .map(|v| format!("M{} {}h0", px(axes.x.at(v[a])), px(axes.y.at(v[b]))))
        .collect();
    fig.push(&format!(
        r#"<path stroke="{FRAME_COLOUR}" stroke-width="2.4" stroke-linecap="round" d="{dots}"/>"#
    ));
    axes.draw(&mut fig, &format!("{na} (deg)"), &format!("{nb} (deg)"));
    let legend = [
        (
            format!(
                r##"<rect width="12" height="10" fill="rgb({},{},{})"/>"##,
                INSIDE[0], INSIDE[1], INSIDE[2]
            ),
            "inside the fROM (SVM decision > 0)",
        ),
        (
            format!(r#"<circle cx="6" cy="5" r="2.4" fill="{FRAME_COLOUR}"/>"#),
            "usable frames",
        ),
    ];
    draw_legend(
        &mut fig,
        axes.right() - LEGEND_WIDTH - 8.0,
        axes.top() + 8.0,
        &legend,
    );
    fig
}

const LEGEND_WIDTH: f64 = 236.0;
const LEGEND_ROW: f64 = 16.0;

fn legend_height(entries: usize) -> f64 {
    if entries == 0 {
        0.0
    } else {
        LEGEND_ROW * entries as f64 + 8.0
    }
}

/// A boxed legend at (`x`, `y`): each swatch (markup drawn in a 12 × 10 box) with its name.
fn draw_legend(fig: &mut Figure, x: f64, y: f64, entries: &[(String, &str)]) {
    fig.rect(
        x,
        y,
        LEGEND_WIDTH,
        legend_height(entries.len()),
        r##"fill="#fff" fill-opacity="0.85" stroke="#57606a""##,
    );
    for (k, (swatch, name)) in entries.iter().enumerate() {
        let top = y + 6.0 + LEGEND_ROW * k as f64;
        fig.push(&format!(
            r#"<g transform="translate({} {})">{swatch}</g>"#,
            px(x + 8.0),
            px(top)
        ));
        fig.text(x + 26.0, top + 9.0, "label", name);
    }
}

/// [`Bars`] drawn: the first bar on top, each labelled on its left and its value at its
/// end, coloured by series; "none" when there are no bars.
fn bar_chart(chart: &Bars) -> Figure {
    let bars = &chart.bars;
    let value = |b: &Bar| {
        if chart.counts {
            format!("{:.0}", b.value)
        } else {
            format!("{:.3}", b.value)
        }
    };
    let described: Vec<String> = bars
        .iter()
        .map(|b| format!("{} {}", b.label, value(b)))
        .collect();
    let desc = if bars.is_empty() {
        format!("{}: none.", chart.title)
    } else {
        format!(
            "{} ({}): {}.",
            chart.title,
            chart.value_label,
            described.join(", ")
        )
    };
    let label_width = bars
        .iter()
        .map(|b| b.label.chars().count())
        .max()
        .unwrap_or(4) as f64
        * 6.6
        + 16.0;
    let legend: Vec<(String, &str)> = chart
        .series
        .iter()
        .enumerate()
        .filter(|(s, _)| bars.iter().any(|b| b.series == *s))
        .map(|(s, name)| {
            (
                format!(
                    r#"<rect width="12" height="10" fill="{}"/>"#,
                    SERIES_COLOURS[s % SERIES_COLOURS.len()]
                ),
                *name,
            )
        })
        .collect();
    let (bar, plot_width) = (18.0, 380.0);
    // The legend sits above the bars, right-aligned with them.
    let top = 30.0 + legend_height(legend.len()) + 10.0;
    let area = (label_width, top, plot_width, bar * bars.len().max(1) as f64);
    let lo = bars.iter().map(|b| b.value).fold(0.0, f64::min);
    let hi = bars
        .iter()
        .map(|b| b.value)
        .fold(if chart.counts { 1.0 } else { 0.0 }, f64::max);
    // Room right of the longest bar for its value.
    let hi = hi + (hi - lo).max(1e-9) * 0.15;
    let axes = Axes::new(area, (lo, hi), (0.0, bars.len().max(1) as f64));
    let mut fig = Figure::new(
        area.0 + area.2 + 60.0,
        area.1 + area.3 + 48.0,
        &chart.title,
        &desc,
    );
    fig.text(16.0, 18.0, "title", &chart.title);
    if bars.is_empty() {
        fig.text(
            area.0 + area.2 / 2.0,
            area.1 + bar * 0.7,
            "label mid",
            "none",
        );
    }
    for (k, b) in bars.iter().enumerate() {
        let y = area.1 + bar * k as f64;
        let (from, to) = (axes.x.at(0.0), axes.x.at(b.value));
        let colour = SERIES_COLOURS[b.series % SERIES_COLOURS.len()];
        fig.text(area.0 - 6.0, y + bar * 0.68, "label end", &b.label);
        fig.push(&format!(
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{colour}"><title>{}: {}</title></rect>"#,
            px(from.min(to)),
            px(y + 2.5),
            px((to - from).abs().max(0.5)),
            px(bar - 5.0),
            escape(&b.label),
            value(b)
        ));
        fig.text(from.max(to) + 4.0, y + bar * 0.68, "small", &value(b));
    }
    axes.draw_x(&mut fig, chart.value_label);
    if !legend.is_empty() {
        draw_legend(&mut fig, area.0 + area.2 - LEGEND_WIDTH, 30.0, &legend);
    }
    fig
}

/// The user's QC findings per (check, severity), sorted.
fn qc_counts(release: &Release, user: &str) -> Result<Vec<Bar>, ResearchError> {
    let mut counts: BTreeMap<(String, Severity), u64> = BTreeMap::new();
    let columns = [USER_ID, CHECK, SEVERITY];
    let (path, batches) = release.checked_batches(Table::MarkerQc, &columns)?;
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let users = column::<StringArray>(&path, &batch, USER_ID)?;
        let check = column::<StringArray>(&path, &batch, CHECK)?;
        let severity = column::<StringArray>(&path, &batch, SEVERITY)?;
        for k in (0..batch.num_rows()).filter(|k| users.value(*k) == user) {
            let severity = Severity::parse(severity.value(k)).ok_or_else(|| {
                let rule = format!("severity `{}` is not a QC severity", severity.value(k));
                ResearchError::invalid(&path, cell_at(first_row, k, SEVERITY), rule)
            })?;
            *counts
                .entry((check.value(k).to_string(), severity))
                .or_default() += 1;
        }
    }
    Ok(counts
        .into_iter()
        .map(|((check, severity), n)| Bar {
            label: check.replace('_', " "),
            value: n as f64,
            series: SEVERITY_SERIES
                .iter()
                .take_while(|s| **s != severity)
                .count(),
        })
        .collect())
}

/// Every defined kappa over all items and per instrument, each scope's weightings
/// together.
fn kappa_rows(release: &Release) -> Result<Vec<Bar>, ResearchError> {
    let mut columns = vec![SCOPE, SCOPE_ID];
    columns.extend(WEIGHTINGS.iter().map(|(c, _, _)| *c));
    let mut rows = Vec::new();
    let (path, batches) = release.checked_batches(Table::Agreement, &columns)?;
    for batch in batches {
        let batch = batch?;
        let scope = column::<StringArray>(&path, &batch, SCOPE)?;
        let id = column::<StringArray>(&path, &batch, SCOPE_ID)?;
        let values = WEIGHTINGS
            .iter()
            .map(|(name, _, _)| nullable_column::<Float64Array>(&path, &batch, name))
            .collect::<Result<Vec<_>, _>>()?;
        for k in 0..batch.num_rows() {
            let label = match Scope::parse(scope.value(k), id.value(k)) {
                Some(s @ (Scope::Overall | Scope::Instrument(_))) => s.label().to_string(),
                _ => continue,
            };
            for (w, (_, _, suffix)) in WEIGHTINGS.iter().enumerate() {
                if values[w].is_valid(k) {
                    rows.push(Bar {
                        label: format!("{label}{suffix}"),
                        value: values[w].value(k),
                        series: w,
                    });
                }
            }
        }
    }
    Ok(rows)
}
