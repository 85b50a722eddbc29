//! `datagrace plot`: pictures of a release, as PNG and SVG. Per user, 2-D slices of the
//! fROM — the user's SVM decision on a fine grid over Θ_bound with the other two DOFs at
//! the median of the user's usable frames, inside shaded, the boundary f = 0 where the
//! shade changes, and the frames on top — and the QC findings of the user's take; for the
//! release, the inter-rater agreement.

use arrow_array::{Array, Float64Array, StringArray};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use release_reader::read::Release;
use release_reader::scan::{column, nullable_column};
use release_views::takes::{read_takes, UserTake};
use release_views::ResearchError;
use schema::agreement::{Scope, Severity};
use schema::output::StagedFile;
use schema::tables::USER_ID;
use schema::Table;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

const SIZE: (u32, u32) = (900, 700);
/// Cells per axis of a slice.
const CELLS: usize = 120;
const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded, so registering it cannot fail at run time in practice;
        // if it did, text would be missing and the plots otherwise complete.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
}

fn failed(path: &Path, e: impl std::fmt::Display) -> ResearchError {
    ResearchError::Plot {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// The pairs of DOFs a user's fROM is sliced on (indices into the release's DOFs).
const SLICES: [(usize, usize); 2] = [(1, 3), (0, 1)];

/// Writes every plot of `user` (and the kappa figure) into `out`; returns the files.
pub fn plot_user(
    release_dir: &Path,
    user: &str,
    out: &Path,
) -> Result<Vec<PathBuf>, ResearchError> {
    register_font();
    let release = Release::open(release_dir)?;
    let take = read_takes(&release, &[user])?.remove(0);
    let dofs = take.dofs.clone();
    let bounds = theta_bound(&release, &dofs)?;
    std::fs::create_dir_all(out).map_err(|e| ResearchError::io(out, e))?;
    let mut written = Vec::new();
    for (a, b) in SLICES {
        let name = format!("{user}_from_{}_{}", short(&dofs[a]), short(&dofs[b]));
        let figure = Figure::Slice {
            take: &take,
            bounds: &bounds,
            a,
            b,
        };
        written.extend(both_formats(out, &name, &figure)?);
    }
    let figure = Figure::Bars(Bars {
        title: format!("marker QC findings, {user}"),
        value_label: "findings (count)",
        bars: qc_counts(&release, user)?,
        series: &SEVERITIES,
        counts: true,
    });
    written.extend(both_formats(out, &format!("{user}_qc"), &figure)?);
    let figure = Figure::Bars(Bars {
        title: "inter-rater agreement, live vs video rater".into(),
        value_label: "Cohen's kappa",
        bars: kappa_rows(&release)?,
        series: &WEIGHTING_NAMES,
        counts: false,
    });
    written.extend(both_formats(out, "kappa", &figure)?);
    Ok(written)
}

enum Figure<'a> {
    Slice {
        take: &'a UserTake,
        bounds: &'a [(f64, f64)],
        a: usize,
        b: usize,
    },
    Bars(Bars),
}

/// A horizontal bar chart: one labelled bar per row, its value written at its end, and
/// the colour naming its series (a legend says which).
struct Bars {
    title: String,
    value_label: &'static str,
    bars: Vec<Bar>,
    series: &'static [&'static str],
    /// Whole numbers: the axis ticks and the values are written without decimals.
    counts: bool,
}

struct Bar {
    label: String,
    value: f64,
    /// Index into [`Bars::series`].
    series: usize,
}

/// Series colours, in order (colour-blind safe: Okabe–Ito blue, orange, bluish green).
const SERIES_COLOURS: [RGBColor; 3] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
];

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

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<(), String> {
    match figure {
        Figure::Slice { take, bounds, a, b } => draw_slice(root, take, bounds, *a, *b),
        Figure::Bars(bars) => draw_bars(root, bars),
    }
}

fn short(dof: &str) -> &str {
    dof.strip_suffix("_deg").unwrap_or(dof)
}

/// Draws one figure with both backends: `name.svg` and `name.png`.
fn both_formats(dir: &Path, name: &str, figure: &Figure) -> Result<Vec<PathBuf>, ResearchError> {
    let svg = dir.join(format!("{name}.svg"));
    let png = dir.join(format!("{name}.png"));
    {
        let staged = StagedFile::beside(&svg)?;
        let root = SVGBackend::new(staged.path(), SIZE).into_drawing_area();
        draw(&root, figure).map_err(|e| failed(&svg, e))?;
        root.present().map_err(|e| failed(&svg, e))?;
        drop(root);
        staged.publish()?;
    }
    {
        let staged = StagedFile::beside(&png)?;
        let root = BitMapBackend::new(staged.path(), SIZE).into_drawing_area();
        draw(&root, figure).map_err(|e| failed(&png, e))?;
        root.present().map_err(|e| failed(&png, e))?;
        drop(root);
        staged.publish()?;
    }
    Ok(vec![svg, png])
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

fn draw_slice<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    take: &UserTake,
    bounds: &[(f64, f64)],
    a: usize,
    b: usize,
) -> Result<(), String> {
    let usable: Vec<[f64; 4]> = take
        .angles
        .iter()
        .zip(&take.usable)
        .filter_map(|(v, u)| v.filter(|_| *u))
        .collect();
    let fixed: [f64; 4] = std::array::from_fn(|d| median(usable.iter().map(|v| v[d]).collect()));
    let ((x0, x1), (y0, y1)) = (bounds[a], bounds[b]);
    let (dx, dy) = ((x1 - x0) / CELLS as f64, (y1 - y0) / CELLS as f64);
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let others: Vec<String> = (0..4)
        .filter(|d| *d != a && *d != b)
        .map(|d| format!("{} {:.0}°", short(&take.dofs[d]), fixed[d]))
        .collect();
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("fROM of {} ({})", take.user_id, others.join(", ")),
            (FONT, 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(format!("{} (deg)", short(&take.dofs[a])))
        .y_desc(format!("{} (deg)", short(&take.dofs[b])))
        .label_style((FONT, 15))
        .draw()
        .map_err(|e| e.to_string())?;
    let inside = RGBColor(190, 230, 200).filled();
    let cells = (0..CELLS * CELLS).filter_map(|k| {
        let (i, j) = (k % CELLS, k / CELLS);
        let (x, y) = (x0 + (i as f64 + 0.5) * dx, y0 + (j as f64 + 0.5) * dy);
        let mut p = fixed;
        (p[a], p[b]) = (x, y);
        (take.model.decision(&p) > 0.0).then(|| {
            Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                inside,
            )
        })
    });
    chart
        .draw_series(cells)
        .map_err(|e| e.to_string())?
        .label("inside the fROM (SVM decision > 0)")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], inside));
    chart
        .draw_series(
            usable
                .iter()
                .map(|v| Circle::new((v[a], v[b]), 1, RGBColor(40, 60, 150).filled())),
        )
        .map_err(|e| e.to_string())?
        .label("usable frames")
        .legend(|(x, y)| Circle::new((x + 6, y), 3, RGBColor(40, 60, 150).filled()));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

fn draw_bars<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Bars,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let bars = &figure.bars;
    let n = bars.len().max(1);
    let lo = bars.iter().map(|b| b.value).fold(0.0, f64::min);
    let hi = bars
        .iter()
        .map(|b| b.value)
        .fold(if figure.counts { 1.0 } else { 0.0 }, f64::max);
    // Room right of the longest bar for its value and the legend.
    let hi = hi + (hi - lo).max(1e-9) * 0.45;
    let label_width = bars
        .iter()
        .map(|b| b.label.chars().count())
        .max()
        .unwrap_or(4) as u32
        * 9
        + 20;
    let mut chart = ChartBuilder::on(root)
        .caption(&figure.title, (FONT, 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(label_width)
        // A segmented 0..n has the n + 1 slots 0..=n: one per bar, and the top one empty
        // for the legend.
        .build_cartesian_2d(lo..hi, (0..n).into_segmented())
        .map_err(|e| e.to_string())?;
    // The first bar on top.
    let row = |k: usize| n - 1 - k;
    let counts = figure.counts;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(n + 1)
        .y_label_formatter(&|v| match v {
            SegmentValue::CenterOf(r) => n
                .checked_sub(1 + *r)
                .and_then(|k| bars.get(k))
                .map(|b| b.label.clone())
                .unwrap_or_default(),
            _ => String::new(),
        })
        .x_labels(if counts {
            (hi as usize + 1).min(12)
        } else {
            12
        })
        .x_label_formatter(&|x| {
            if counts {
                format!("{x:.0}")
            } else {
                format!("{x:.1}")
            }
        })
        .x_desc(figure.value_label)
        .axis_desc_style((FONT, 16))
        .label_style((FONT, 15))
        .draw()
        .map_err(|e| e.to_string())?;
    let value_style =
        TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (s, name) in figure.series.iter().enumerate() {
        let colour = SERIES_COLOURS[s % SERIES_COLOURS.len()];
        let mine = || bars.iter().enumerate().filter(move |(_, b)| b.series == s);
        if mine().next().is_none() {
            continue;
        }
        chart
            .draw_series(mine().map(|(k, b)| {
                let mut r = Rectangle::new(
                    [
                        (0.0, SegmentValue::Exact(row(k))),
                        (b.value, SegmentValue::Exact(row(k) + 1)),
                    ],
                    colour.filled(),
                );
                r.set_margin(5, 5, 0, 0);
                r
            }))
            .map_err(|e| e.to_string())?
            .label(*name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled()));
        chart
            .draw_series(mine().map(|(k, b)| {
                let text = if counts {
                    format!(" {:.0}", b.value)
                } else {
                    format!(" {:.3}", b.value)
                };
                Text::new(
                    text,
                    (b.value.max(0.0), SegmentValue::CenterOf(row(k))),
                    value_style.clone(),
                )
            }))
            .map_err(|e| e.to_string())?;
    }
    if bars.is_empty() {
        root.draw_text(
            "none",
            &(FONT, 20).into_text_style(root),
            (SIZE.0 as i32 / 2, SIZE.1 as i32 / 2),
        )
        .map_err(|e| e.to_string())?;
    } else {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The user's QC findings per (check, severity), sorted.
fn qc_counts(release: &Release, user: &str) -> Result<Vec<Bar>, ResearchError> {
    let mut counts: BTreeMap<(String, Severity), u64> = BTreeMap::new();
    let columns = [USER_ID, "check", "severity"];
    let (path, batches) = release.checked_batches(Table::MarkerQc, &columns)?;
    for batch in batches {
        let batch = batch?;
        let users = column::<StringArray>(&path, &batch, USER_ID)?;
        let check = column::<StringArray>(&path, &batch, "check")?;
        let severity = column::<StringArray>(&path, &batch, "severity")?;
        for k in (0..batch.num_rows()).filter(|k| users.value(*k) == user) {
            let severity = Severity::parse(severity.value(k)).ok_or_else(|| {
                let found = severity.value(k);
                ResearchError::refused(
                    &path,
                    format!("row {k}: severity `{found}` is not a QC severity"),
                )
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
    let mut columns = vec!["scope", "id"];
    columns.extend(WEIGHTINGS.iter().map(|(c, _, _)| *c));
    let mut rows = Vec::new();
    let (path, batches) = release.checked_batches(Table::Agreement, &columns)?;
    for batch in batches {
        let batch = batch?;
        let scope = column::<StringArray>(&path, &batch, "scope")?;
        let id = column::<StringArray>(&path, &batch, "id")?;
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
