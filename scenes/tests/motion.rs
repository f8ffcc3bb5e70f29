//! Motion: poses advance by velocity · dt for constant motion, for hand-made and generated actors.

use glam::{DQuat, DVec3};
use svdist_scenes::{Motion, PathMode, PathMotion, Pose, SceneConfig, SceneKind, generate, yaw_pose};

fn advances_by_velocity(m: &Motion, t: f64, dt: f64, tol: f64) {
    let (p0, p1) = (m.pose_at(t), m.pose_at(t + dt));
    let (v, w) = m.velocity_at(t);
    let predicted = p0.translation + v * dt;
    assert!(
        (p1.translation - predicted).length() < tol,
        "{m:?} at t={t}: {:?} vs {:?}",
        p1.translation,
        predicted
    );
    let rot = DQuat::from_scaled_axis(w * dt) * p0.rotation;
    assert!(p1.rotation.angle_between(rot) < tol, "rotation at t={t}");
}

#[test]
fn constant_motion_pose_advances_by_velocity() {
    let linear = Motion::ConstantVelocity {
        start: Pose::new(DQuat::from_rotation_z(0.3), DVec3::new(1.0, 2.0, 0.0)),
        velocity: DVec3::new(3.0, -1.5, 0.25),
        yaw_rate: 0.0,
    };
    for t in [-1.0, 0.0, 0.7, 5.0] {
        advances_by_velocity(&linear, t, 0.5, 1e-12);
    }
    // With a yaw rate the velocity turns with the body: first order in dt, rotation exact.
    let turning = Motion::ConstantVelocity {
        start: yaw_pose(0.2, DVec3::new(-4.0, 0.0, 0.0)),
        velocity: DVec3::new(5.0, 0.0, 0.0),
        yaw_rate: 0.4,
    };
    for t in [0.0, 1.3, 4.0] {
        advances_by_velocity(&turning, t, 1e-4, 1e-7);
        let (p0, p1) = (turning.pose_at(t), turning.pose_at(t + 0.5));
        assert!(p1.rotation.angle_between(DQuat::from_rotation_z(0.2) * p0.rotation) < 1e-12);
    }
    let path = Motion::Path(PathMotion {
        waypoints: vec![DVec3::ZERO, DVec3::new(10.0, 0.0, 0.0), DVec3::new(10.0, 6.0, 0.0)],
        speed: 1.5,
        start_offset: 1.0,
        mode: PathMode::PingPong,
    });
    // Mid-segment on the way out (t = 2) and on the way back (t = 13, s = 2·16 − 20.5 = 11.5).
    for t in [2.0, 13.0] {
        advances_by_velocity(&path, t, 0.5, 1e-12);
    }
    assert!((path.velocity_at(13.0).0 - DVec3::new(0.0, -1.5, 0.0)).length() < 1e-12);
}

#[test]
fn generated_actors_advance_by_velocity() {
    let scene = generate(&SceneConfig::default_for(SceneKind::Street), 3).unwrap();
    let mut checked = 0;
    for inst in &scene.instances {
        if let Motion::ConstantVelocity { .. } = inst.motion {
            advances_by_velocity(&inst.motion, 1.0, 0.25, 1e-9);
            checked += 1;
        }
    }
    assert!(checked >= 2, "only {checked} constant-velocity actors");
}
