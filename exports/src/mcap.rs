//! `export --format mcap`: each user's take as an MCAP file Foxglove opens (docs/mcap.md).
//! A release holds joint angles, not marker trajectories, so the 3-D view is the arm
//! reconstructed from the angles with nominal segment lengths: transforms of thorax,
//! humerus, forearm and hand, and the shoulder, elbow and wrist as scene spheres and a
//! line. The four angles and the user's SVM decision f(θ) along the trajectory are a
//! plottable channel.

use nalgebra::{UnitQuaternion, Vector3};
use release_views::takes::UserTake;
use schema::tables::USER_ID;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use takes::mcap_out::{mcap_error, nanoseconds, time_json};

pub const ANGLES_TOPIC: &str = "/datagrace/joint_angles";
pub const ANGLES_SCHEMA: &str = "datagrace.JointAngles";
pub const ARM_TOPIC: &str = "/datagrace/arm";
pub const ARM_POINTS_TOPIC: &str = "/datagrace/arm_points";

/// Nominal segment lengths of the reconstruction, metres.
const SHOULDER_OFFSET_M: f64 = 0.18;
const UPPER_ARM_M: f64 = 0.30;
const FOREARM_M: f64 = 0.25;

const ANGLES_JSON_SCHEMA: &str = r#"{
  "title": "datagrace.JointAngles",
  "type": "object",
  "properties": {
    "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
    "frame": {"type": "integer"},
    "angles_deg": {"type": "object", "description": "the release's four DOFs, degrees; null where missing"},
    "usable": {"type": "boolean"},
    "from_decision": {"type": ["number", "null"], "description": "the user's one-class SVM decision f(θ); inside the fROM iff > 0"}
  }
}"#;

const FRAME_TRANSFORMS_SCHEMA: &str = r#"{"title": "foxglove.FrameTransforms", "type": "object"}"#;
const SCENE_UPDATE_SCHEMA: &str = r#"{"title": "foxglove.SceneUpdate", "type": "object"}"#;

/// Segment orientations of the reconstructed arm in the thorax frame (ISB: X anterior,
/// Y up, Z right): humerus R = Ry(pe)·Rx(−e)·Ry(ar); forearm flexed about the humerus Z.
fn arm_rotations(a: &[f64; 4]) -> (UnitQuaternion<f64>, UnitQuaternion<f64>) {
    let [pe, e, ar, flex] = a.map(f64::to_radians);
    let y = Vector3::y_axis();
    let humerus = UnitQuaternion::from_axis_angle(&y, pe)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -e)
        * UnitQuaternion::from_axis_angle(&y, ar);
    let elbow = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), flex);
    (humerus, elbow)
}

fn quat(q: &UnitQuaternion<f64>) -> Value {
    json!({"x": q.i, "y": q.j, "z": q.k, "w": q.w})
}

fn point(p: &Vector3<f64>) -> Value {
    json!({"x": p.x, "y": p.y, "z": p.z})
}

fn transform(
    stamp: &Value,
    parent: &str,
    child: &str,
    t: Vector3<f64>,
    q: &UnitQuaternion<f64>,
) -> Value {
    json!({"timestamp": stamp, "parent_frame_id": parent, "child_frame_id": child,
           "translation": point(&t), "rotation": quat(q)})
}

/// The arm's transforms and its joint centres in the world frame (Z up, as Foxglove).
fn arm(stamp: &Value, a: &[f64; 4]) -> (Value, [Vector3<f64>; 3]) {
    // The thorax's Y (up) becomes the world's Z: +90° about X.
    let world = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let (humerus, elbow) = arm_rotations(a);
    let shoulder = Vector3::new(0.0, 0.0, SHOULDER_OFFSET_M);
    let down = |l: f64| Vector3::new(0.0, -l, 0.0);
    let transforms = vec![
        transform(stamp, "world", "thorax", Vector3::zeros(), &world),
        transform(stamp, "thorax", "humerus", shoulder, &humerus),
        transform(stamp, "humerus", "forearm", down(UPPER_ARM_M), &elbow),
        transform(
            stamp,
            "forearm",
            "hand",
            down(FOREARM_M),
            &UnitQuaternion::identity(),
        ),
    ];
    let s = world * shoulder;
    let e = s + world * (humerus * down(UPPER_ARM_M));
    let w = e + world * (humerus * (elbow * down(FOREARM_M)));
    (json!({"transforms": transforms}), [s, e, w])
}

fn scene(stamp: &Value, joints: &[Vector3<f64>; 3], inside: bool) -> Value {
    let colour = if inside {
        json!({"r": 0.1, "g": 0.7, "b": 0.3, "a": 1.0})
    } else {
        json!({"r": 0.9, "g": 0.2, "b": 0.2, "a": 1.0})
    };
    let identity = json!({"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0});
    let spheres: Vec<Value> = joints
        .iter()
        .map(|p| {
            json!({"pose": {"position": point(p), "orientation": identity},
                        "size": {"x": 0.05, "y": 0.05, "z": 0.05}, "color": colour})
        })
        .collect();
    json!({"entities": [{
        "timestamp": stamp, "frame_id": "world", "id": "arm", "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false, "spheres": spheres,
        "lines": [{"type": 0, "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": identity},
                   "thickness": 0.02, "scale_invariant": false,
                   "points": joints.iter().map(point).collect::<Vec<_>>(), "color": colour}],
    }]})
}

/// Writes one user's take as MCAP.
pub fn write_user_mcap(take: &UserTake, out: impl Write + std::io::Seek) -> std::io::Result<()> {
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .create(BufWriter::new(out))
        .map_err(mcap_error)?;
    let none = BTreeMap::new();
    let mut channel = |topic: &str, schema: &str, body: &str| -> std::io::Result<u16> {
        let id = writer
            .add_schema(schema, "jsonschema", body.as_bytes())
            .map_err(mcap_error)?;
        writer
            .add_channel(id, topic, "json", &none)
            .map_err(mcap_error)
    };
    let angles_channel = channel(ANGLES_TOPIC, ANGLES_SCHEMA, ANGLES_JSON_SCHEMA)?;
    let arm_channel = channel(
        ARM_TOPIC,
        "foxglove.FrameTransforms",
        FRAME_TRANSFORMS_SCHEMA,
    )?;
    let points_channel = channel(
        ARM_POINTS_TOPIC,
        "foxglove.SceneUpdate",
        SCENE_UPDATE_SCHEMA,
    )?;
    writer
        .write_metadata(&mcap::records::Metadata {
            name: "datagrace.user".into(),
            metadata: BTreeMap::from([
                (USER_ID.to_string(), take.user_id.clone()),
                ("segment_lengths_m".to_string(), format!("shoulder offset {SHOULDER_OFFSET_M}, upper arm {UPPER_ARM_M}, forearm {FOREARM_M} (nominal)")),
            ]),
        })
        .map_err(mcap_error)?;
    for k in 0..take.frames.len() {
        let stamp = time_json(take.times[k]);
        let decision = take.angles[k].map(|a| take.model.decision(&a));
        let named: serde_json::Map<String, Value> = take
            .dofs
            .iter()
            .enumerate()
            .map(|(d, name)| {
                (
                    name.clone(),
                    take.angles[k].map_or(Value::Null, |a| json!(a[d])),
                )
            })
            .collect();
        let mut messages = vec![(
            angles_channel,
            json!({"timestamp": stamp, "frame": take.frames[k], "angles_deg": named,
                   "usable": take.usable[k], "from_decision": decision}),
        )];
        if let Some(a) = &take.angles[k] {
            let (transforms, joints) = arm(&stamp, a);
            messages.push((arm_channel, transforms));
            messages.push((
                points_channel,
                scene(&stamp, &joints, decision.is_some_and(|d| d > 0.0)),
            ));
        }
        let ns = nanoseconds(take.times[k]);
        for (channel_id, body) in messages {
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: take.frames[k] as u32,
                log_time: ns,
                publish_time: ns,
            };
            let bytes = serde_json::to_vec(&body).map_err(std::io::Error::other)?;
            writer
                .write_to_known_channel(&header, &bytes)
                .map_err(mcap_error)?;
        }
    }
    writer.finish().map_err(mcap_error).map(drop)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joints(a: [f64; 4]) -> [Vector3<f64>; 3] {
        arm(&json!(null), &a).1
    }

    #[test]
    fn the_reconstructed_arm_hangs_down_at_zero_and_abducts_sideways() {
        let [s, e, w] = joints([0.0, 0.0, 0.0, 0.0]);
        assert!(
            (e - s - Vector3::new(0.0, 0.0, -UPPER_ARM_M)).norm() < 1e-12,
            "{e}"
        );
        assert!((w - e - Vector3::new(0.0, 0.0, -FOREARM_M)).norm() < 1e-12);
        // 90° abduction (plane 0): the arm points right, world −Y (the thorax's +Z).
        let [s, e, _] = joints([0.0, 90.0, 0.0, 0.0]);
        assert!(
            (e - s - Vector3::new(0.0, -UPPER_ARM_M, 0.0)).norm() < 1e-12,
            "{}",
            e - s
        );
        // 90° forward flexion (plane 90): the arm points anteriorly, world +X.
        let [s, e, _] = joints([90.0, 90.0, 0.0, 0.0]);
        assert!(
            (e - s - Vector3::new(UPPER_ARM_M, 0.0, 0.0)).norm() < 1e-12,
            "{}",
            e - s
        );
        // Elbow flexed 90° with the arm down: the forearm points anteriorly.
        let [_, e, w] = joints([0.0, 0.0, 0.0, 90.0]);
        assert!(
            (w - e - Vector3::new(FOREARM_M, 0.0, 0.0)).norm() < 1e-12,
            "{}",
            w - e
        );
    }
}
