use std::fmt;

/// The four joint degrees of freedom of a DataGRACE user's fROM, in release order.
/// Under the `isb` convention they are the ISB shoulder angles and elbow flexion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Dof {
    PlaneOfElevation,
    Elevation,
    AxialRotation,
    ElbowFlexion,
}

impl Dof {
    pub const ALL: [Dof; 4] = [
        Dof::PlaneOfElevation,
        Dof::Elevation,
        Dof::AxialRotation,
        Dof::ElbowFlexion,
    ];

    /// Snake-case name used as a key in study.toml and as a column stem.
    pub fn key(self) -> &'static str {
        match self {
            Dof::PlaneOfElevation => "plane_of_elevation",
            Dof::Elevation => "elevation",
            Dof::AxialRotation => "axial_rotation",
            Dof::ElbowFlexion => "elbow_flexion",
        }
    }

    /// Column name of the angle in degrees (`elevation_deg`).
    pub fn column(self) -> String {
        format!("{}_deg", self.key())
    }
}

impl fmt::Display for Dof {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

/// How the four DOFs are defined: study.toml's `kinematics.convention`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Convention {
    /// ISB shoulder Y-X-Y and elbow flexion (Wu et al. 2005).
    Isb,
    /// ZYX Euler angles of the prior learning-rom work.
    Keyvanian,
}

impl Convention {
    pub const ALL: [Convention; 2] = [Convention::Isb, Convention::Keyvanian];

    /// The name study.toml and `--convention` use.
    pub fn name(self) -> &'static str {
        match self {
            Convention::Isb => "isb",
            Convention::Keyvanian => "keyvanian",
        }
    }
}
