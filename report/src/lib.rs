//! `datagrace report` and `validate --report`: one self-contained HTML page (inline SVG
//! and CSS, no script, nothing fetched) that shows the state of a release — overview,
//! every user's fROM, angles and QC, the cohort's volumes, scores and agreement, the
//! splits with their leakage proof — or of a raw study before release (its QC and
//! agreement). The same input gives the same bytes (docs/report.md).

mod agreement;
mod cohort;
mod page;
pub mod plot;
mod png;
mod qc;
mod raw;
mod read;
mod splits;
mod svg;
mod user;

pub use agreement::{Agreement, KappaRow};
pub use qc::{QcMark, QcTake};
pub use raw::raw_report;

use release_views::ResearchError;
use schema::output::StagedFile;
use std::path::Path;

/// The report of the release in `dir`, verified first, as one HTML document.
pub fn release_report(dir: &Path) -> Result<String, ResearchError> {
    let view = read::ReleaseView::read(dir)?;
    let mut page = page::Page::new(&format!(
        "{} {} — release report",
        view.info.dataset_id, view.info.version
    ));
    page.section("overview", "Overview", &cohort::overview(&view));
    page.section("users", "Per user", &user::users(&view));
    page.section("cohort", "Cohort", &cohort::cohort(&view));
    page.section(
        "agreement",
        "Agreement",
        &agreement::section(&view.agreement),
    );
    let users: Vec<(&str, &str)> = view
        .users
        .iter()
        .map(|u| (u.user_id.as_str(), u.condition_id.as_str()))
        .collect();
    let splits = splits::section(&view.splits, &users, &view.verify);
    page.section("splits", "Splits", &splits);
    Ok(page.finish())
}

/// Writes `html` to `out` whole or not at all: staged beside it, then renamed over it.
pub fn write_report(html: &str, out: &Path) -> Result<(), ResearchError> {
    let staged = StagedFile::beside(out)?;
    std::fs::write(staged.path(), html).map_err(|e| ResearchError::io(out, e))?;
    staged.publish()?;
    Ok(())
}
