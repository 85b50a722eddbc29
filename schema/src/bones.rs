use std::fmt;
use std::str::FromStr;

/// The upper-body bones of a Motive skeleton asset, in the order Motive exports them.
/// `Hip` is the root; Motive names it after the asset (`Skeleton 001:Skeleton 001`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Deserialize)]
#[serde(try_from = "String")]
pub enum Bone {
    Hip,
    Ab,
    Chest,
    Neck,
    Head,
    LShoulder,
    LUArm,
    LFArm,
    LHand,
    RShoulder,
    RUArm,
    RFArm,
    RHand,
}

/// Body side of a limb.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Bone {
    pub const ALL: [Bone; 13] = [
        Bone::Hip,
        Bone::Ab,
        Bone::Chest,
        Bone::Neck,
        Bone::Head,
        Bone::LShoulder,
        Bone::LUArm,
        Bone::LFArm,
        Bone::LHand,
        Bone::RShoulder,
        Bone::RUArm,
        Bone::RFArm,
        Bone::RHand,
    ];

    /// The bone this one hangs from; `None` for the root.
    pub fn parent(self) -> Option<Bone> {
        use Bone::*;
        match self {
            Hip => None,
            Ab => Some(Hip),
            Chest => Some(Ab),
            Neck | LShoulder | RShoulder => Some(Chest),
            Head => Some(Neck),
            LUArm => Some(LShoulder),
            LFArm => Some(LUArm),
            LHand => Some(LFArm),
            RUArm => Some(RShoulder),
            RFArm => Some(RUArm),
            RHand => Some(RFArm),
        }
    }

    /// The name Motive gives the bone (the root takes the asset's name instead).
    pub fn motive_name(self) -> &'static str {
        use Bone::*;
        match self {
            Hip => "Hip",
            Ab => "Ab",
            Chest => "Chest",
            Neck => "Neck",
            Head => "Head",
            LShoulder => "LShoulder",
            LUArm => "LUArm",
            LFArm => "LFArm",
            LHand => "LHand",
            RShoulder => "RShoulder",
            RUArm => "RUArm",
            RFArm => "RFArm",
            RHand => "RHand",
        }
    }

    pub fn side(self) -> Option<Side> {
        use Bone::*;
        match self {
            LShoulder | LUArm | LFArm | LHand => Some(Side::Left),
            RShoulder | RUArm | RFArm | RHand => Some(Side::Right),
            _ => None,
        }
    }
}

impl fmt::Display for Bone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.motive_name())
    }
}

impl FromStr for Bone {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Bone::ALL
            .into_iter()
            .find(|b| b.motive_name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Bone::ALL.iter().map(|b| b.motive_name()).collect();
                format!("unknown bone `{s}` (expected one of {})", names.join(", "))
            })
    }
}

impl TryFrom<String> for Bone {
    type Error = String;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bone_but_the_root_reaches_the_root() {
        for bone in Bone::ALL {
            let mut b = bone;
            let mut steps = 0;
            while let Some(p) = b.parent() {
                b = p;
                steps += 1;
                assert!(steps < 10);
            }
            assert_eq!(b, Bone::Hip);
        }
    }

    #[test]
    fn names_round_trip() {
        for bone in Bone::ALL {
            assert_eq!(bone.motive_name().parse::<Bone>().unwrap(), bone);
        }
        assert!("Pelvis".parse::<Bone>().unwrap_err().contains("Pelvis"));
    }
}
