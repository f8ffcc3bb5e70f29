//! Mounting poses and rigs.

use glam::DVec3;
use svdist_camera::*;

fn axis(name: CameraName) -> DVec3 {
    Mount::nominal(name).pose().transform_vector(DVec3::Z)
}

#[test]
fn nominal_mounts_look_where_woodscape_cameras_look() {
    let down = |v: DVec3| (-v.z).asin().to_degrees();
    let (fv, mvl, mvr, rv) = (
        axis(CameraName::FV),
        axis(CameraName::MVL),
        axis(CameraName::MVR),
        axis(CameraName::RV),
    );
    assert!(fv.x > 0.9 && (down(fv) - 23.4).abs() < 0.1, "FV {fv}");
    assert!(
        mvl.y > 0.6 && mvl.x.abs() < 1e-9 && (down(mvl) - 50.0).abs() < 1e-9,
        "MVL {mvl}"
    );
    assert!(mvr.y < -0.6 && (down(mvr) - 50.0).abs() < 1e-9, "MVR {mvr}");
    assert!(rv.x < -0.8 && (down(rv) - 30.0).abs() < 1e-9, "RV {rv}");
    // Image "up" (−y of the camera) points up in the world for every camera: none is upside down.
    for name in CameraName::ALL {
        let up = Mount::nominal(name).pose().transform_vector(-DVec3::Y);
        assert!(up.z > 0.0, "{name} is upside down: {up}");
    }
    assert_eq!(Mount::nominal(CameraName::RV).translation, [-1.0678, 0.0545, 0.93039]);
}

#[test]
fn roll_turns_the_image_about_the_optical_axis() {
    let level = Orientation::Angles {
        yaw_deg: 0.0,
        pitch_down_deg: 0.0,
        roll_deg: 0.0,
    }
    .rotation();
    let rolled = Orientation::Angles {
        yaw_deg: 0.0,
        pitch_down_deg: 0.0,
        roll_deg: 90.0,
    }
    .rotation();
    assert!(
        (level * DVec3::Z - rolled * DVec3::Z).length() < 1e-12,
        "roll moved the optical axis"
    );
    // Rolled 90° clockwise seen from behind: the image's right edge now points down.
    assert!((rolled * DVec3::X - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
}

#[test]
fn mounts_are_configurable_as_json() {
    let text = r#"{"translation": [1.0, 2.0, 3.0], "orientation": {"yaw_deg": 45.0, "pitch_down_deg": 10.0}}"#;
    let m: Mount = serde_json::from_str(text).unwrap();
    let a = m.pose().transform_vector(DVec3::Z);
    assert!((a.x - a.y).abs() < 1e-12 && a.z < 0.0);
    assert!(serde_json::from_str::<Mount>(r#"{"translation": [0,0,0], "orientation": {}, "x": 1}"#).is_err());
    let rig = Rig::new(
        &Mounts::default(),
        [Camera::new(RadialPoly::WOODSCAPE_FRONT).unwrap(); 4],
    );
    assert_eq!(rig.cameras.len(), 4);
    let cal = rig.camera(CameraName::MVR).unwrap().calibration();
    assert_eq!(cal.name, "MVR");
    assert!((cal.extrinsic.pose().translation - DVec3::new(1.9446, -0.9573, 0.97305)).length() < 1e-12);
}
