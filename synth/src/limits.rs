//! Joint limits of one participant under one condition: an unimpaired baseline per
//! participant, narrowed by the condition's restrictions (study.toml) in proportion to
//! how strongly the bands act on that participant.

use ingest::study::{Condition, Effect, Motion};
use schema::rng::Rng;

/// Reachable joint ranges in degrees (ISB shoulder angles, elbow flexion, forearm
/// rotation). Axial rotation is positive internal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Highest elevation in the flexion plane (plane of elevation 90°).
    pub flexion_max: f64,
    /// Highest elevation in the abduction plane (plane of elevation 0°).
    pub abduction_max: f64,
    pub plane_min: f64,
    pub plane_max: f64,
    pub internal_rotation_max: f64,
    pub external_rotation_max: f64,
    /// Axial rotation of the relaxed arm; a condition that induces internal rotation
    /// moves it inward.
    pub rest_axial_rotation: f64,
    pub elbow_flexion_max: f64,
    pub supination_max: f64,
    pub pronation_max: f64,
}

/// Lowest elevation the motion model uses; keeps the arm clear of the gimbal lock at 0.
pub const MIN_ELEVATION: f64 = 5.0;

impl JointLimits {
    /// An unimpaired adult's ranges, varying between participants.
    pub fn unimpaired(rng: &mut Rng) -> JointLimits {
        JointLimits {
            flexion_max: rng.uniform(160.0, 175.0),
            abduction_max: rng.uniform(155.0, 172.0),
            plane_min: rng.uniform(-45.0, -30.0),
            plane_max: rng.uniform(120.0, 135.0),
            internal_rotation_max: rng.uniform(60.0, 75.0),
            external_rotation_max: rng.uniform(70.0, 90.0),
            rest_axial_rotation: rng.uniform(5.0, 15.0),
            elbow_flexion_max: rng.uniform(138.0, 150.0),
            supination_max: rng.uniform(80.0, 90.0),
            pronation_max: rng.uniform(75.0, 85.0),
        }
    }

    /// The baseline narrowed by a condition. `severity` scales every effect (1 = typical).
    pub fn under(self, condition: &Condition, severity: f64) -> JointLimits {
        let keep = |effect: Option<Effect>| match effect {
            None | Some(Effect::Induces) => 1.0,
            Some(Effect::Limits) => 1.0 - 0.35 * severity,
            Some(Effect::SeverelyLimits) => 1.0 - 0.6 * severity,
            Some(Effect::LimitsEndRange) => 1.0 - 0.12 * severity,
        };
        let mut l = self;
        let effect = |m| condition.effect_on(m);
        l.flexion_max *= keep(effect(Motion::ShoulderFlexion));
        l.abduction_max *= keep(effect(Motion::ShoulderAbduction));
        l.elbow_flexion_max *= keep(effect(Motion::ElbowFlexion));
        l.supination_max *= keep(effect(Motion::ForearmSupination));
        l.internal_rotation_max *= keep(effect(Motion::ShoulderInternalRotation));
        l.external_rotation_max *= keep(effect(Motion::ShoulderExternalRotation));
        if effect(Motion::ShoulderInternalRotation) == Some(Effect::Induces) {
            l.rest_axial_rotation += 25.0 * severity;
            l.external_rotation_max *= 1.0 - 0.5 * severity.min(1.5);
        }
        // Bands that hold the arm down in front also keep it from reaching across.
        if l.flexion_max < self.flexion_max {
            l.plane_max = self.plane_max * (0.75 + 0.25 * l.flexion_max / self.flexion_max);
        }
        l
    }

    /// Highest reachable elevation in a given plane of elevation.
    pub fn elevation_max(&self, plane: f64) -> f64 {
        let w = (plane / 90.0).clamp(0.0, 1.0);
        let mut e = self.abduction_max + (self.flexion_max - self.abduction_max) * w;
        if plane > 90.0 {
            e -= 0.6 * (plane - 90.0);
        } else if plane < 0.0 {
            e += 0.8 * plane;
        }
        e.max(MIN_ELEVATION + 15.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unrestricted_condition_keeps_the_baseline() {
        let study = ingest::recipes::datagrace().unwrap();
        let base = JointLimits::unimpaired(&mut Rng::new(1));
        assert_eq!(base.under(&study.conditions[0], 1.0), base);
    }

    #[test]
    fn conditions_restrict_what_the_paper_says_they_restrict() {
        let study = ingest::recipes::datagrace().unwrap();
        let base = JointLimits::unimpaired(&mut Rng::new(1));
        let c2 = base.under(&study.conditions[1], 1.0);
        let c3 = base.under(&study.conditions[2], 1.0);
        let c4 = base.under(&study.conditions[3], 1.0);
        assert!(c2.flexion_max < base.flexion_max && c2.elbow_flexion_max < base.elbow_flexion_max);
        assert!(c2.supination_max < base.supination_max);
        // Condition 3 severely limits the shoulder: more than condition 2 does.
        assert!(c3.flexion_max < c2.flexion_max && c3.abduction_max < c2.abduction_max);
        assert!(c3.rest_axial_rotation > base.rest_axial_rotation + 20.0);
        assert_eq!(c3.supination_max, base.supination_max);
        // Condition 4 takes only the end of the range and leaves the elbow alone.
        assert!(c4.flexion_max < base.flexion_max && c4.flexion_max > c2.flexion_max);
        assert_eq!(c4.elbow_flexion_max, base.elbow_flexion_max);
    }

    #[test]
    fn elevation_limit_follows_the_plane() {
        let base = JointLimits::unimpaired(&mut Rng::new(2));
        assert!((base.elevation_max(0.0) - base.abduction_max).abs() < 1e-12);
        assert!((base.elevation_max(90.0) - base.flexion_max).abs() < 1e-12);
        assert!(base.elevation_max(130.0) < base.flexion_max);
        assert!(base.elevation_max(-40.0) < base.abduction_max);
    }
}
