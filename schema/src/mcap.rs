//! The MCAP channels datagrace reads and writes (docs/mcap.md). Messages are JSON;
//! positions are in metres (Foxglove's convention), times in nanoseconds from the start
//! of the take, and each message's sequence number is the frame number.

/// Bone poses per frame: schema `foxglove.FrameTransforms`, one transform per bone with
/// `parent_frame_id` "world" and `child_frame_id` `<asset>:<bone>`.
pub const BONES_TOPIC: &str = "/datagrace/bones";
pub const BONES_SCHEMA: &str = "foxglove.FrameTransforms";

/// Marker positions per frame: schema `datagrace.LabeledMarkers`.
pub const MARKERS_TOPIC: &str = "/datagrace/markers";
pub const MARKERS_SCHEMA: &str = "datagrace.LabeledMarkers";

/// Metadata record with the take's settings (`rate_hz`, `take_name`, `start_time`,
/// `declared_frames`).
pub const TAKE_METADATA: &str = "datagrace.take";

pub const FRAME_TRANSFORMS_JSON_SCHEMA: &str = r#"{
  "title": "foxglove.FrameTransforms",
  "type": "object",
  "properties": {
    "transforms": {
      "type": "array",
      "items": {
        "type": "object",
        "properties": {
          "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
          "parent_frame_id": {"type": "string"},
          "child_frame_id": {"type": "string"},
          "translation": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}},
          "rotation": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}
        }
      }
    }
  }
}"#;

pub const LABELED_MARKERS_JSON_SCHEMA: &str = r#"{
  "title": "datagrace.LabeledMarkers",
  "type": "object",
  "properties": {
    "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
    "markers": {
      "type": "array",
      "items": {
        "type": "object",
        "properties": {
          "label": {"type": "string", "description": "asset:label, or Unlabeled N"},
          "kind": {"type": "string", "enum": ["labeled", "bone_marker", "rigid_body_marker", "unlabeled"]},
          "position": {"type": ["object", "null"], "description": "metres; null when occluded",
                       "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}}
        }
      }
    }
  }
}"#;
