//! Per user: the fROM projected on the six pairs of DOFs over Θ_union with the recorded
//! frames on top, the angle time series, and the take's QC timeline.

use super::png::{data_uri, Rgba};
use super::qc;
use super::read::{MeshView, Projections, ReleaseView, UserView, PAIRS};
use super::svg::{escape, Axes, Figure};
use std::fmt::Write;

/// Frames drawn over a projection, and per angle series, at most.
const PROJECTED_FRAMES: usize = 500;
const SERIES_FRAMES: usize = 900;
pub const DOF_COLOURS: [&str; 4] = ["#0b5cad", "#d95f02", "#1b9e77", "#7570b3"];
const FRAME_COLOUR: &str = "#d95f02";
const UNION_ONLY: Rgba = [232, 234, 237, 255];
const LIGHT: [f64; 3] = [198.0, 219.0, 239.0];
const DARK: [f64; 3] = [8.0, 48.0, 107.0];
const WIDE: f64 = 1290.0;

/// The smallest and largest value; (∞, −∞) for none.
fn extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    })
}

/// `plane_of_elevation_deg` → `plane of elevation (°)`.
pub fn dof_label(dof: &str) -> String {
    match dof.strip_suffix("_deg") {
        Some(name) => format!("{} (°)", name.replace('_', " ")),
        None => dof.replace('_', " "),
    }
}

fn dof_name(dof: &str) -> String {
    dof.strip_suffix("_deg").unwrap_or(dof).replace('_', " ")
}

/// The shade of a cell holding `share` (0 < share ≤ 1) of the fullest Θ_union cell.
fn shade(share: f64) -> Rgba {
    let t = share.clamp(0.0, 1.0).sqrt();
    let c = |k: usize| (LIGHT[k] + (DARK[k] - LIGHT[k]) * t).round() as u8;
    [c(0), c(1), c(2), 255]
}

pub fn users(view: &ReleaseView) -> String {
    let mut html = String::from(
        "<p class=\"note\">Each user's fROM is a set of points of the 40⁴ joint mesh. A \
         projection counts, over each cell of a pair of DOFs, the fROM's points across the \
         other two DOFs; the shade is that count relative to the fullest cell of Θ_union in \
         the same view (square-root scale, light to dark blue). Grey cells are in Θ_union \
         but outside this user's fROM. Orange lines are the recorded frames (usable frames, \
         down-sampled).</p><p class=\"users-index\">",
    );
    for u in &view.users {
        let _ = write!(
            html,
            "<a href=\"#user-{id}\">{id}</a><br>",
            id = escape(&u.user_id)
        );
    }
    html.push_str("</p>");
    for u in &view.users {
        html.push_str(&user(view, u));
    }
    html
}

fn user(view: &ReleaseView, u: &UserView) -> String {
    let mesh = &view.mesh;
    let usable = u.take.usable.iter().filter(|&&b| b).count();
    let inside = u.from.total();
    let mut html = format!(
        "<div class=\"user\" id=\"user-{id}\" data-user=\"{id}\"><h3>{id} · condition {c}</h3>\
         <p class=\"note\">{} frames, {usable} usable; fROM {inside} mesh points ({:.1} % of \
         Θ_union's {}); QC {}.</p><div class=\"grid\">",
        u.take.frames.len(),
        100.0 * inside as f64 / mesh.union.total().max(1) as f64,
        mesh.union.total(),
        if u.qc.marks.is_empty() {
            "no findings".to_string()
        } else {
            format!("{} findings", u.qc.marks.len())
        },
        id = escape(&u.user_id),
        c = escape(&u.condition_id),
    );
    for (p, &(a, b)) in PAIRS.iter().enumerate() {
        html.push_str(&projection(mesh, u, p, a, b));
    }
    html.push_str("</div>");
    html.push_str(&series(mesh, u));
    html.push_str(&qc::timeline(&u.qc, WIDE));
    html.push_str("</div>\n");
    html
}

/// The occupancy map of projection `p` as a PNG, rows from the top (high DOF `b`) down.
fn occupancy(mesh: &MeshView, from: &Projections, p: usize) -> String {
    let s = mesh.steps;
    let fullest = mesh.union.counts[p]
        .iter()
        .copied()
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let mut pixels = Vec::with_capacity(s * s);
    for row in 0..s {
        let ib = s - 1 - row;
        for ia in 0..s {
            let cell = ia * s + ib;
            let (mine, union) = (from.counts[p][cell], mesh.union.counts[p][cell]);
            pixels.push(match (mine, union) {
                (0, 0) => [0, 0, 0, 0],
                (0, _) => UNION_ONLY,
                (n, _) => shade(f64::from(n) / fullest),
            });
        }
    }
    data_uri(s, s, &pixels)
}

/// The data range a DOF's cells cover: its mesh points' range widened by half a cell.
fn cell_range(mesh: &MeshView, d: usize) -> (f64, f64) {
    let (lo, hi) = mesh.bounds[d];
    let half = if mesh.steps > 1 {
        (hi - lo) / (mesh.steps - 1) as f64 / 2.0
    } else {
        0.5
    };
    (lo - half, hi + half)
}

fn projection(mesh: &MeshView, u: &UserView, p: usize, a: usize, b: usize) -> String {
    let (xr, yr) = (cell_range(mesh, a), cell_range(mesh, b));
    let area = (46.0, 20.0, 146.0, 136.0);
    let axes = Axes::new(area, xr, yr);
    let (na, nb) = (dof_name(&mesh.dofs[a]), dof_name(&mesh.dofs[b]));
    let frames: Vec<(f64, f64)> = u
        .take
        .angles
        .iter()
        .flatten()
        .map(|q| (q[a], q[b]))
        .collect();
    let span = |f: fn(&(f64, f64)) -> f64| {
        let (lo, hi) = extent(frames.iter().map(f));
        format!("{lo:.0}…{hi:.0}°")
    };
    let title = format!("{}: {na} × {nb}", u.user_id);
    let desc = format!(
        "Projection of {}'s fROM on {na} (x) and {nb} (y): {} cells of {} shaded, over \
         Θ_union's {} cells; recorded frames span {na} {} and {nb} {}.",
        u.user_id,
        u.from.counts[p].iter().filter(|&&c| c > 0).count(),
        mesh.steps * mesh.steps,
        mesh.union.counts[p].iter().filter(|&&c| c > 0).count(),
        span(|f| f.0),
        span(|f| f.1),
    );
    let mut fig = Figure::new(200.0, 192.0, &title, &desc);
    fig.text(area.0, 12.0, "small", &format!("{na} × {nb}"));
    fig.image(area, &occupancy(mesh, &u.from, p));
    let points = thinned(u, PROJECTED_FRAMES, |q| (q[a], q[b]));
    fig.push(&format!(
        r#"<path class="path" stroke="{FRAME_COLOUR}" stroke-width="0.7" stroke-opacity="0.8" d="{}"/>"#,
        axes.path(points)
    ));
    axes.draw(
        &mut fig,
        &dof_label(&mesh.dofs[a]),
        &dof_label(&mesh.dofs[b]),
    );
    fig.finish()
}

/// Every `stride`-th frame's value, so that at most about `limit` remain; a frame
/// without usable angles breaks the line.
fn thinned(
    u: &UserView,
    limit: usize,
    value: impl Fn(&[f64; 4]) -> (f64, f64),
) -> Vec<Option<(f64, f64)>> {
    let n = u.take.angles.len();
    let stride = n.div_ceil(limit.max(1)).max(1);
    (0..n)
        .step_by(stride)
        .map(|k| {
            let usable = u.take.usable[k];
            u.take.angles[k].filter(|_| usable).map(|q| value(&q))
        })
        .collect()
}

fn series(mesh: &MeshView, u: &UserView) -> String {
    let times = &u.take.times;
    let (t0, t1) = (
        times.first().copied().unwrap_or(0.0),
        times.last().copied().unwrap_or(1.0),
    );
    let all = u
        .take
        .angles
        .iter()
        .flatten()
        .flat_map(|q| q.iter().copied());
    let (lo, hi) = extent(all);
    let (lo, hi) = if lo <= hi {
        (lo.min(0.0), hi)
    } else {
        (0.0, 1.0)
    };
    let area = (60.0, 26.0, WIDE - 80.0, 120.0);
    let axes = Axes::new(area, (t0, t1.max(t0 + 1e-9)), (lo, hi));
    let ranges: Vec<String> = (0..4)
        .map(|d| {
            let (l, h) = extent(u.take.angles.iter().flatten().map(|q| q[d]));
            format!("{} {l:.1}…{h:.1}°", dof_name(&mesh.dofs[d]))
        })
        .collect();
    let title = format!("{}: joint angles over the take", u.user_id);
    let desc = format!(
        "Joint angles of {} over {:.1} s ({} frames): {}.",
        u.user_id,
        t1 - t0,
        times.len(),
        ranges.join("; ")
    );
    let mut fig = Figure::new(WIDE, area.1 + area.3 + 40.0, &title, &desc);
    fig.text(area.0, 14.0, "title", &title);
    let stride = times.len().div_ceil(SERIES_FRAMES).max(1);
    for d in 0..4 {
        let points = (0..times.len()).step_by(stride).map(|k| {
            let usable = u.take.usable[k];
            u.take.angles[k]
                .filter(|_| usable)
                .map(|q| (times[k], q[d]))
        });
        fig.push(&format!(
            r#"<path class="path" stroke="{}" d="{}"/>"#,
            DOF_COLOURS[d],
            axes.path(points)
        ));
        let x = area.0 + 330.0 + 190.0 * d as f64;
        fig.rect(x, 6.0, 14.0, 3.0, &format!("fill=\"{}\"", DOF_COLOURS[d]));
        fig.text(x + 18.0, 11.0, "small", &dof_name(&mesh.dofs[d]));
    }
    axes.draw(&mut fig, "time (s)", "angle (°)");
    fig.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dofs_read_as_labels_with_units() {
        assert_eq!(
            dof_label("plane_of_elevation_deg"),
            "plane of elevation (°)"
        );
        assert_eq!(dof_label("elbow_flexion_deg"), "elbow flexion (°)");
    }

    #[test]
    fn shades_run_from_light_to_dark() {
        assert_eq!(shade(0.0), [198, 219, 239, 255]);
        assert_eq!(shade(1.0), [8, 48, 107, 255]);
        assert!(shade(0.25)[0] < shade(0.1)[0]);
    }
}
