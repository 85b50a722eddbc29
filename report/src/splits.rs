//! Each split scheme as a users × folds grid (train, test, not used), and the result of
//! the leakage proof `verify` runs.

use super::page::figure;
use super::svg::{escape, px, Figure};
use release_reader::splits::Scheme;
use release_reader::verify::VerifyReport;
use release_views::folds::Fold;
use schema::UserId;
use std::collections::BTreeSet;

const TRAIN: &str = "#9ecae1";
const TEST: &str = "#d95f02";
const UNUSED: &str = "#f3f4f6";

/// The splits of a release that passed `verify`, whose report says what it checked.
/// `users` are (user, condition) in release order.
pub fn section(
    schemes: &[(Scheme, Vec<Fold>)],
    users: &[(&str, &str)],
    verify: &VerifyReport,
) -> String {
    let mut html = format!(
        "<p><span class=\"badge pass\">leakage proof passed</span> No test user, and for \
         participant-held-out schemes no test participant, appears on the training side of \
         its fold, against the users of takes.parquet: the proof <code>datagrace verify</code> \
         runs, which checked {} files ({} bytes) of this release with 0 problems.</p>",
        verify.files_checked, verify.bytes_checked
    );
    html.push_str(&format!(
        "<p class=\"note\">Rows are users in release order (grouped by condition for the two \
         condition schemes), columns folds (seed by seed). \
         <span style=\"color:{TEST}\">■</span> test, <span style=\"color:{TRAIN}\">■</span> \
         train, <span style=\"color:#c9ccd1\">■</span> not in the fold.</p><div class=\"grid\">"
    ));
    if schemes.is_empty() {
        html.push_str(&format!(
            "<p class=\"note\">The grids are drawn for releases of up to {} users; this \
             one has {}.</p>",
            super::read::MAX_GRID_USERS,
            users.len()
        ));
    }
    for (scheme, folds) in schemes {
        html.push_str(&grid(*scheme, folds, users));
    }
    html.push_str("</div>");
    html
}

fn grid(scheme: Scheme, folds: &[Fold], users: &[(&str, &str)]) -> String {
    if folds.is_empty() {
        return format!("<p class=\"note\">{}: no folds.</p>", scheme.name());
    }
    let users = row_order(scheme, users);
    let cell = 8.0;
    let (left, top) = (52.0, 40.0);
    let width = left + cell * folds.len() as f64 + 10.0;
    let height = top + cell * users.len() as f64 + 24.0;
    let tests: Vec<usize> = folds.iter().map(|f| f.test.len()).collect();
    let trains: Vec<usize> = folds.iter().map(|f| f.train.len()).collect();
    let seeds = folds.iter().filter_map(|f| f.seed).collect::<BTreeSet<_>>();
    let summary = format!(
        "{}: {} folds{}; each tests {} and trains on {}.",
        scheme.name(),
        folds.len(),
        if seeds.is_empty() {
            String::new()
        } else {
            format!(" over {} seeds", seeds.len())
        },
        users_count(&tests),
        users_count(&trains)
    );
    let mut fig = Figure::new(width.max(260.0), height, scheme.name(), &summary);
    fig.text(left, 14.0, "title", scheme.name());
    fig.text(left, 30.0, "small", &format!("{} folds →", folds.len()));
    let named = |us: &[UserId]| us.iter().map(|u| u.to_string()).collect::<BTreeSet<_>>();
    let sides: Vec<_> = folds
        .iter()
        .map(|f| (named(&f.test), named(&f.train)))
        .collect();
    for (i, user) in users.iter().enumerate() {
        let y = top + cell * i as f64;
        if i % 2 == 0 || users.len() <= 24 {
            fig.text(left - 4.0, y + cell - 1.0, "small end", user);
        }
        let mut row = String::new();
        for (j, (test, train)) in sides.iter().enumerate() {
            let colour = if test.contains(*user) {
                TEST
            } else if train.contains(*user) {
                TRAIN
            } else {
                UNUSED
            };
            row.push_str(&format!(
                r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{colour}"/>"#,
                px(left + cell * j as f64),
                px(y),
                px(cell - 1.0),
                px(cell - 1.0)
            ));
        }
        fig.push(&row);
    }
    figure(&fig.finish(), &escape(&summary))
}

/// The grid's rows: release order, grouped by condition where the folds are, so that
/// each condition's folds read as one block.
fn row_order<'a>(scheme: Scheme, users: &[(&'a str, &'a str)]) -> Vec<&'a str> {
    let mut rows: Vec<(usize, &(&str, &str))> = users.iter().enumerate().collect();
    if matches!(scheme, Scheme::HeldOutCondition | Scheme::WithinCondition) {
        rows.sort_by_key(|&(k, &(_, condition))| (condition, k));
    }
    rows.into_iter().map(|(_, &(user, _))| user).collect()
}

/// `1 user`, `42 users`, `3–4 users`: how many users the folds hold, as a range.
fn users_count(per_fold: &[usize]) -> String {
    let lo = per_fold.iter().copied().min().unwrap_or(0);
    let hi = per_fold.iter().copied().max().unwrap_or(0);
    if lo == hi {
        schema::counted(lo, "user")
    } else {
        format!("{lo}–{hi} users")
    }
}
