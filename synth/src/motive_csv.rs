//! Writes a take as a Motive 1.24 CSV export (docs/design.md §3), header rows laid out as Motive
//! lays them: settings row, empty row, Type, Name, ID (quoted), Rotation/Position and the
//! axis row; then one row per exported frame. CRLF line ends, six decimals, empty cells
//! where a marker is occluded.

use super::body::{MarkerPlacement, Pose};
use nalgebra::{UnitQuaternion, Vector3};
use schema::Bone;
use std::io::{self, Write};
use takes::push_fixed6;

/// Take-level settings written in the first header row.
#[derive(Debug, Clone)]
pub struct TakeSettings {
    pub take_name: String,
    pub rate: f64,
    /// Localised start time, `2024-04-17 01.15.47.407 PM`.
    pub start_time: String,
    pub start_frame: u64,
    /// What Motive claims; a take with dropped frames has fewer rows than this.
    pub total_frames: u32,
    pub asset: String,
    /// Skeleton id shared by all bones (`E0004FC6C0`).
    pub skeleton_id: String,
    /// Per marker (study label order), the 32-hex id of its labelled trajectory.
    pub marker_ids: Vec<String>,
}

pub struct MotiveWriter<W: Write> {
    out: W,
    line: Vec<u8>,
    /// Marker indices in the order of the Bone Marker columns (by bone, then label).
    bone_marker_order: Vec<usize>,
    /// Marker indices in the order of the Marker columns (alphabetical by label).
    marker_order: Vec<usize>,
    /// Whether the export has the skeleton's Bone and Bone Marker columns.
    with_bones: bool,
}

/// One column of the header rows after Frame and Time.
struct HeaderColumn {
    kind: &'static str,
    name: String,
    id: String,
    component: &'static str,
    axis: &'static str,
}

/// Which of a column's header cells a header row shows.
type CellOf = fn(&HeaderColumn) -> String;

fn bone_name(asset: &str, bone: Bone) -> String {
    match bone {
        Bone::Hip => format!("{asset}:{asset}"),
        other => format!("{asset}:{}", other.motive_name()),
    }
}

impl<W: Write> MotiveWriter<W> {
    /// A writer of a skeleton export (bones, bone markers, markers), or with `with_bones`
    /// false of a marker-only export (a take with no skeleton solved).
    pub fn new(
        mut out: W,
        take: &TakeSettings,
        markers: &[MarkerPlacement],
        with_bones: bool,
    ) -> io::Result<Self> {
        let mut bone_marker_order: Vec<usize> = (0..markers.len()).collect();
        bone_marker_order.sort_by_key(|&i| markers[i].bone);
        let mut marker_order: Vec<usize> = (0..markers.len()).collect();
        marker_order.sort_by(|&a, &b| markers[a].label.cmp(&markers[b].label));

        let rate = format!("{:.6}", take.rate);
        let settings = [
            ("Format Version", "1.24".to_string()),
            ("Take Name", take.take_name.clone()),
            ("Take Notes", String::new()),
            ("Capture Frame Rate", rate.clone()),
            ("Export Frame Rate", rate),
            ("Capture Start Time", take.start_time.clone()),
            ("Capture Start Frame", take.start_frame.to_string()),
            ("Total Frames in Take", take.total_frames.to_string()),
            ("Total Exported Frames", take.total_frames.to_string()),
            ("Rotation Type", "Quaternion".into()),
            ("Length Units", "Millimeters".into()),
            ("Coordinate Space", "Global".into()),
        ];
        let first: Vec<String> = settings
            .iter()
            .flat_map(|(k, v)| [k.to_string(), v.clone()])
            .collect();
        write!(out, "{}\r\n\r\n", first.join(","))?;

        let mut columns: Vec<HeaderColumn> = Vec::new();
        let mut add = |kind, name: &str, id: &str, component, axes: &[&'static str]| {
            for &axis in axes {
                columns.push(HeaderColumn {
                    kind,
                    name: name.to_string(),
                    id: id.to_string(),
                    component,
                    axis,
                });
            }
        };
        let bones: &[Bone] = if with_bones { &Bone::UPPER_BODY } else { &[] };
        for &bone in bones {
            let name = bone_name(&take.asset, bone);
            add(
                "Bone",
                &name,
                &take.skeleton_id,
                "Rotation",
                &["X", "Y", "Z", "W"],
            );
            add(
                "Bone",
                &name,
                &take.skeleton_id,
                "Position",
                &["X", "Y", "Z"],
            );
        }
        if !with_bones {
            bone_marker_order.clear();
        }
        for (n, &m) in bone_marker_order.iter().enumerate() {
            let name = format!("{}:{}", take.asset, markers[m].label);
            add(
                "Bone Marker",
                &name,
                &format!("{:X}", n + 1),
                "Position",
                &["X", "Y", "Z"],
            );
        }
        for &m in &marker_order {
            let name = format!("{}:{}", take.asset, markers[m].label);
            add(
                "Marker",
                &name,
                &take.marker_ids[m],
                "Position",
                &["X", "Y", "Z"],
            );
        }
        let rows: [(&str, CellOf); 5] = [
            (",Type", |c| c.kind.to_string()),
            (",Name", |c| c.name.clone()),
            (",ID", |c| format!("\"{}\"", c.id)),
            (",", |c| c.component.to_string()),
            ("Frame,Time (Seconds)", |c| c.axis.to_string()),
        ];
        for (lead, cell) in rows {
            let cells: Vec<String> = columns.iter().map(cell).collect();
            write!(out, "{lead},{}\r\n", cells.join(","))?;
        }
        Ok(MotiveWriter {
            out,
            line: Vec::with_capacity(8192),
            bone_marker_order,
            marker_order,
            with_bones,
        })
    }

    /// Writes one frame: bone poses, the solver's expected marker positions (Bone
    /// Marker) and the measured, labelled ones (`None` = occluded).
    pub fn frame(
        &mut self,
        frame: u32,
        time_s: f64,
        pose: &Pose,
        expected: &[Vector3<f64>],
        measured: &[Option<Vector3<f64>>],
    ) -> io::Result<()> {
        let line = &mut self.line;
        line.clear();
        line.extend_from_slice(frame.to_string().as_bytes());
        line.push(b',');
        push_fixed6(line, time_s);
        if self.with_bones {
            for (q, p) in pose.rotation.iter().zip(&pose.position) {
                for v in quaternion_xyzw(q) {
                    line.push(b',');
                    push_fixed6(line, v);
                }
                push_point(line, Some(p));
            }
        }
        for &m in &self.bone_marker_order {
            push_point(line, Some(&expected[m]));
        }
        for &m in &self.marker_order {
            push_point(line, measured[m].as_ref());
        }
        line.extend_from_slice(b"\r\n");
        self.out.write_all(line)
    }

    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Scalar-last quaternion with w ≥ 0, as Motive writes it.
pub fn quaternion_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let c = q.coords;
    let s = if c.w < 0.0 { -1.0 } else { 1.0 };
    [s * c.x, s * c.y, s * c.z, s * c.w]
}

fn push_point(line: &mut Vec<u8>, p: Option<&Vector3<f64>>) {
    for k in 0..3 {
        line.push(b',');
        if let Some(p) = p {
            push_fixed6(line, p[k]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternions_are_written_with_a_non_negative_scalar() {
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(-0.5, 0.5, 0.5, 0.5));
        assert_eq!(quaternion_xyzw(&q), [-0.5, -0.5, -0.5, 0.5]);
    }
}
