use std::fmt;
use std::str::FromStr;

/// Declares `Bone` from (bone, parent) rows: the variants, `ALL` in row order, the Motive
/// names (the variant's name) and the parents.
macro_rules! bones {
    ($($bone:ident => $parent:expr,)*) => {
        /// The bones of Motive's skeleton assets (upper body, legs and feet, fingers), in the
        /// order Motive exports them. `Hip` is the root; Motive names it after the asset
        /// (`Skeleton 001:Skeleton 001`).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Deserialize)]
        #[serde(try_from = "String")]
        pub enum Bone {
            $($bone,)*
        }

        impl Bone {
            /// Every bone of every Motive skeleton.
            pub const ALL: [Bone; [$(Bone::$bone),*].len()] = [$(Bone::$bone),*];

            /// The name Motive gives the bone (the root takes the asset's name instead).
            pub fn motive_name(self) -> &'static str {
                match self {
                    $(Bone::$bone => stringify!($bone),)*
                }
            }

            /// The bone this one hangs from; `None` for the root.
            pub fn parent(self) -> Option<Bone> {
                #[allow(unused_imports)]
                use Bone::*;
                match self {
                    $(Bone::$bone => $parent,)*
                }
            }
        }
    };
}

bones! {
    Hip => None,
    Ab => Some(Hip),
    Chest => Some(Ab),
    Neck => Some(Chest),
    Head => Some(Neck),
    LShoulder => Some(Chest),
    LUArm => Some(LShoulder),
    LFArm => Some(LUArm),
    LHand => Some(LFArm),
    RShoulder => Some(Chest),
    RUArm => Some(RShoulder),
    RFArm => Some(RUArm),
    RHand => Some(RFArm),
    LThigh => Some(Hip),
    LShin => Some(LThigh),
    LFoot => Some(LShin),
    LToe => Some(LFoot),
    RThigh => Some(Hip),
    RShin => Some(RThigh),
    RFoot => Some(RShin),
    RToe => Some(RFoot),
    LThumb1 => Some(LHand),
    LThumb2 => Some(LThumb1),
    LThumb3 => Some(LThumb2),
    LIndex1 => Some(LHand),
    LIndex2 => Some(LIndex1),
    LIndex3 => Some(LIndex2),
    LMiddle1 => Some(LHand),
    LMiddle2 => Some(LMiddle1),
    LMiddle3 => Some(LMiddle2),
    LRing1 => Some(LHand),
    LRing2 => Some(LRing1),
    LRing3 => Some(LRing2),
    LPinky1 => Some(LHand),
    LPinky2 => Some(LPinky1),
    LPinky3 => Some(LPinky2),
    RThumb1 => Some(RHand),
    RThumb2 => Some(RThumb1),
    RThumb3 => Some(RThumb2),
    RIndex1 => Some(RHand),
    RIndex2 => Some(RIndex1),
    RIndex3 => Some(RIndex2),
    RMiddle1 => Some(RHand),
    RMiddle2 => Some(RMiddle1),
    RMiddle3 => Some(RMiddle2),
    RRing1 => Some(RHand),
    RRing2 => Some(RRing1),
    RRing3 => Some(RRing2),
    RPinky1 => Some(RHand),
    RPinky2 => Some(RPinky1),
    RPinky3 => Some(RPinky2),
}

/// Body side of a limb.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Bone {
    /// The bones of Motive's Conventional Upper skeleton, which synth writes.
    pub const UPPER_BODY: [Bone; 13] = [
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

    pub fn side(self) -> Option<Side> {
        match self.motive_name().as_bytes()[0] {
            b'L' => Some(Side::Left),
            b'R' => Some(Side::Right),
            _ => None,
        }
    }
}

impl fmt::Display for Bone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.motive_name())
    }
}

/// A name that is none of the skeleton's bones.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownBone(pub String);

impl fmt::Display for UnknownBone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<_> = Bone::ALL.iter().map(|b| b.motive_name()).collect();
        write!(
            f,
            "unknown bone `{}` (expected one of {})",
            self.0,
            names.join(", ")
        )
    }
}

impl std::error::Error for UnknownBone {}

impl FromStr for Bone {
    type Err = UnknownBone;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Bone::ALL
            .into_iter()
            .find(|b| b.motive_name() == s)
            .ok_or_else(|| UnknownBone(s.to_string()))
    }
}

impl TryFrom<String> for Bone {
    type Error = UnknownBone;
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
        assert!("Pelvis"
            .parse::<Bone>()
            .unwrap_err()
            .to_string()
            .contains("Pelvis"));
    }

    #[test]
    fn every_bone_of_a_full_body_motive_skeleton_is_known_with_its_side() {
        assert_eq!(Bone::ALL.len(), 51);
        for (name, side) in [
            ("LFoot", Some(Side::Left)),
            ("RToe", Some(Side::Right)),
            ("RPinky3", Some(Side::Right)),
            ("Head", None),
        ] {
            assert_eq!(name.parse::<Bone>().unwrap().side(), side, "{name}");
        }
        assert_eq!("LThigh".parse::<Bone>().unwrap().parent(), Some(Bone::Hip));
        assert_eq!(
            "RIndex1".parse::<Bone>().unwrap().parent(),
            Some(Bone::RHand)
        );
        assert!(Bone::UPPER_BODY.iter().all(|b| Bone::ALL.contains(b)));
    }
}
