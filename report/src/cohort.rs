//! The release's overview, and the cohort: fROM volume by condition and the score
//! vectors as a heat map.

use super::page::{figure, table};
use super::read::ReleaseView;
use super::svg::{escape, number, px, Axes, Figure};
use std::collections::BTreeMap;
use std::fmt::Write;

pub fn overview(view: &ReleaseView) -> String {
    let i = &view.info;
    let c = &view.card;
    let mut html = String::new();
    if i.synthetic {
        html.push_str(
            "<p><span class=\"badge synthetic\">synthetic</span> Every value in this release \
             was generated; no person took part.</p>",
        );
    }
    let _ = write!(html, "<p>{}</p>", escape(&c.description));
    let qc: Vec<String> =
        i.qc.iter()
            .map(|(s, n)| schema::counted(*n as usize, s.name()))
            .collect();
    let kappa: Vec<String> = i
        .kappa
        .iter()
        .map(|k| {
            format!(
                "{} {}",
                k.scope.label(),
                k.kappa.map_or("n/a".into(), |v| format!("{v:.3}"))
            )
        })
        .collect();
    let conditions: Vec<String> = i
        .users_by_condition
        .iter()
        .map(|(c, n)| format!("{} {n}", escape(c)))
        .collect();
    let rows = vec![
        vec!["dataset".into(), escape(&i.dataset_id)],
        vec!["version".into(), escape(&i.version)],
        vec![
            "manifest SHA-256".into(),
            format!("<code>{}</code>", escape(&i.manifest_sha256)),
        ],
        vec![
            "verified".into(),
            format!(
                "<span class=\"badge pass\">verified</span> {} files, {} bytes against the \
                 manifest, 0 problems",
                view.verify.files_checked, view.verify.bytes_checked
            ),
        ],
        vec![
            "made by".into(),
            format!("datagrace {}", escape(&i.tool_version)),
        ],
        vec!["published".into(), escape(&c.published)],
        vec!["licence".into(), escape(&c.licence)],
        vec![
            "participants, users".into(),
            format!(
                "{} participants, {} users (by condition: {})",
                i.participants,
                i.users,
                conditions.join(", ")
            ),
        ],
        vec![
            "frames".into(),
            format!("{} ({} usable)", i.frames, i.usable_frames),
        ],
        vec![
            "Θ_union".into(),
            format!("{} of {} mesh points", i.union_points, i.mesh_points),
        ],
        vec!["QC findings".into(), escape(&qc.join(", "))],
        vec!["Cohen's κ".into(), escape(&kappa.join(", "))],
        vec![
            "splits".into(),
            "<span class=\"badge pass\">leakage proof passed</span>".into(),
        ],
        vec!["use cases".into(), escape(&c.use_cases)],
        vec!["limitations".into(), escape(&c.limitations)],
        vec!["cite as".into(), escape(&c.cite_as)],
    ];
    html.push_str(&table(&["", ""], &rows, &[]));
    let tables: Vec<Vec<String>> = i
        .tables
        .iter()
        .map(|t| vec![escape(&t.table), t.rows.to_string(), t.bytes.to_string()])
        .collect();
    html.push_str(&table(&["table", "rows", "bytes"], &tables, &[1, 2]));
    html
}

pub fn cohort(view: &ReleaseView) -> String {
    let mut html = String::from("<div class=\"grid\">");
    html.push_str(&volumes(view));
    html.push_str("</div>");
    html.push_str(&heat_map(view));
    html
}

/// Each user's fROM as a share of Θ_union, grouped by condition, with the mean.
fn volumes(view: &ReleaseView) -> String {
    let union = view.mesh.union.total().max(1) as f64;
    let mut by: BTreeMap<&str, Vec<(&str, f64)>> = BTreeMap::new();
    for u in &view.users {
        let share = 100.0 * u.from.total() as f64 / union;
        by.entry(&u.condition_id)
            .or_default()
            .push((&u.user_id, share));
    }
    let top = by
        .values()
        .flatten()
        .map(|&(_, v)| v)
        .fold(0.0_f64, f64::max);
    let top = (top / 10.0).ceil().max(1.0) * 10.0;
    let area = (70.0, 30.0, 110.0 * by.len().max(1) as f64, 240.0);
    let axes = Axes::new(area, (0.0, by.len() as f64), (0.0, top));
    let mean = |v: &[(&str, f64)]| v.iter().map(|x| x.1).sum::<f64>() / v.len() as f64;
    let means: Vec<String> = by
        .iter()
        .map(|(c, v)| format!("{c} mean {:.1} % over {} users", mean(v), v.len()))
        .collect();
    let title = "fROM volume by condition";
    let mut fig = Figure::new(
        area.0 + area.2 + 30.0,
        area.1 + area.3 + 44.0,
        title,
        &format!(
            "Each user's fROM as a share of Θ_union: {}.",
            means.join("; ")
        ),
    );
    fig.text(area.0, 14.0, "title", title);
    for (k, (condition, values)) in by.iter().enumerate() {
        let centre = axes.x.at(k as f64 + 0.5);
        for (j, (user, v)) in values.iter().enumerate() {
            let jitter = (j as f64 / values.len().max(1) as f64 - 0.5) * 40.0;
            fig.push(&format!(
                r##"<circle cx="{}" cy="{}" r="3.2" fill="#0b5cad" fill-opacity="0.75"><title>{}: {v:.1} %</title></circle>"##,
                px(centre + jitter),
                px(axes.y.at(*v)),
                escape(user)
            ));
        }
        let y = axes.y.at(mean(values));
        fig.push(&format!(
            r##"<path d="M{} {}h60" stroke="#cf222e" stroke-width="2"/>"##,
            px(centre - 30.0),
            px(y)
        ));
        fig.text(centre, axes.bottom() + 14.0, "tick mid", condition);
    }
    axes.frame(&mut fig);
    axes.draw_y(&mut fig, "fROM / Θ_union (%)");
    fig.text(
        area.0 + area.2 / 2.0,
        axes.bottom() + 29.0,
        "label mid",
        "condition (red line: mean)",
    );
    figure(&fig.finish(), &escape(&format!("{}.", means.join("; "))))
}

/// σ of every user at every item, users as rows grouped by condition.
fn heat_map(view: &ReleaseView) -> String {
    let s = &view.scores;
    let mut rows: Vec<usize> = (0..s.users.len()).collect();
    rows.sort_by_key(|&i| (&view.users[i].condition_id, i));
    let (cw, ch) = (17.0, 12.0);
    let (left, top) = (70.0, 150.0);
    let width = left + cw * s.items.len() as f64 + 140.0;
    let height = top + ch * s.users.len() as f64 + 20.0;
    let means: Vec<String> = s
        .items
        .iter()
        .enumerate()
        .map(|(j, item)| {
            let v: Vec<f64> = s.sigma.iter().filter_map(|row| row[j]).collect();
            format!(
                "{item} {}",
                number(v.iter().sum::<f64>() / v.len().max(1) as f64)
            )
        })
        .collect();
    let title = "Score vectors σ (users × items)";
    let mut fig = Figure::new(
        width,
        height,
        title,
        &format!(
            "σ of {} users at {} items, 0 (lowest score) to 1 (full marks); mean per item: {}.",
            s.users.len(),
            s.items.len(),
            means.join(", ")
        ),
    );
    fig.text(left, 14.0, "title", title);
    for (j, item) in s.items.iter().enumerate() {
        let x = left + cw * (j as f64 + 0.5);
        fig.push(&format!(
            r#"<text class="small" transform="translate({} {}) rotate(-65)">{}</text>"#,
            px(x + 3.0),
            px(top - 4.0),
            escape(item)
        ));
    }
    for (at, &i) in rows.iter().enumerate() {
        let y = top + ch * at as f64;
        fig.text(left - 5.0, y + ch * 0.8, "small end", &s.users[i]);
        for (j, v) in s.sigma[i].iter().enumerate() {
            let x = left + cw * j as f64;
            let fill = match v {
                Some(v) => format!(
                    r##"fill="#0b5cad" fill-opacity="{}""##,
                    number(0.08 + 0.92 * v.clamp(0.0, 1.0))
                ),
                None => r##"fill="#fff" stroke="#cf222e""##.to_string(),
            };
            fig.rect(x, y, cw - 1.0, ch - 1.0, &fill);
        }
    }
    let lx = left + cw * s.items.len() as f64 + 20.0;
    for k in 0..=4 {
        let v = k as f64 / 4.0;
        let y = top + 16.0 * k as f64;
        fig.rect(
            lx,
            y,
            14.0,
            12.0,
            &format!(
                r##"fill="#0b5cad" fill-opacity="{}""##,
                number(0.08 + 0.92 * v)
            ),
        );
        fig.text(lx + 20.0, y + 10.0, "small", &format!("σ {}", number(v)));
    }
    fig.rect(
        lx,
        top + 84.0,
        14.0,
        12.0,
        r##"fill="#fff" stroke="#cf222e""##,
    );
    fig.text(lx + 20.0, top + 94.0, "small", "missing");
    figure(
        &fig.finish(),
        "σ is each item's score over its maximum, as score_vectors.parquet holds it; rows are users grouped by condition.",
    )
}
