//! A forward-kinematic upper body in Motive's skeleton convention (docs/design.md §4): bones are
//! ≈ identity in the T-pose, the subject faces +Z, the right arm lies along −X, and each
//! bone's origin sits at a fixed offset in its parent's frame. Segment lengths scale with
//! height; markers ride on their bones at per-participant offsets.

use super::motion::ArmPose;
use ingest::kinematics::ShoulderAngles;
use ingest::marker_model::{landmark_centres, MARKER_RADIUS_MM};
use ingest::study::Study;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use schema::rng::Rng;
use schema::Bone;
use takes::arm::ArmParameters;

/// Height of the reference body the offsets below come from (a real Motive 1.24 take).
const REFERENCE_HEIGHT_MM: f64 = 1780.0;

/// Offset of each bone's origin in its parent's frame at reference height, in mm, for the
/// bones of `Bone::UPPER_BODY`.
fn reference_offset(bone: Bone) -> Vector3<f64> {
    use Bone::*;
    let v = Vector3::new;
    match bone {
        Hip => v(0.0, 0.0, 0.0),
        Ab => v(0.0, 85.6, 0.0),
        Chest => v(0.0, 238.4, 0.0),
        Neck => v(0.0, 252.9, 0.0),
        Head => v(0.0, 155.1, 20.8),
        LShoulder => v(41.5, 198.2, -3.8),
        RShoulder => v(-41.5, 198.2, -3.8),
        LUArm => v(115.0, 0.0, 0.0),
        RUArm => v(-115.0, 0.0, 0.0),
        LFArm => v(356.0, 0.0, 0.0),
        RFArm => v(-356.0, 0.0, 0.0),
        LHand => v(250.3, 0.0, 0.0),
        RHand => v(-250.3, 0.0, 0.0),
        other => unreachable!("synth writes the Conventional Upper bones only, not {other}"),
    }
}

/// Where a Conventional Upper marker sits on its bone at reference height, in mm, for the
/// right side and the midline; left-side markers mirror their right twin across X. The
/// four thorax landmarks lie in the chest's midline with the front pair (CLAV, STRN) and
/// the back pair (C7, T10) centred at one depth, so the ISB thorax they define is the
/// chest bone's; RSHO, RELB and the wrist bar start here and are then moved onto their
/// joints (`Body::place_arm_landmarks`).
fn reference_marker(label: &str) -> Option<(Bone, Vector3<f64>)> {
    use Bone::*;
    let v = Vector3::new;
    let right = match label {
        "C7" => (Chest, v(0.0, 315.0, -95.0)),
        "T10" => (Chest, v(0.0, 40.0, -125.0)),
        "RBAK" => (Chest, v(-80.0, 200.0, -120.0)),
        "CLAV" => (Chest, v(0.0, 270.0, 95.0)),
        "STRN" => (Chest, v(0.0, 140.0, 125.0)),
        "RFHD" => (Head, v(-55.0, 105.0, 85.0)),
        "RBHD" => (Head, v(-55.0, 95.0, -85.0)),
        "RASI" => (Hip, v(-120.0, 50.0, 110.0)),
        "RPSI" => (Hip, v(-50.0, 60.0, -110.0)),
        "RSHO" => (RShoulder, v(-110.0, 45.0, -5.0)),
        "RUPA" => (RUArm, v(-170.0, -55.0, -45.0)),
        "RELB" => (RUArm, v(-340.0, -30.0, -25.0)),
        "RFRM" => (RFArm, v(-120.0, -40.0, -35.0)),
        "RWRA" => (RFArm, v(-235.0, 20.0, 50.0)),
        "RWRB" => (RFArm, v(-230.0, 10.0, -50.0)),
        "RFIN" => (RHand, v(-80.0, 15.0, 20.0)),
        _ => {
            let twin = label.strip_prefix('L').map(|rest| format!("R{rest}"))?;
            let (bone, offset) = reference_marker(&twin)?;
            let mirrored = match bone {
                RShoulder => LShoulder,
                RUArm => LUArm,
                RFArm => LFArm,
                RHand => LHand,
                other => other,
            };
            return Some((mirrored, v(-offset.x, offset.y, offset.z)));
        }
    };
    Some(right)
}

#[derive(Debug, Clone)]
pub struct MarkerPlacement {
    pub label: String,
    pub bone: Bone,
    /// Offset in the bone's frame, mm.
    pub offset: Vector3<f64>,
}

/// One participant's body: segment offsets and marker placements.
#[derive(Debug, Clone)]
pub struct Body {
    offsets: [Vector3<f64>; 13],
    pub markers: Vec<MarkerPlacement>,
    thorax_axes: Matrix3<f64>,
    humerus_axes: Matrix3<f64>,
}

/// Bone orientations and origins in the world frame for one frame, in `Bone::UPPER_BODY` order.
#[derive(Debug, Clone)]
pub struct Pose {
    pub rotation: [UnitQuaternion<f64>; 13],
    pub position: [Vector3<f64>; 13],
}

/// Slow trunk and head motion of one session, so the thorax is never fixed in the world.
#[derive(Debug, Clone)]
pub struct Stance {
    origin: Vector3<f64>,
    yaw_deg: f64,
    phases: [f64; 6],
}

fn index(bone: Bone) -> usize {
    bone as usize
}

fn rot(axis: Vector3<f64>, deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), deg.to_radians())
}

/// A marker of study.toml that synth cannot place on its skeleton.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UnplaceableMarker {
    #[error("synth does not know where marker `{0}` sits")]
    Unknown(String),
    #[error("study.toml puts marker `{label}` on another bone than {bone}, where synth places it")]
    OnAnotherBone { label: String, bone: Bone },
}

impl Body {
    pub fn new(
        study: &Study,
        height_cm: f64,
        arm_measures: &ArmParameters,
        rng: &mut Rng,
    ) -> Result<Body, UnplaceableMarker> {
        let scale = height_cm * 10.0 / REFERENCE_HEIGHT_MM;
        let arm = rng.uniform(0.96, 1.04);
        let forearm = rng.uniform(0.96, 1.04);
        let offsets = Bone::UPPER_BODY.map(|bone| {
            let limb = match bone {
                Bone::LFArm | Bone::RFArm => arm,
                Bone::LHand | Bone::RHand => forearm,
                _ => 1.0,
            };
            reference_offset(bone) * scale * limb
        });
        let landmarks = study.kinematics.landmarks.labels(schema::Side::Right);
        let markers = study
            .markers
            .labels
            .iter()
            .map(|label| {
                let (bone, offset) = reference_marker(label)
                    .ok_or_else(|| UnplaceableMarker::Unknown(label.clone()))?;
                if study.segment_of(label) != Some(bone) {
                    return Err(UnplaceableMarker::OnAnotherBone {
                        label: label.clone(),
                        bone,
                    });
                }
                let jitter = Vector3::from_fn(|_, _| rng.uniform(-5.0, 5.0));
                let jitter = if landmarks.contains(label) {
                    Vector3::zeros()
                } else {
                    jitter
                };
                Ok(MarkerPlacement {
                    label: label.clone(),
                    bone,
                    offset: offset * scale + jitter,
                })
            })
            .collect::<Result<_, _>>()?;
        let alignment = &study.kinematics.alignment;
        let mut body = Body {
            offsets,
            markers,
            thorax_axes: alignment.thorax.axes.matrix(),
            humerus_axes: alignment.humerus.axes.matrix(),
        };
        let found = landmarks
            .each_ref()
            .map(|l| body.markers.iter().position(|m| &m.label == l));
        if let Some(landmarks) = found.iter().copied().collect::<Option<Vec<usize>>>() {
            body.place_arm_landmarks(&landmarks, arm_measures);
        }
        Ok(body)
    }

    /// Puts the lateral epicondyle marker on the elbow's flexion axis and the wrist bar on
    /// the back of the wrist, then shifts RSHO, RELB and the bar until Plug-in Gait, given
    /// `measures`, finds its shoulder, elbow and wrist centres on the skeleton's joints (the
    /// RUArm, RFArm and RHand origins) in a reference pose. Plug-in Gait cannot have both
    /// its elbow centre on the joint and RELB on the flexion axis (its elbow plane passes
    /// through RELB, not the joint), so RELB ends a little off the axis; in other poses
    /// the centres drift from the joints. docs/kinematics.md gives the differences.
    fn place_arm_landmarks(&mut self, landmarks: &[usize], measures: &ArmParameters) {
        let [_, _, _, _, sho, elb, wra, wrb] = landmarks.try_into().expect("eight landmarks");
        let lateral = self.humerus_axes.column(2).into_owned();
        let elbow_marker = measures.elbow_width_mm / 2.0 + MARKER_RADIUS_MM;
        self.markers[elb].offset = self.offsets[index(Bone::RFArm)] + lateral * elbow_marker;
        let (dorsal, radial) = (Vector3::y(), Vector3::z());
        let bar = self.offsets[index(Bone::RHand)]
            + dorsal * (measures.wrist_width_mm / 2.0 + MARKER_RADIUS_MM);
        self.markers[wra].offset = bar + radial * measures.wrist_width_mm / 2.0;
        self.markers[wrb].offset = bar - radial * measures.wrist_width_mm / 2.0;

        let reference = ArmPose {
            plane_of_elevation: 45.0,
            elevation: 80.0,
            axial_rotation: 0.0,
            elbow_flexion: 90.0,
            forearm_rotation: 0.0,
        };
        let stance = Stance {
            origin: Vector3::zeros(),
            yaw_deg: 0.0,
            phases: [0.0; 6],
        };
        let pose = self.pose(&stance, 0.0, &reference);
        let joint = |b: Bone| pose.position[index(b)];
        for _ in 0..100 {
            let world: Vec<Vector3<f64>> = landmarks
                .iter()
                .map(|&m| self.marker_position(&pose, &self.markers[m], Vector3::zeros()))
                .collect();
            let c = landmark_centres(world.clone().try_into().expect("eight"), measures);
            let shifts = [
                (sho, 4, joint(Bone::RUArm) - c.gh),
                (elb, 5, joint(Bone::RFArm) - c.ejc),
                (wra, 6, joint(Bone::RHand) - c.wjc),
                (wrb, 7, joint(Bone::RHand) - c.wjc),
            ];
            if shifts.iter().all(|(_, _, d)| d.norm() < 1e-10) {
                break;
            }
            for (marker, at, shift) in shifts {
                let bone = index(self.markers[marker].bone);
                self.markers[marker].offset =
                    pose.rotation[bone].inverse() * (world[at] + shift - pose.position[bone]);
            }
        }
    }

    /// The skeleton's pose for the right arm in `arm` at time `t` of a session.
    pub fn pose(&self, stance: &Stance, t: f64, arm: &ArmPose) -> Pose {
        use Bone::*;
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        let wave = |k: usize, hz: f64, amp: f64| {
            amp * (std::f64::consts::TAU * hz * t + stance.phases[k]).sin()
        };
        let lean_away = 0.06 * (arm.elevation - 100.0).max(0.0);
        let mut local = [UnitQuaternion::identity(); 13];
        local[index(Hip)] = rot(y, stance.yaw_deg + wave(0, 0.05, 2.0));
        local[index(Ab)] = rot(x, wave(1, 0.11, 1.5));
        local[index(Chest)] = rot(x, wave(2, 0.07, 2.0)) * rot(z, lean_away);
        local[index(Neck)] = rot(x, wave(3, 0.13, 3.0));
        local[index(Head)] = rot(y, wave(4, 0.09, 8.0));
        local[index(RShoulder)] = rot(z, -0.12 * arm.elevation);
        local[index(LShoulder)] = rot(z, wave(5, 0.2, 1.0));
        local[index(LUArm)] = rot(z, -78.0 + wave(5, 0.3, 3.0));
        local[index(LFArm)] = rot(y, -20.0);

        let mut rotation = [UnitQuaternion::identity(); 13];
        let mut position = [Vector3::zeros(); 13];
        for bone in Bone::UPPER_BODY {
            let i = index(bone);
            match bone.parent() {
                None => {
                    rotation[i] = local[i];
                    position[i] =
                        stance.origin + Vector3::new(wave(1, 0.1, 4.0), 0.0, wave(2, 0.08, 5.0));
                }
                Some(parent) => {
                    let p = index(parent);
                    rotation[i] = if bone == RUArm {
                        self.upper_arm(&rotation[index(Chest)], arm)
                    } else if bone == RFArm {
                        rotation[p] * self.elbow(arm)
                    } else {
                        rotation[p] * local[i]
                    };
                    position[i] = position[p] + rotation[p] * self.offsets[i];
                }
            }
        }
        Pose { rotation, position }
    }

    /// RUArm orientation that gives the arm's ISB shoulder angles:
    /// R_uarm = R_chest · A_thorax · R(pe, e, ar) · A_humerusᵀ.
    fn upper_arm(&self, chest: &UnitQuaternion<f64>, arm: &ArmPose) -> UnitQuaternion<f64> {
        let shoulder = ShoulderAngles {
            plane_of_elevation: arm.plane_of_elevation,
            elevation: arm.elevation,
            axial_rotation: arm.axial_rotation,
        }
        .rotation();
        let m = chest.to_rotation_matrix().matrix()
            * self.thorax_axes
            * shoulder.matrix()
            * self.humerus_axes.transpose();
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
    }

    /// Forearm relative to the upper arm: flexion about the humerus Z axis (lateral),
    /// then forearm rotation about its long axis.
    fn elbow(&self, arm: &ArmPose) -> UnitQuaternion<f64> {
        let flexion_axis = self.humerus_axes.column(2).into_owned();
        let long_axis = self.offsets[index(Bone::RHand)];
        rot(flexion_axis, arm.elbow_flexion) * rot(long_axis, arm.forearm_rotation)
    }

    /// A marker's world position, optionally displaced on its bone (skin slippage), in mm.
    pub fn marker_position(
        &self,
        pose: &Pose,
        m: &MarkerPlacement,
        slip: Vector3<f64>,
    ) -> Vector3<f64> {
        let i = index(m.bone);
        pose.position[i] + pose.rotation[i] * (m.offset + slip)
    }
}

impl Stance {
    pub fn new(height_cm: f64, rng: &mut Rng) -> Stance {
        let hip_height = 968.0 * height_cm * 10.0 / REFERENCE_HEIGHT_MM;
        Stance {
            origin: Vector3::new(
                rng.uniform(-500.0, 500.0),
                hip_height,
                rng.uniform(-500.0, 500.0),
            ),
            yaw_deg: rng.uniform(-20.0, 20.0),
            phases: std::array::from_fn(|_| rng.uniform(0.0, std::f64::consts::TAU)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ingest::kinematics::elbow_flexion;
    use ingest::marker_model::landmark_angles;

    fn measures(height_cm: f64) -> ArmParameters {
        crate::cohort::arm_measures(height_cm)
    }

    fn arm(pe: f64, e: f64, ar: f64, flex: f64) -> ArmPose {
        ArmPose {
            plane_of_elevation: pe,
            elevation: e,
            axial_rotation: ar,
            elbow_flexion: flex,
            forearm_rotation: 30.0,
        }
    }

    #[test]
    fn the_pose_encodes_the_requested_isb_angles() {
        let study = ingest::recipes::datagrace().unwrap();
        let mut rng = Rng::new(5);
        let body = Body::new(&study, 172.0, &measures(172.0), &mut rng).unwrap();
        let stance = Stance::new(172.0, &mut rng);
        for (k, want) in [
            arm(0.0, 90.0, 0.0, 0.0),
            arm(70.0, 120.0, 30.0, 95.0),
            arm(-30.0, 40.0, -50.0, 140.0),
        ]
        .iter()
        .enumerate()
        {
            let pose = body.pose(&stance, k as f64 * 3.7, want);
            let thorax = pose.rotation[index(Bone::Chest)]
                .to_rotation_matrix()
                .matrix()
                * body.thorax_axes;
            let humerus = pose.rotation[index(Bone::RUArm)]
                .to_rotation_matrix()
                .matrix()
                * body.humerus_axes;
            let (got, _) = ShoulderAngles::from_rotation(&(thorax.transpose() * humerus));
            assert!(
                (got.plane_of_elevation - want.plane_of_elevation).abs() < 1e-9,
                "{got:?}"
            );
            assert!((got.elevation - want.elevation).abs() < 1e-9);
            assert!((got.axial_rotation - want.axial_rotation).abs() < 1e-9);
            let p = |b: Bone| pose.position[index(b)];
            let flex = elbow_flexion(p(Bone::RUArm), p(Bone::RFArm), p(Bone::RHand));
            assert!((flex - want.elbow_flexion).abs() < 1e-9, "{flex}");
        }
    }

    #[test]
    fn the_t_pose_is_identity_with_the_right_elbow_on_the_upper_arm_minus_x_axis() {
        let study = ingest::recipes::datagrace().unwrap();
        let mut rng = Rng::new(6);
        let body = Body::new(&study, 178.0, &measures(178.0), &mut rng).unwrap();
        let pose = body.pose(
            &Stance::new(178.0, &mut rng),
            0.0,
            &arm(0.0, 90.0, 0.0, 0.0),
        );
        let uarm = pose.rotation[index(Bone::RUArm)];
        let chest = pose.rotation[index(Bone::Chest)];
        assert!(
            chest.angle_to(&uarm) < 1e-9,
            "T-pose upper arm aligned with the chest"
        );
        let elbow_local = uarm.inverse()
            * (pose.position[index(Bone::RFArm)] - pose.position[index(Bone::RUArm)]);
        assert!(
            elbow_local.x < -300.0 && elbow_local.yz().norm() < 1e-9,
            "{elbow_local}"
        );
    }

    /// Marker minus bone angles over a sweep of arm poses, noise-free: the RMS per DOF
    /// and the largest GH, EJC, WJC distance from the joints.
    fn marker_model_error(pose_of: impl Fn(usize) -> ArmPose) -> ([f64; 4], f64) {
        let study = ingest::recipes::datagrace().unwrap();
        let measures = measures(170.0);
        let body = Body::new(&study, 170.0, &measures, &mut Rng::new(9)).unwrap();
        let stance = Stance::new(170.0, &mut Rng::new(10));
        let landmarks = study
            .kinematics
            .landmarks
            .labels(schema::Side::Right)
            .map(|l| body.markers.iter().find(|m| m.label == l).unwrap());
        let (mut sq, mut worst, mut n) = ([0.0; 4], 0.0f64, 0);
        for k in 0..500 {
            let arm = pose_of(k);
            let pose = body.pose(&stance, k as f64 * 0.37, &arm);
            let world = landmarks.map(|m| body.marker_position(&pose, m, Vector3::zeros()));
            let (got, _, c) = landmark_angles(world, &measures);
            let want = [
                arm.plane_of_elevation,
                arm.elevation,
                arm.axial_rotation,
                arm.elbow_flexion,
            ];
            for d in 0..4 {
                let e = (got[d] - want[d] + 540.0) % 360.0 - 180.0;
                sq[d] += e * e;
            }
            let joint = |b: Bone| pose.position[index(b)];
            for (centre, b) in [
                (c.gh, Bone::RUArm),
                (c.ejc, Bone::RFArm),
                (c.wjc, Bone::RHand),
            ] {
                worst = worst.max((centre - joint(b)).norm());
            }
            n += 1;
        }
        (sq.map(|s| (s / n as f64).sqrt()), worst)
    }

    #[test]
    fn plug_in_gait_on_synth_markers_finds_the_joints_of_the_reference_pose() {
        let (rms, worst) = marker_model_error(|_| ArmPose {
            plane_of_elevation: 45.0,
            elevation: 80.0,
            axial_rotation: 0.0,
            elbow_flexion: 90.0,
            forearm_rotation: 0.0,
        });
        assert!(worst < 1e-6, "centres {worst} mm from the joints");
        assert!(rms[0] < 1e-6 && rms[1] < 1e-6 && rms[3] < 1e-6, "{rms:?}");
        // RELB off the flexion axis, so that EJC is on the joint, turns the humerus.
        assert!((rms[2] - 4.4).abs() < 0.1, "axial rotation {}", rms[2]);
    }

    /// The bound docs/kinematics.md quotes: Plug-in Gait on synth's markers against the
    /// bones' ISB angles over the range of motion synth draws from (no noise).
    #[test]
    fn plug_in_gait_on_synth_markers_stays_near_the_bones_over_the_range_of_motion() {
        let mut rng = Rng::new(3);
        let poses: Vec<ArmPose> = (0..500)
            .map(|_| ArmPose {
                plane_of_elevation: rng.uniform(-20.0, 120.0),
                elevation: rng.uniform(30.0, 150.0),
                axial_rotation: rng.uniform(-60.0, 60.0),
                elbow_flexion: rng.uniform(10.0, 140.0),
                forearm_rotation: rng.uniform(-40.0, 40.0),
            })
            .collect();
        let (rms, worst) = marker_model_error(|k| poses[k]);
        let bound = [2.0, 1.0, 16.0, 3.5];
        assert!(rms.iter().zip(bound).all(|(e, b)| *e < b), "RMS {rms:?}");
        assert!(worst < 40.0, "centres up to {worst} mm from the joints");
    }

    #[test]
    fn every_conventional_upper_marker_has_a_place() {
        let study = ingest::recipes::datagrace().unwrap();
        let body = Body::new(&study, 165.0, &measures(165.0), &mut Rng::new(1)).unwrap();
        assert_eq!(body.markers.len(), 27);
        let lelb = body.markers.iter().find(|m| m.label == "LELB").unwrap();
        assert_eq!(lelb.bone, Bone::LUArm);
        assert!(lelb.offset.x > 250.0);
    }
}
