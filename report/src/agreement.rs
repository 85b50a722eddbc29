//! The raters' agreement: κ per instrument (table), per item (bars) and per participant,
//! and the live × video confusion matrix of each instrument. Both reports draw it, from
//! agreement.parquet and scores.parquet or from the raw study's sheets.

use super::page::{figure, table};
use super::svg::{escape, number, px, Axes, Figure};
use schema::agreement::Scope;
use std::collections::BTreeMap;

/// One scope's agreement, as agreement.parquet holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct KappaRow {
    pub scope: Scope,
    pub n: u64,
    pub kappa: Option<f64>,
    pub kappa_linear: Option<f64>,
    pub kappa_quadratic: Option<f64>,
    pub band: Option<String>,
}

/// Live (rows) × video (columns) counts of one instrument's item scores.
#[derive(Debug, Clone, PartialEq)]
pub struct Confusion {
    pub instrument: String,
    /// Every score either rater gave, ascending.
    pub labels: Vec<u8>,
    pub counts: Vec<Vec<u64>>,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Agreement {
    pub rows: Vec<KappaRow>,
    pub confusion: Vec<Confusion>,
}

impl Confusion {
    /// The matrices of `(instrument, live, video)` pairs, instruments in name order.
    pub fn tally(pairs: impl IntoIterator<Item = (String, u8, u8)>) -> Vec<Confusion> {
        let mut by: BTreeMap<String, Vec<(u8, u8)>> = BTreeMap::new();
        for (instrument, live, video) in pairs {
            by.entry(instrument).or_default().push((live, video));
        }
        by.into_iter()
            .map(|(instrument, pairs)| {
                let mut labels: Vec<u8> = pairs.iter().flat_map(|&(a, b)| [a, b]).collect();
                labels.sort_unstable();
                labels.dedup();
                let at = |s: u8| labels.binary_search(&s).unwrap_or(0);
                let mut counts = vec![vec![0; labels.len()]; labels.len()];
                for (a, b) in pairs {
                    counts[at(a)][at(b)] += 1;
                }
                Confusion {
                    instrument,
                    labels,
                    counts,
                }
            })
            .collect()
    }

    fn agreeing(&self) -> u64 {
        (0..self.labels.len()).map(|k| self.counts[k][k]).sum()
    }

    fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }
}

fn kappa_text(k: Option<f64>) -> String {
    k.map_or("n/a".into(), |v| format!("{v:.3}"))
}

pub fn section(a: &Agreement) -> String {
    let headline: Vec<Vec<String>> = a
        .rows
        .iter()
        .filter(|r| matches!(r.scope, Scope::Overall | Scope::Instrument(_)))
        .map(|r| {
            vec![
                escape(r.scope.label()),
                r.n.to_string(),
                kappa_text(r.kappa),
                kappa_text(r.kappa_linear),
                kappa_text(r.kappa_quadratic),
                escape(r.band.as_deref().unwrap_or("n/a")),
            ]
        })
        .collect();
    let mut html = String::from(
        "<p class=\"note\">Cohen's κ between the live and the video rater over the same \
         items; linear and quadratic κ weight near misses. Bands after Landis &amp; Koch. \
         An item both raters score at full marks almost always has κ near 0 (one \
         disagreement outweighs chance) or none at all (n/a: chance agreement is 1).</p>",
    );
    html.push_str(&table(
        &[
            "scope",
            "items scored",
            "κ",
            "κ linear",
            "κ quadratic",
            "band",
        ],
        &headline,
        &[1, 2, 3, 4],
    ));
    html.push_str("<div class=\"grid\">");
    html.push_str(&kappa_bars(a, "item", |s| matches!(s, Scope::Item(_))));
    html.push_str(&kappa_bars(a, "participant", |s| {
        matches!(s, Scope::Participant(_))
    }));
    for c in &a.confusion {
        html.push_str(&confusion_figure(c));
    }
    html.push_str("</div>");
    html
}

/// Horizontal bars of κ for the rows `keep` selects, in table order.
fn kappa_bars(a: &Agreement, what: &str, keep: impl Fn(&Scope) -> bool) -> String {
    let rows: Vec<&KappaRow> = a.rows.iter().filter(|r| keep(&r.scope)).collect();
    if rows.is_empty() {
        return String::new();
    }
    let bar = 11.0;
    let lo = rows
        .iter()
        .filter_map(|r| r.kappa)
        .fold(0.0_f64, f64::min)
        .floor();
    let area = (230.0, 26.0, 220.0, bar * rows.len() as f64);
    let axes = Axes::new(area, (lo, 1.0), (0.0, rows.len() as f64));
    let values: Vec<String> = rows
        .iter()
        .map(|r| format!("{} {}", r.scope.label(), kappa_text(r.kappa)))
        .collect();
    let title = format!("κ per {what}");
    let mut fig = Figure::new(
        500.0,
        area.1 + area.3 + 40.0,
        &title,
        &format!("Cohen's κ per {what}: {}.", values.join(", ")),
    );
    fig.text(area.0, 14.0, "title", &title);
    for (k, r) in rows.iter().enumerate() {
        let y = area.1 + bar * k as f64;
        fig.text(area.0 - 6.0, y + bar * 0.8, "small end", r.scope.label());
        fig.text(
            area.0 + area.2 + 6.0,
            y + bar * 0.8,
            "small",
            &kappa_text(r.kappa),
        );
        if let Some(v) = r.kappa {
            let (x0, x1) = (axes.x.at(0.0), axes.x.at(v));
            fig.push(&format!(
                r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#0b5cad"><title>{}: κ {v:.3}, n {}</title></rect>"##,
                px(x0.min(x1)),
                px(y + 1.5),
                px((x1 - x0).abs().max(0.5)),
                px(bar - 3.0),
                escape(r.scope.label()),
                r.n
            ));
        }
    }
    axes.draw_x(&mut fig, "Cohen's κ");
    fig.finish()
}

fn confusion_figure(c: &Confusion) -> String {
    let n = c.labels.len();
    let cell = 34.0;
    let (left, top) = (70.0, 52.0);
    let size = cell * n as f64;
    let max = c.counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64;
    let agreeing = c.agreeing();
    let total = c.total();
    let cells: Vec<String> = c
        .labels
        .iter()
        .enumerate()
        .flat_map(|(i, a)| {
            c.labels
                .iter()
                .enumerate()
                .map(move |(j, b)| format!("live {a} video {b}: {}", c.counts[i][j]))
        })
        .collect();
    let title = format!("{}: live × video scores", c.instrument);
    let desc = format!(
        "Confusion matrix of {}: {agreeing} of {total} item scores agree; {}.",
        c.instrument,
        cells.join("; ")
    );
    let mut fig = Figure::new(left + size + 20.0, top + size + 20.0, &title, &desc);
    fig.text(left, 14.0, "title", &title);
    fig.text(left + size / 2.0, 34.0, "label mid", "video rater's score");
    fig.push(&format!(
        r#"<text class="label mid" transform="translate({} {}) rotate(-90)">live rater's score</text>"#,
        px(left - 36.0),
        px(top + size / 2.0)
    ));
    for (i, a) in c.labels.iter().enumerate() {
        let y = top + cell * i as f64;
        fig.text(left - 6.0, y + cell * 0.6, "tick end", &a.to_string());
        fig.text(
            left + cell * (i as f64 + 0.5),
            top - 5.0,
            "tick mid",
            &a.to_string(),
        );
        for j in 0..n {
            let count = c.counts[i][j];
            let shade = if count == 0 {
                0.0
            } else {
                0.15 + 0.85 * (count as f64).ln_1p() / max.ln_1p()
            };
            let x = left + cell * j as f64;
            fig.rect(
                x,
                y,
                cell,
                cell,
                &format!(
                    r##"fill="#0b5cad" fill-opacity="{}" stroke="#fff""##,
                    number(shade)
                ),
            );
            let class = if shade > 0.55 {
                "small mid light"
            } else {
                "small mid"
            };
            fig.text(x + cell / 2.0, y + cell * 0.6, class, &count.to_string());
        }
    }
    let caption = format!(
        "{}: {agreeing} of {total} item scores agree ({:.1} %).",
        escape(&c.instrument),
        100.0 * agreeing as f64 / total.max(1) as f64
    );
    figure(&fig.finish(), &caption)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confusion_counts_each_pair_once_over_the_scores_given() {
        let pairs = [
            ("arat", 3, 3),
            ("arat", 3, 2),
            ("fma", 2, 2),
            ("arat", 0, 3),
        ];
        let m = Confusion::tally(pairs.map(|(i, a, b)| (i.to_string(), a, b)));
        assert_eq!(m.len(), 2);
        assert_eq!(
            (m[0].instrument.as_str(), &m[0].labels[..]),
            ("arat", &[0, 2, 3][..])
        );
        assert_eq!(m[0].counts, [[0, 0, 1], [0, 0, 0], [0, 1, 1]]);
        assert_eq!((m[0].agreeing(), m[0].total()), (1, 3));
        assert_eq!(m[1].counts, [[1]]);
    }
}
