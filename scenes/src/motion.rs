//! Rigid motion of an instance over time. Every variant is a closed-form function of t, so the
//! same t gives the same pose on every machine and the previous frame (t − dt) is as exact as the
//! current one. Velocities are those of the instance frame's origin; a point p of the instance
//! moves at `linear + angular × (p − origin)`.

use glam::{DQuat, DVec3};
use svdist_camera::Pose;

use crate::ego::{Trajectory, hash_pose};
use crate::hash::StableHasher;

#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    Static(Pose),
    /// `start` is the pose at t = 0. `velocity` is the world-frame velocity at t = 0; with a yaw
    /// rate it turns with the body (a circular arc at constant speed), and the body yaws about the
    /// world z axis through its origin.
    ConstantVelocity {
        start: Pose,
        velocity: DVec3,
        yaw_rate: f64,
    },
    /// Along a polyline at constant speed, facing the direction of travel.
    Path(PathMotion),
    /// Speed and curvature profiles (the ego vehicle, vehicles driving a lane).
    Trajectory(Trajectory),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PathMode {
    /// Stops at the last waypoint.
    Once,
    /// Goes back to the first waypoint along the closing segment and starts again.
    Loop,
    /// Walks back and forth (turning around at each end).
    PingPong,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PathMotion {
    /// World positions of the instance origin; at least one.
    pub waypoints: Vec<DVec3>,
    /// m/s, ≥ 0.
    pub speed: f64,
    /// Arc length along the path at t = 0.
    pub start_offset: f64,
    pub mode: PathMode,
}

impl PathMotion {
    fn segments(&self) -> Vec<(DVec3, DVec3, f64)> {
        let w = &self.waypoints;
        let mut segs = Vec::new();
        for i in 0..w.len().saturating_sub(1) {
            segs.push((w[i], w[i + 1], (w[i + 1] - w[i]).length()));
        }
        if self.mode == PathMode::Loop && w.len() > 1 {
            segs.push((w[w.len() - 1], w[0], (w[0] - w[w.len() - 1]).length()));
        }
        segs.retain(|s| s.2 > 1e-12);
        segs
    }

    pub fn length(&self) -> f64 {
        self.segments().iter().map(|s| s.2).sum()
    }

    /// (position, unit direction of travel, moving) at time t.
    fn state(&self, t: f64) -> (DVec3, DVec3, bool) {
        let segs = self.segments();
        let total: f64 = segs.iter().map(|s| s.2).sum();
        if segs.is_empty() || total <= 0.0 {
            let p = self.waypoints.first().copied().unwrap_or(DVec3::ZERO);
            return (p, DVec3::X, false);
        }
        let raw = self.start_offset + self.speed * t;
        let (s, forward, moving) = match self.mode {
            PathMode::Once => {
                let s = raw.clamp(0.0, total);
                (s, true, self.speed > 0.0 && raw > 0.0 && raw < total)
            }
            PathMode::Loop => (raw.rem_euclid(total), true, self.speed > 0.0),
            PathMode::PingPong => {
                let m = raw.rem_euclid(2.0 * total);
                if m <= total {
                    (m, true, self.speed > 0.0)
                } else {
                    (2.0 * total - m, false, self.speed > 0.0)
                }
            }
        };
        let mut acc = 0.0;
        for (i, (a, b, l)) in segs.iter().enumerate() {
            if s <= acc + l || i == segs.len() - 1 {
                let f = ((s - acc) / l).clamp(0.0, 1.0);
                let dir = (*b - *a) / *l;
                let dir = if forward { dir } else { -dir };
                return (*a + (*b - *a) * f, dir, moving);
            }
            acc += l;
        }
        unreachable!("segments is not empty")
    }
}

fn yaw_of(dir: DVec3) -> DQuat {
    DQuat::from_rotation_z(dir.y.atan2(dir.x))
}

impl Motion {
    pub fn pose_at(&self, t: f64) -> Pose {
        match self {
            Motion::Static(p) => *p,
            Motion::ConstantVelocity {
                start,
                velocity,
                yaw_rate,
            } => {
                let w = *yaw_rate;
                let a = w * t;
                let disp = if w.abs() < 1e-12 {
                    *velocity * t
                } else {
                    // ∫₀ᵗ Rz(wτ) v dτ in closed form.
                    let (s, c) = a.sin_cos();
                    let (vx, vy) = (velocity.x, velocity.y);
                    DVec3::new(
                        (s * vx - (1.0 - c) * vy) / w,
                        ((1.0 - c) * vx + s * vy) / w,
                        velocity.z * t,
                    )
                };
                Pose::new(DQuat::from_rotation_z(a) * start.rotation, start.translation + disp)
            }
            Motion::Path(p) => {
                let (pos, dir, _) = p.state(t);
                Pose::new(yaw_of(dir), pos)
            }
            Motion::Trajectory(tr) => tr.pose_at(t),
        }
    }

    /// (linear velocity of the origin, angular velocity), both in the world frame.
    pub fn velocity_at(&self, t: f64) -> (DVec3, DVec3) {
        match self {
            Motion::Static(_) => (DVec3::ZERO, DVec3::ZERO),
            Motion::ConstantVelocity { velocity, yaw_rate, .. } => (
                DQuat::from_rotation_z(yaw_rate * t) * *velocity,
                DVec3::new(0.0, 0.0, *yaw_rate),
            ),
            Motion::Path(p) => {
                let (_, dir, moving) = p.state(t);
                if moving {
                    (dir * p.speed, DVec3::ZERO)
                } else {
                    (DVec3::ZERO, DVec3::ZERO)
                }
            }
            Motion::Trajectory(tr) => tr.velocity_at(t),
        }
    }

    pub fn is_static(&self) -> bool {
        match self {
            Motion::Static(_) => true,
            Motion::ConstantVelocity { velocity, yaw_rate, .. } => *velocity == DVec3::ZERO && *yaw_rate == 0.0,
            Motion::Path(p) => p.speed == 0.0 || p.length() == 0.0,
            Motion::Trajectory(tr) => tr.is_static(),
        }
    }

    pub(crate) fn hash_into(&self, h: &mut StableHasher) {
        match self {
            Motion::Static(p) => {
                h.u32(0);
                hash_pose(h, p);
            }
            Motion::ConstantVelocity {
                start,
                velocity,
                yaw_rate,
            } => {
                h.u32(1);
                hash_pose(h, start);
                for v in velocity.to_array() {
                    h.f64(v);
                }
                h.f64(*yaw_rate);
            }
            Motion::Path(p) => {
                h.u32(2);
                h.u64(p.waypoints.len() as u64);
                for w in &p.waypoints {
                    for v in w.to_array() {
                        h.f64(v);
                    }
                }
                h.f64(p.speed);
                h.f64(p.start_offset);
                h.u32(p.mode as u32);
            }
            Motion::Trajectory(tr) => {
                h.u32(3);
                tr.hash_into(h);
            }
        }
    }
}
