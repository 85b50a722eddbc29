//! Joint angle conventions (docs/design.md §4). The ISB shoulder rotation is
//! `R = R_thorax^T · R_humerus = Ry(pe) · Rx(−e) · Ry(ar)`, angles in degrees.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// ISB shoulder angles (Wu et al. 2005), in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShoulderAngles {
    pub plane_of_elevation: f64,
    /// In [0, 180]; positive whatever the plane.
    pub elevation: f64,
    /// Positive = internal rotation.
    pub axial_rotation: f64,
}

/// `sin(elevation)` below this is treated as gimbal lock.
const GIMBAL_LOCK_SIN: f64 = 1e-9;

impl ShoulderAngles {
    /// The humerus orientation relative to the thorax, both as ISB frames.
    pub fn rotation(self) -> Rotation3<f64> {
        let y = Vector3::y_axis();
        let x = Vector3::x_axis();
        Rotation3::from_axis_angle(&y, self.plane_of_elevation.to_radians())
            * Rotation3::from_axis_angle(&x, -self.elevation.to_radians())
            * Rotation3::from_axis_angle(&y, self.axial_rotation.to_radians())
    }

    /// Decomposes `R_thorax^T · R_humerus`. The flag is true at gimbal lock (elevation 0
    /// or 180), where axial rotation is set to 0 and the whole Y rotation goes to the plane.
    pub fn from_rotation(r: &Matrix3<f64>) -> (ShoulderAngles, bool) {
        let elevation = r[(1, 1)].clamp(-1.0, 1.0).acos();
        let locked = elevation.sin() < GIMBAL_LOCK_SIN;
        let (plane, axial) = if !locked {
            (
                (-r[(0, 1)]).atan2(-r[(2, 1)]),
                (-r[(1, 0)]).atan2(r[(1, 2)]),
            )
        } else if r[(1, 1)] > 0.0 {
            (r[(0, 2)].atan2(r[(0, 0)]), 0.0)
        } else {
            ((-r[(0, 2)]).atan2(r[(0, 0)]), 0.0)
        };
        let angles = ShoulderAngles {
            plane_of_elevation: plane.to_degrees(),
            elevation: elevation.to_degrees(),
            axial_rotation: axial.to_degrees(),
        };
        (angles, locked)
    }
}

/// Angle in degrees between the upper-arm direction (shoulder → elbow) and the forearm
/// direction (elbow → wrist): 0 with the arm straight.
pub fn elbow_flexion(shoulder: Vector3<f64>, elbow: Vector3<f64>, wrist: Vector3<f64>) -> f64 {
    (elbow - shoulder).angle(&(wrist - elbow)).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angles(pe: f64, e: f64, ar: f64) -> ShoulderAngles {
        ShoulderAngles {
            plane_of_elevation: pe,
            elevation: e,
            axial_rotation: ar,
        }
    }

    #[test]
    fn abduction_and_flexion_read_as_the_spec_says() {
        // In ISB thorax axes (X anterior, Y up, Z right) the humerus long axis Y_h points
        // from elbow to shoulder. 90° abduction puts the elbow out to the right (+Z).
        let abducted = angles(0.0, 90.0, 0.0).rotation();
        let elbow_dir = abducted * -Vector3::y();
        assert!((elbow_dir - Vector3::z()).norm() < 1e-12);
        let flexed = angles(90.0, 90.0, 0.0).rotation();
        let elbow_dir = flexed * -Vector3::y();
        assert!((elbow_dir - Vector3::x()).norm() < 1e-12);
    }

    #[test]
    fn decomposition_inverts_composition_away_from_gimbal_lock() {
        for pe in [-80.0, -10.0, 0.0, 45.0, 90.0, 135.0, 179.0] {
            for e in [1.0, 30.0, 90.0, 150.0, 179.0] {
                for ar in [-90.0, -20.0, 0.0, 60.0, 179.0] {
                    let (back, locked) =
                        ShoulderAngles::from_rotation(angles(pe, e, ar).rotation().matrix());
                    assert!(!locked);
                    assert!(
                        (back.plane_of_elevation - pe).abs() < 1e-9,
                        "{pe} {e} {ar} {back:?}"
                    );
                    assert!((back.elevation - e).abs() < 1e-9);
                    assert!((back.axial_rotation - ar).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn gimbal_lock_folds_axial_rotation_into_the_plane() {
        let (down, locked) =
            ShoulderAngles::from_rotation(angles(30.0, 0.0, 20.0).rotation().matrix());
        assert!(locked);
        assert!((down.plane_of_elevation - 50.0).abs() < 1e-9);
        assert_eq!(down.axial_rotation, 0.0);
        let (up, locked) =
            ShoulderAngles::from_rotation(angles(30.0, 180.0, 20.0).rotation().matrix());
        assert!(locked);
        assert!((up.elevation - 180.0).abs() < 1e-9);
        let same = angles(up.plane_of_elevation, 180.0, 0.0).rotation();
        assert!((same.matrix() - angles(30.0, 180.0, 20.0).rotation().matrix()).norm() < 1e-9);
    }

    #[test]
    fn elbow_flexion_is_zero_when_straight_and_90_at_a_right_angle() {
        let s = Vector3::new(0.0, 0.0, 0.0);
        let e = Vector3::new(0.0, -300.0, 0.0);
        assert!(elbow_flexion(s, e, Vector3::new(0.0, -550.0, 0.0)).abs() < 1e-12);
        assert!((elbow_flexion(s, e, Vector3::new(250.0, -300.0, 0.0)) - 90.0).abs() < 1e-12);
    }
}

/// Intrinsic Z-Y-X Euler angles of `R = Rz(z)·Ry(y)·Rx(x)`, degrees `[z, y, x]` (the
/// `keyvanian` convention). The flag is true at gimbal lock (y = ±90°), where x is set to 0.
pub fn zyx_euler(r: &Matrix3<f64>) -> ([f64; 3], bool) {
    let y = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let locked = y.cos() < GIMBAL_LOCK_SIN;
    let (z, x) = if locked {
        ((-r[(0, 1)]).atan2(r[(1, 1)]), 0.0)
    } else {
        (r[(1, 0)].atan2(r[(0, 0)]), r[(2, 1)].atan2(r[(2, 2)]))
    };
    ([z.to_degrees(), y.to_degrees(), x.to_degrees()], locked)
}

#[cfg(test)]
mod euler_tests {
    use super::*;

    #[test]
    fn zyx_inverts_its_composition() {
        for (z, y, x) in [
            (10.0, 20.0, 30.0),
            (-120.0, -60.0, 170.0),
            (0.0, 89.0, -45.0),
        ] {
            let r = Rotation3::from_axis_angle(&Vector3::z_axis(), f64::to_radians(z))
                * Rotation3::from_axis_angle(&Vector3::y_axis(), f64::to_radians(y))
                * Rotation3::from_axis_angle(&Vector3::x_axis(), f64::to_radians(x));
            let ([a, b, c], locked) = zyx_euler(r.matrix());
            assert!(!locked);
            assert!(
                (a - z).abs() < 1e-9 && (b - y).abs() < 1e-9 && (c - x).abs() < 1e-9,
                "{a} {b} {c}"
            );
        }
    }
}
