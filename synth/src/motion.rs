//! The right arm's motion in a take: a guided phase (an OT has the participant sweep
//! toward each joint's limits, at a natural pace, repeated until the phase is up) followed
//! by a free phase of reaching. Both are
//! minimum-jerk moves between waypoints, kept inside the session's joint limits.

use super::limits::{JointLimits, MIN_ELEVATION};
use schema::rng::Rng;

/// Arm configuration in degrees: ISB shoulder angles, elbow flexion, and forearm rotation
/// (positive supination; not one of the release's DOFs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPose {
    pub plane_of_elevation: f64,
    pub elevation: f64,
    pub axial_rotation: f64,
    pub elbow_flexion: f64,
    pub forearm_rotation: f64,
}

/// Longest free phase; the guided phase takes the rest of the take.
pub const FREE_PHASE_S: f64 = 30.0;

#[derive(Debug, Clone)]
pub struct Trajectory {
    times: Vec<f64>,
    poses: Vec<[f64; 5]>,
    limits: JointLimits,
}

impl ArmPose {
    fn from_array(a: [f64; 5]) -> ArmPose {
        ArmPose {
            plane_of_elevation: a[0],
            elevation: a[1],
            axial_rotation: a[2],
            elbow_flexion: a[3],
            forearm_rotation: a[4],
        }
    }
}

/// Minimum-jerk blend: 0 → 1 with zero velocity and acceleration at both ends.
fn min_jerk(tau: f64) -> f64 {
    tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
}

struct Builder {
    times: Vec<f64>,
    poses: Vec<[f64; 5]>,
}

impl Builder {
    fn move_to(&mut self, duration: f64, pose: [f64; 5]) {
        let t = self.times.last().copied().unwrap_or(0.0) + duration;
        self.times.push(t);
        self.poses.push(pose);
    }

    fn end(&self) -> f64 {
        *self.times.last().unwrap()
    }
}

impl Trajectory {
    pub fn generate(limits: JointLimits, seconds: f64, rng: &mut Rng) -> Trajectory {
        let free = FREE_PHASE_S.min(seconds / 2.0);
        let guided = seconds - free;
        let rest = rest_pose(&limits);
        let mut b = Builder {
            times: vec![0.0],
            poses: vec![rest],
        };
        while b.end() < guided {
            guided_cycle(&mut b, &limits, rest, rng);
        }
        // The OT stops the demonstration when the guided phase is up, mid-sweep if need be.
        let cut = b.times.partition_point(|&t| t <= guided);
        let pose_at_cut = Trajectory {
            times: b.times.clone(),
            poses: b.poses.clone(),
            limits,
        }
        .raw(guided);
        b.times.truncate(cut);
        b.poses.truncate(cut);
        if b.end() < guided {
            b.times.push(guided);
            b.poses.push(pose_at_cut);
        }
        while b.end() < seconds {
            let pose = reach_target(&limits, rng);
            b.move_to(rng.uniform(1.0, 2.0), pose);
        }
        Trajectory {
            times: b.times,
            poses: b.poses,
            limits,
        }
    }

    /// The interpolated waypoint coordinates at time `t`, before the limits are applied.
    fn raw(&self, t: f64) -> [f64; 5] {
        let i = self.times.partition_point(|&x| x <= t);
        if i == 0 {
            self.poses[0]
        } else if i == self.times.len() {
            *self.poses.last().unwrap()
        } else {
            let (t0, t1) = (self.times[i - 1], self.times[i]);
            let s = min_jerk((t - t0) / (t1 - t0));
            let (a, b) = (self.poses[i - 1], self.poses[i]);
            std::array::from_fn(|k| a[k] + (b[k] - a[k]) * s)
        }
    }

    /// The arm pose at time `t` seconds.
    pub fn at(&self, t: f64) -> ArmPose {
        let l = &self.limits;
        let mut pose = ArmPose::from_array(self.raw(t));
        pose.plane_of_elevation = pose.plane_of_elevation.clamp(l.plane_min, l.plane_max);
        let ceiling = l.elevation_max(pose.plane_of_elevation);
        pose.elevation = pose.elevation.clamp(MIN_ELEVATION, ceiling);
        pose.axial_rotation = pose
            .axial_rotation
            .clamp(-l.external_rotation_max, l.internal_rotation_max);
        pose.elbow_flexion = pose.elbow_flexion.clamp(0.0, l.elbow_flexion_max);
        pose.forearm_rotation = pose
            .forearm_rotation
            .clamp(-l.pronation_max, l.supination_max);
        pose
    }
}

fn rest_pose(l: &JointLimits) -> [f64; 5] {
    [30.0, 12.0, l.rest_axial_rotation, 15.0, 0.0]
}

/// One demonstration of every sweep: flexion, abduction, scaption, horizontal
/// ab/adduction, axial rotation at the side and abducted, elbow flexion, forearm rotation.
fn guided_cycle(b: &mut Builder, l: &JointLimits, rest: [f64; 5], rng: &mut Rng) {
    let ar = l.rest_axial_rotation;
    let near = |rng: &mut Rng, x: f64| x * rng.uniform(0.95, 1.0);
    let horizontal = 85.0_f64.min(l.elevation_max(l.plane_max));
    let sweeps: [([f64; 5], [f64; 5]); 8] = [
        (
            [90.0, 15.0, ar, 10.0, 0.0],
            [90.0, near(rng, l.flexion_max), ar, 10.0, 0.0],
        ),
        (
            [0.0, 15.0, ar, 10.0, 0.0],
            [0.0, near(rng, l.abduction_max), ar, 10.0, 0.0],
        ),
        (
            [45.0, 15.0, ar, 10.0, 0.0],
            [45.0, near(rng, l.elevation_max(45.0)), ar, 10.0, 0.0],
        ),
        (
            [near(rng, l.plane_min), horizontal, ar, 20.0, 0.0],
            [near(rng, l.plane_max), horizontal, ar, 20.0, 0.0],
        ),
        (
            [20.0, 20.0, -near(rng, l.external_rotation_max), 90.0, 0.0],
            [20.0, 20.0, near(rng, l.internal_rotation_max), 90.0, 0.0],
        ),
        (
            [0.0, 80.0, -0.8 * l.external_rotation_max, 90.0, 0.0],
            [0.0, 80.0, 0.8 * l.internal_rotation_max, 90.0, 0.0],
        ),
        (
            [30.0, 15.0, ar, 0.0, 0.0],
            [30.0, 15.0, ar, near(rng, l.elbow_flexion_max), 0.0],
        ),
        (
            [30.0, 15.0, ar, 90.0, -near(rng, l.pronation_max)],
            [30.0, 15.0, ar, 90.0, near(rng, l.supination_max)],
        ),
    ];
    // About 3.5 s a sweep: one cycle of all eight fits in the 30 s guided phase.
    for (approach, extreme) in sweeps {
        let sweep = rng.uniform(0.9, 1.3);
        b.move_to(rng.uniform(0.6, 0.9), approach);
        b.move_to(sweep, extreme);
        b.move_to(0.2, extreme);
        b.move_to(sweep, approach);
        b.move_to(rng.uniform(0.6, 0.9), rest);
    }
}

/// A random reach inside the session's limits.
fn reach_target(l: &JointLimits, rng: &mut Rng) -> [f64; 5] {
    let plane = rng.uniform(l.plane_min, l.plane_max);
    let top = l.elevation_max(plane);
    let elevation = MIN_ELEVATION + (top - MIN_ELEVATION) * rng.unit().powf(0.8);
    let axial = rng.uniform(-l.external_rotation_max, l.internal_rotation_max);
    let axial = 0.5 * (axial + l.rest_axial_rotation);
    [
        plane,
        elevation,
        axial,
        rng.uniform(5.0, l.elbow_flexion_max),
        rng.uniform(-l.pronation_max, l.supination_max) * 0.8,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trajectory(seconds: f64) -> (JointLimits, Trajectory) {
        let mut rng = Rng::new(3);
        let limits = JointLimits::unimpaired(&mut rng);
        (limits, Trajectory::generate(limits, seconds, &mut rng))
    }

    #[test]
    fn the_arm_stays_inside_its_limits() {
        let (l, traj) = trajectory(60.0);
        for k in 0..7200 {
            let p = traj.at(k as f64 / 120.0);
            assert!(p.elevation >= MIN_ELEVATION);
            assert!(p.elevation <= l.elevation_max(p.plane_of_elevation) + 1e-9);
            assert!(p.elbow_flexion >= 0.0 && p.elbow_flexion <= l.elbow_flexion_max);
            assert!(p.axial_rotation <= l.internal_rotation_max);
            assert!(p.axial_rotation >= -l.external_rotation_max);
        }
    }

    #[test]
    fn the_guided_phase_reaches_close_to_each_limit() {
        let (l, traj) = trajectory(60.0);
        let guided: Vec<ArmPose> = (0..3600).map(|k| traj.at(k as f64 / 120.0)).collect();
        let max_by = |f: fn(&ArmPose) -> f64| guided.iter().map(f).fold(f64::MIN, f64::max);
        assert!(max_by(|p| p.elevation) > 0.94 * l.flexion_max.max(l.abduction_max));
        assert!(max_by(|p| p.elbow_flexion) > 0.94 * l.elbow_flexion_max);
        assert!(max_by(|p| p.axial_rotation) > 0.94 * l.internal_rotation_max);
    }

    #[test]
    fn motion_is_smooth() {
        let (_, traj) = trajectory(60.0);
        let dt = 1.0 / 120.0;
        for k in 0..7199 {
            let (a, b) = (traj.at(k as f64 * dt), traj.at((k + 1) as f64 * dt));
            // No joint moves faster than 1000 °/s in this model.
            assert!((b.elevation - a.elevation).abs() / dt < 1000.0, "frame {k}");
            assert!((b.plane_of_elevation - a.plane_of_elevation).abs() / dt < 1000.0);
        }
    }
}
