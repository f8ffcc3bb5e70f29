//! The ego vehicle: a planar trajectory built from a speed profile over time and a curvature
//! profile over arc length, both integrated in closed form so that poses at any time are exact
//! and reproducible (no step-size dependence), and the car body that the cameras see.

use glam::{DQuat, DVec3};
use svdist_camera::Pose;

use crate::hash::StableHasher;

/// Speed at a time; speed is linear between knots and constant before the first and after the
/// last.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedKnot {
    pub t: f64,
    /// m/s; negative drives backwards.
    pub speed: f64,
}

/// A stretch of path of constant curvature (1/m, positive turns left).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvatureSegment {
    pub length: f64,
    pub curvature: f64,
}

/// Pose of a vehicle frame over time on the flat ground. Beyond the last curvature segment (and
/// before the start, for negative distance) the path runs straight.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Vehicle → world at arc length 0.
    pub start: Pose,
    pub speed_profile: Vec<SpeedKnot>,
    pub curvature_profile: Vec<CurvatureSegment>,
}

impl Trajectory {
    /// Standing still at `pose` for ever.
    pub fn stationary(pose: Pose) -> Trajectory {
        Trajectory {
            start: pose,
            speed_profile: vec![SpeedKnot { t: 0.0, speed: 0.0 }],
            curvature_profile: Vec::new(),
        }
    }

    /// Straight ahead at a constant speed.
    pub fn constant(pose: Pose, speed: f64) -> Trajectory {
        Trajectory {
            start: pose,
            speed_profile: vec![SpeedKnot { t: 0.0, speed }],
            curvature_profile: Vec::new(),
        }
    }

    /// The time of the last speed knot: how long the scripted part of the drive lasts.
    pub fn duration(&self) -> f64 {
        self.speed_profile.last().map_or(0.0, |k| k.t)
    }

    pub fn speed_at(&self, t: f64) -> f64 {
        let k = &self.speed_profile;
        match k.len() {
            0 => 0.0,
            _ if t <= k[0].t => k[0].speed,
            _ => {
                for w in k.windows(2) {
                    if t <= w[1].t {
                        let dt = w[1].t - w[0].t;
                        if dt <= 0.0 {
                            return w[1].speed;
                        }
                        let a = (t - w[0].t) / dt;
                        return w[0].speed + a * (w[1].speed - w[0].speed);
                    }
                }
                k[k.len() - 1].speed
            }
        }
    }

    /// Signed arc length driven between time 0 and `t`.
    pub fn distance_at(&self, t: f64) -> f64 {
        let k = &self.speed_profile;
        if k.is_empty() {
            return 0.0;
        }
        // Integral of the speed from the first knot's time to t, then shift to time 0.
        self.integral_from_first(t) - self.integral_from_first(0.0)
    }

    fn integral_from_first(&self, t: f64) -> f64 {
        let k = &self.speed_profile;
        let t0 = k[0].t;
        if t <= t0 {
            return (t - t0) * k[0].speed;
        }
        let mut s = 0.0;
        for w in k.windows(2) {
            let (a, b) = (w[0], w[1]);
            if t <= b.t {
                let dt = t - a.t;
                let span = b.t - a.t;
                let v_t = if span > 0.0 {
                    a.speed + (b.speed - a.speed) * dt / span
                } else {
                    b.speed
                };
                return s + 0.5 * (a.speed + v_t) * dt;
            }
            s += 0.5 * (a.speed + b.speed) * (b.t - a.t);
        }
        let last = k[k.len() - 1];
        s + (t - last.t) * last.speed
    }

    /// Curvature at arc length `s`.
    pub fn curvature_at_distance(&self, s: f64) -> f64 {
        if s < 0.0 {
            return 0.0;
        }
        let mut acc = 0.0;
        for seg in &self.curvature_profile {
            if s < acc + seg.length {
                return seg.curvature;
            }
            acc += seg.length;
        }
        0.0
    }

    /// Planar offset (in the start heading's frame) and heading change at arc length `s`.
    fn local_at_distance(&self, s: f64) -> (f64, f64, f64) {
        if s <= 0.0 {
            return (s, 0.0, 0.0);
        }
        let (mut x, mut y, mut psi) = (0.0, 0.0, 0.0);
        let mut remaining = s;
        for seg in &self.curvature_profile {
            if remaining <= 0.0 {
                break;
            }
            let l = remaining.min(seg.length.max(0.0));
            advance(&mut x, &mut y, &mut psi, seg.curvature, l);
            remaining -= l;
        }
        if remaining > 0.0 {
            advance(&mut x, &mut y, &mut psi, 0.0, remaining);
        }
        (x, y, psi)
    }

    fn start_heading(&self) -> f64 {
        let f = self.start.rotation * DVec3::X;
        f.y.atan2(f.x)
    }

    pub fn pose_at(&self, t: f64) -> Pose {
        self.pose_at_distance(self.distance_at(t))
    }

    pub fn pose_at_distance(&self, s: f64) -> Pose {
        let (x, y, dpsi) = self.local_at_distance(s);
        let psi0 = self.start_heading();
        let (sn, cs) = psi0.sin_cos();
        let offset = DVec3::new(cs * x - sn * y, sn * x + cs * y, 0.0);
        Pose::new(
            DQuat::from_rotation_z(dpsi) * self.start.rotation,
            self.start.translation + offset,
        )
    }

    /// Linear (world, m/s) and angular (world, rad/s) velocity of the vehicle frame's origin.
    pub fn velocity_at(&self, t: f64) -> (DVec3, DVec3) {
        let s = self.distance_at(t);
        let v = self.speed_at(t);
        let (_, _, dpsi) = self.local_at_distance(s);
        let psi = self.start_heading() + dpsi;
        let kappa = self.curvature_at_distance(s);
        (
            DVec3::new(psi.cos() * v, psi.sin() * v, 0.0),
            DVec3::new(0.0, 0.0, kappa * v),
        )
    }

    pub fn is_static(&self) -> bool {
        self.speed_profile.iter().all(|k| k.speed == 0.0)
    }

    pub(crate) fn hash_into(&self, h: &mut StableHasher) {
        hash_pose(h, &self.start);
        h.u64(self.speed_profile.len() as u64);
        for k in &self.speed_profile {
            h.f64(k.t);
            h.f64(k.speed);
        }
        h.u64(self.curvature_profile.len() as u64);
        for c in &self.curvature_profile {
            h.f64(c.length);
            h.f64(c.curvature);
        }
    }
}

/// Exact integration of a constant-curvature arc of length `l`.
fn advance(x: &mut f64, y: &mut f64, psi: &mut f64, kappa: f64, l: f64) {
    let dpsi = kappa * l;
    if dpsi.abs() < 1e-9 {
        // Second-order expansion avoids 0/0 on straight pieces.
        let mid = *psi + 0.5 * dpsi;
        *x += l * mid.cos();
        *y += l * mid.sin();
    } else {
        *x += ((*psi + dpsi).sin() - psi.sin()) / kappa;
        *y += (psi.cos() - (*psi + dpsi).cos()) / kappa;
    }
    *psi += dpsi;
}

pub(crate) fn hash_pose(h: &mut StableHasher, p: &Pose) {
    for v in [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w] {
        h.f64(v);
    }
    for v in p.translation.to_array() {
        h.f64(v);
    }
}

/// The ego vehicle: its trajectory and the instance that is its body.
#[derive(Clone, Debug, PartialEq)]
pub struct Ego {
    pub trajectory: Trajectory,
    /// Index into `Scene::instances` of the ego body (class void, mesh in the vehicle frame,
    /// motion = this trajectory), or [`Ego::NO_BODY`] for scenes without one (analytic tests).
    pub body: usize,
}

impl Ego {
    pub const NO_BODY: usize = usize::MAX;
}
