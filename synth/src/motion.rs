//! The right arm's motion in a take: a guided phase (an OT has the participant sweep
//! toward each joint's limits, at a natural pace, repeated until the phase is up) followed
//! by a free phase of reaching. Every move is minimum-jerk and stays inside the session's
//! joint limits; in the free phase each joint keeps its own timing, so reaches curve.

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

/// The arm's path: during the guided phase all five joints move together between shared
/// waypoints (one sweep at a time); during the free phase each joint follows its own
/// minimum-jerk moves with its own timing, so reaches curve through the joint space as
/// real exploration does instead of running straight from one target to the next.
#[derive(Debug, Clone)]
pub struct Trajectory {
    guided: [Track; 5],
    /// Per joint, from `free_from` on. The elevation track holds the fraction of the
    /// reachable elevation at the current plane of elevation, so the arm stays inside
    /// its limits without being clamped onto them.
    free: [Track; 5],
    free_from: f64,
    limits: JointLimits,
}

/// One coordinate's minimum-jerk moves between waypoints.
#[derive(Debug, Clone)]
struct Track {
    times: Vec<f64>,
    values: Vec<f64>,
}

impl Track {
    fn starting(t: f64, value: f64) -> Track {
        Track {
            times: vec![t],
            values: vec![value],
        }
    }

    fn move_to(&mut self, duration: f64, value: f64) {
        self.times.push(self.end() + duration);
        self.values.push(value);
    }

    fn end(&self) -> f64 {
        *self.times.last().unwrap()
    }

    fn end_value(&self) -> f64 {
        *self.values.last().unwrap()
    }

    fn at(&self, t: f64) -> f64 {
        let i = self.times.partition_point(|&x| x <= t);
        if i == 0 {
            self.values[0]
        } else if i == self.times.len() {
            *self.values.last().unwrap()
        } else {
            let (t0, t1) = (self.times[i - 1], self.times[i]);
            let s = min_jerk((t - t0) / (t1 - t0));
            let (a, b) = (self.values[i - 1], self.values[i]);
            a + (b - a) * s
        }
    }

    /// Drops every waypoint after `t`, ending the track at its value there.
    fn cut_at(&mut self, t: f64) {
        let value = self.at(t);
        let keep = self.times.partition_point(|&x| x < t);
        self.times.truncate(keep);
        self.values.truncate(keep);
        self.times.push(t);
        self.values.push(value);
    }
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

/// Guided sweeps: every joint moves to the next pose over the same interval.
struct Sweeps([Track; 5]);

impl Sweeps {
    fn move_to(&mut self, duration: f64, pose: [f64; 5]) {
        for (track, value) in self.0.iter_mut().zip(pose) {
            track.move_to(duration, value);
        }
    }

    fn end(&self) -> f64 {
        self.0[0].end()
    }
}

/// The joints' places in a pose array.
const PLANE: usize = 0;
const ELEVATION: usize = 1;
const AXIAL_ROTATION: usize = 2;
const ELBOW_FLEXION: usize = 3;

impl Trajectory {
    pub fn generate(limits: JointLimits, seconds: f64, rng: &mut Rng) -> Trajectory {
        let free_s = FREE_PHASE_S.min(seconds / 2.0);
        let free_from = seconds - free_s;
        let rest = rest_pose(&limits);
        let mut sweeps = Sweeps(rest.map(|v| Track::starting(0.0, v)));
        while sweeps.end() < free_from {
            guided_cycle(&mut sweeps, &limits, rest, rng);
        }
        // The OT stops the demonstration when the guided phase is up, mid-sweep if need be.
        let mut guided = sweeps.0;
        guided.iter_mut().for_each(|track| track.cut_at(free_from));
        let mut start: [f64; 5] = std::array::from_fn(|k| guided[k].end_value());
        start[ELEVATION] = reach_fraction(&limits, start[PLANE], start[ELEVATION]);
        let mut free = start.map(|v| Track::starting(free_from, v));
        for (joint, track) in free.iter_mut().enumerate() {
            while track.end() < seconds {
                let target = free_target(&limits, joint, rng);
                track.move_to(rng.uniform(0.8, 2.2), target);
            }
        }
        Trajectory {
            guided,
            free,
            free_from,
            limits,
        }
    }

    /// The waypoint coordinates at time `t`, before the limits are applied.
    fn raw(&self, t: f64) -> [f64; 5] {
        if t < self.free_from {
            return self.guided.each_ref().map(|track| track.at(t));
        }
        let mut pose = self.free.each_ref().map(|track| track.at(t));
        let ceiling = self.limits.elevation_max(pose[PLANE]);
        pose[ELEVATION] = MIN_ELEVATION + (ceiling - MIN_ELEVATION) * pose[ELEVATION];
        pose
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

/// How far up its reachable elevation, at plane of elevation `plane`, the arm is at
/// `elevation`: 0 at the lowest elevation the model uses, 1 at the limit.
fn reach_fraction(l: &JointLimits, plane: f64, elevation: f64) -> f64 {
    let ceiling = l.elevation_max(plane.clamp(l.plane_min, l.plane_max));
    ((elevation - MIN_ELEVATION) / (ceiling - MIN_ELEVATION)).clamp(0.0, 1.0)
}

fn rest_pose(l: &JointLimits) -> [f64; 5] {
    [30.0, 12.0, l.rest_axial_rotation, 15.0, 0.0]
}

/// One demonstration of every sweep: flexion, abduction, scaption, horizontal
/// ab/adduction, axial rotation at the side and abducted, elbow flexion, forearm rotation.
fn guided_cycle(b: &mut Sweeps, l: &JointLimits, rest: [f64; 5], rng: &mut Rng) {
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

/// The next target of one joint in the free phase, drawn inside the session's limits
/// (the elevation as a fraction of the reachable elevation, see [`Trajectory`]).
fn free_target(l: &JointLimits, joint: usize, rng: &mut Rng) -> f64 {
    match joint {
        PLANE => rng.uniform(l.plane_min, l.plane_max),
        ELEVATION => rng.unit().powf(0.8),
        AXIAL_ROTATION => {
            let axial = rng.uniform(-l.external_rotation_max, l.internal_rotation_max);
            0.5 * (axial + l.rest_axial_rotation)
        }
        ELBOW_FLEXION => rng.uniform(5.0, l.elbow_flexion_max),
        _ => rng.uniform(-l.pronation_max, l.supination_max) * 0.8,
    }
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
    fn free_reaches_curve_through_the_joint_space() {
        let (_, traj) = trajectory(60.0);
        let dt = 1.0 / 120.0;
        let at = |k: usize| {
            let p = traj.at(30.0 + k as f64 * dt);
            [p.plane_of_elevation, p.elbow_flexion]
        };
        let (mut moving, mut turning) = (0, 0);
        for k in 1..3599 {
            let (a, b, c) = (at(k - 1), at(k), at(k + 1));
            let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
            let (nu, nv) = (u[0].hypot(u[1]), v[0].hypot(v[1]));
            if nu / dt > 5.0 && nv / dt > 5.0 {
                moving += 1;
                // A straight stroke has parallel successive steps.
                let sine = (u[0] * v[1] - u[1] * v[0]) / (nu * nv);
                turning += usize::from(sine.abs() > 1e-4);
            }
        }
        assert!(moving > 2000, "{moving}");
        assert!(
            turning as f64 > 0.9 * moving as f64,
            "{turning} of {moving}"
        );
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
