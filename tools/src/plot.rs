//! `datagrace plot`: pictures of a release, as PNG and SVG. Per user, 2-D slices of the
//! fROM — the user's SVM decision on a fine grid over Θ_bound with the other two DOFs at
//! the median of the user's usable frames, inside shaded, the boundary f = 0 where the
//! shade changes, and the frames on top — and the QC findings of the user's take; for the
//! release, the inter-rater agreement.

use crate::export_mcap::{read_takes, UserTake};
use crate::scan::{checked_batches, column, nullable_column};
use crate::ToolsError;
use arrow_array::{Array, Float64Array, StringArray};
use datasets::release::read::Release;
use ingest::output::StagedFile;
use plotters::coord::Shift;
use plotters::prelude::*;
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

fn failed(path: &Path, e: impl std::fmt::Display) -> ToolsError {
    ToolsError::Plot {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// The pairs of DOFs a user's fROM is sliced on (indices into the release's DOFs).
const SLICES: [(usize, usize); 2] = [(1, 3), (0, 1)];

/// Writes every plot of `user` (and the kappa figure) into `out`; returns the files.
pub fn plot_user(release_dir: &Path, user: &str, out: &Path) -> Result<Vec<PathBuf>, ToolsError> {
    register_font();
    let release = Release::open(release_dir)?;
    let take = read_takes(&release, &[user])?.remove(0);
    let dofs = take.dofs.clone();
    let bounds = theta_bound(&release, &dofs)?;
    std::fs::create_dir_all(out).map_err(|e| ToolsError::io(out, e))?;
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
    let figure = Figure::Bars {
        title: format!("marker QC findings, {user}"),
        y_label: "findings",
        bars: qc_counts(&release, user)?,
    };
    written.extend(both_formats(out, &format!("{user}_qc"), &figure)?);
    let figure = Figure::Bars {
        title: "inter-rater agreement (Cohen's kappa)".into(),
        y_label: "κ",
        bars: kappa_rows(&release)?,
    };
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
    Bars {
        title: String,
        y_label: &'static str,
        bars: Vec<(String, f64)>,
    },
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<(), String> {
    match figure {
        Figure::Slice { take, bounds, a, b } => draw_slice(root, take, bounds, *a, *b),
        Figure::Bars {
            title,
            y_label,
            bars,
        } => draw_bars(root, title, y_label, bars),
    }
}

fn short(dof: &str) -> &str {
    dof.strip_suffix("_deg").unwrap_or(dof)
}

/// Draws one figure with both backends: `name.svg` and `name.png`.
fn both_formats(dir: &Path, name: &str, figure: &Figure) -> Result<Vec<PathBuf>, ToolsError> {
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
fn theta_bound(release: &Release, dofs: &[String]) -> Result<Vec<(f64, f64)>, ToolsError> {
    let path = release.dir.join(Table::Grid.file_name());
    let columns: Vec<&str> = dofs.iter().map(String::as_str).collect();
    let mut bounds = vec![(f64::INFINITY, f64::NEG_INFINITY); dofs.len()];
    for batch in checked_batches(release, Table::Grid, &columns)? {
        let batch = batch?;
        for (d, name) in dofs.iter().enumerate() {
            for v in column::<Float64Array>(&path, &batch, name)?.values() {
                bounds[d] = (bounds[d].0.min(*v), bounds[d].1.max(*v));
            }
        }
    }
    if bounds.iter().any(|(lo, hi)| lo > hi) {
        return Err(ToolsError::refused(&path, "the grid table is empty"));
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
    title: &str,
    y_label: &str,
    bars: &[(String, f64)],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let top = bars.iter().map(|(_, v)| *v).fold(1.0, f64::max) * 1.1;
    let n = bars.len().max(1);
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 22))
        .margin(15)
        .x_label_area_size(80)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n as f64, 0.0..top)
        .map_err(|e| e.to_string())?;
    let names: Vec<String> = bars.iter().map(|(n, _)| n.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let k = x.floor() as usize;
            names.get(k).cloned().unwrap_or_default()
        })
        .y_desc(y_label)
        .label_style((FONT, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(bars.iter().enumerate().map(|(k, (_, v))| {
            Rectangle::new(
                [(k as f64 + 0.15, 0.0), (k as f64 + 0.85, *v)],
                RGBColor(70, 110, 180).filled(),
            )
        }))
        .map_err(|e| e.to_string())?;
    if bars.is_empty() {
        root.draw_text(
            "none",
            &(FONT, 20).into_text_style(root),
            (SIZE.0 as i32 / 2, SIZE.1 as i32 / 2),
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The user's QC findings per (check, severity), sorted.
fn qc_counts(release: &Release, user: &str) -> Result<Vec<(String, f64)>, ToolsError> {
    let path = release.dir.join(Table::MarkerQc.file_name());
    let mut counts: BTreeMap<(String, String), u64> = BTreeMap::new();
    let columns = ["user_id", "check", "severity"];
    for batch in checked_batches(release, Table::MarkerQc, &columns)? {
        let batch = batch?;
        let users = column::<StringArray>(&path, &batch, "user_id")?;
        let check = column::<StringArray>(&path, &batch, "check")?;
        let severity = column::<StringArray>(&path, &batch, "severity")?;
        for k in (0..batch.num_rows()).filter(|k| users.value(*k) == user) {
            let key = (check.value(k).to_string(), severity.value(k).to_string());
            *counts.entry(key).or_default() += 1;
        }
    }
    Ok(counts
        .into_iter()
        .map(|((check, severity), n)| (format!("{check} ({severity})"), n as f64))
        .collect())
}

/// Every defined kappa over all items and per instrument, unweighted then weighted.
fn kappa_rows(release: &Release) -> Result<Vec<(String, f64)>, ToolsError> {
    let path = release.dir.join(Table::Agreement.file_name());
    let weightings = [
        ("kappa", ""),
        ("kappa_linear", " linear"),
        ("kappa_quadratic", " quadratic"),
    ];
    let mut columns = vec!["scope", "id"];
    columns.extend(weightings.iter().map(|(c, _)| *c));
    let mut rows = vec![vec![]; weightings.len()];
    for batch in checked_batches(release, Table::Agreement, &columns)? {
        let batch = batch?;
        let scope = column::<StringArray>(&path, &batch, "scope")?;
        let id = column::<StringArray>(&path, &batch, "id")?;
        for (w, (name, weighting)) in weightings.iter().enumerate() {
            let values = nullable_column::<Float64Array>(&path, &batch, name)?;
            for k in 0..batch.num_rows() {
                let label = match scope.value(k) {
                    "overall" => "all",
                    "instrument" => id.value(k),
                    _ => continue,
                };
                if values.is_valid(k) {
                    rows[w].push((format!("{label}{weighting}"), values.value(k)));
                }
            }
        }
    }
    Ok(rows.concat())
}
