use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::fmt;

/// A bone-local axis with a sign, written `+X`, `-Y`, …
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(try_from = "String")]
pub struct SignedAxis {
    pub negative: bool,
    /// 0 = X, 1 = Y, 2 = Z.
    pub index: usize,
}

/// Three signed local axes that form a right-handed frame: the columns of the rotation
/// from a segment's ISB frame to the bone's local frame.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "[SignedAxis; 3]")]
pub struct AxisFrame(pub [SignedAxis; 3]);

impl SignedAxis {
    pub fn vector(self) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        v[self.index] = if self.negative { -1.0 } else { 1.0 };
        v
    }
}

impl AxisFrame {
    /// Matrix whose columns are the ISB X, Y, Z axes in the bone's local coordinates.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::from_columns(&self.0.map(SignedAxis::vector))
    }
}

/// Text that is not one of `+X -X +Y -Y +Z -Z`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not a signed axis (expected one of +X -X +Y -Y +Z -Z)")]
pub struct NotAnAxis(pub String);

/// Three axes that are not a right-handed frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotAFrame {
    #[error("axes [{0}] form a left-handed frame; ISB frames are right-handed")]
    LeftHanded(AxisFrame),
    #[error("axes [{0}] repeat an axis; give three different axes")]
    Repeated(AxisFrame),
}

impl TryFrom<String> for SignedAxis {
    type Error = NotAnAxis;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        let bad = || NotAnAxis(s.clone());
        let mut chars = s.chars();
        let negative = match chars.next() {
            Some('+') => false,
            Some('-') => true,
            _ => return Err(bad()),
        };
        let index = match (chars.next(), chars.next()) {
            (Some('X'), None) => 0,
            (Some('Y'), None) => 1,
            (Some('Z'), None) => 2,
            _ => return Err(bad()),
        };
        Ok(SignedAxis { negative, index })
    }
}

impl TryFrom<[SignedAxis; 3]> for AxisFrame {
    type Error = NotAFrame;
    fn try_from(axes: [SignedAxis; 3]) -> Result<Self, Self::Error> {
        let frame = AxisFrame(axes);
        let det = frame.matrix().determinant();
        if det > 0.5 {
            Ok(frame)
        } else if det < -0.5 {
            Err(NotAFrame::LeftHanded(frame))
        } else {
            Err(NotAFrame::Repeated(frame))
        }
    }
}

impl fmt::Display for SignedAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.negative { '-' } else { '+' };
        write!(f, "{sign}{}", ['X', 'Y', 'Z'][self.index])
    }
}

impl fmt::Display for AxisFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "{x}, {y}, {z}")
    }
}
