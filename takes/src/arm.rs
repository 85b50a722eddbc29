//! The arm a marker model measures: the landmark labels a study names and the subject's
//! arm parameters (docs/design.md §5), as study.toml, participants.csv and a C3D's
//! PROCESSING group give them.

use schema::Side;

/// The measured subject parameters of the arm, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmParameters {
    /// Acromion marker to the shoulder joint centre, along the wand.
    pub shoulder_offset_mm: f64,
    /// Across the elbow at the epicondyles.
    pub elbow_width_mm: f64,
    /// Across the wrist at the styloids.
    pub wrist_width_mm: f64,
}

/// The arm measurements a take itself carries (a C3D's PROCESSING group: Vicon's
/// RShoulderOffset, RElbowWidth, RWristWidth and the L… twins), where all three of a side
/// are there.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SubjectArms {
    pub right: Option<ArmParameters>,
    pub left: Option<ArmParameters>,
}

impl SubjectArms {
    pub fn of(&self, arm: Side) -> Option<ArmParameters> {
        match arm {
            Side::Right => self.right,
            Side::Left => self.left,
        }
    }
}

/// The landmark labels of the arm model (docs/design.md §5's defaults: the Conventional / Plug-in
/// Gait names, the arm's side prefixed); study.toml's `[kinematics.landmarks]` may rename any.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Landmarks {
    /// Incisura jugularis (IJ).
    pub clav: String,
    /// Processus xiphoideus (PX).
    pub strn: String,
    pub c7: String,
    /// The T8 stand-in.
    pub t10: String,
    /// Acromion (default RSHO, or LSHO for the left arm).
    pub sho: Option<String>,
    /// Lateral epicondyle, EL (RELB / LELB).
    pub elb: Option<String>,
    /// Wrist bar, radial side (RWRA / LWRA).
    pub wra: Option<String>,
    /// Wrist bar, ulnar side (RWRB / LWRB).
    pub wrb: Option<String>,
}

impl Default for Landmarks {
    fn default() -> Self {
        let s = |x: &str| x.to_string();
        Landmarks {
            clav: s("CLAV"),
            strn: s("STRN"),
            c7: s("C7"),
            t10: s("T10"),
            sho: None,
            elb: None,
            wra: None,
            wrb: None,
        }
    }
}

impl Landmarks {
    /// The labels for `arm`, in field order (CLAV, STRN, C7, T10, SHO, ELB, WRA, WRB).
    pub fn labels(&self, arm: Side) -> [String; 8] {
        let prefix = if arm == Side::Left { 'L' } else { 'R' };
        let or_default = |given: &Option<String>, name: &str| {
            given.clone().unwrap_or_else(|| format!("{prefix}{name}"))
        };
        [
            self.clav.clone(),
            self.strn.clone(),
            self.c7.clone(),
            self.t10.clone(),
            or_default(&self.sho, "SHO"),
            or_default(&self.elb, "ELB"),
            or_default(&self.wra, "WRA"),
            or_default(&self.wrb, "WRB"),
        ]
    }
}
