//! A researcher's own test, using svdist as a library: render an analytic scene — a camera at
//! height h above an infinite-looking ground plane — through a given WoodScape calibration
//! in-process, and check every pixel against the exact answer. A pixel whose ray r (vehicle
//! frame, unit) points down sees the plane at distance h / cos(angle between r and straight
//! down) = h / (−r_z).
//!
//! ```sh
//! cargo run --release --example exact_ground_plane -- calibration/woodscape/front.json
//! cargo test --release --example exact_ground_plane      # the same check as a #[test]
//! ```

use glam::DVec2;
use svdist_camera::{Calibration, Pose};
use svdist_datasets::render::{RenderSettings, Renderer, render_calibration};
use svdist_scenes::{Mesh, Motion, Scene, SemanticClass, Texture};

/// Renders `calibration` (resized to `width`×`height`) above a 2 km square plane at z = 0 and
/// returns (pixels checked, worst relative distance error).
fn check(calibration: &Calibration, width: u32, height: u32) -> (usize, f64) {
    let calibration = Calibration {
        camera: calibration.camera.resized(width, height).expect("the lens scales"),
        ..calibration.clone()
    };
    let mut scene = Scene::empty(); // the ego vehicle stands at the world origin
    scene.add_object(
        Mesh::plane_subdivided(2000.0, 2000.0, 64, 64),
        Texture::solid([128, 128, 128, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "ground",
    );
    let mut renderer = Renderer::new(RenderSettings::default()).expect("a GPU driver or Mesa's lavapipe");
    let frame = render_calibration(&mut renderer, &scene, 0.0, &calibration).expect("renders");

    let to_vehicle = calibration.extrinsic.pose();
    let h = to_vehicle.translation.z; // the plane is z = 0 of the vehicle frame
    let (mut checked, mut worst) = (0, 0.0f64);
    for v in 0..frame.height {
        for u in 0..frame.width {
            let i = frame.index(u, v);
            let Some(ray) = calibration.camera.unproject(DVec2::new(u as f64, v as f64)) else {
                assert!(!frame.valid[i], "pixel ({u}, {v}) is beyond the lens but valid");
                continue;
            };
            let down = -to_vehicle.transform_vector(ray).z; // cos of the angle to straight down
            if down <= 0.0 {
                assert!(!frame.valid[i], "pixel ({u}, {v}) looks up but sees something");
                continue;
            }
            let exact = h / down;
            if exact > 500.0 {
                continue; // grazing rays pass the edge of the 2 km plane
            }
            assert!(frame.valid[i], "pixel ({u}, {v}) should see the plane at {exact} m");
            assert_eq!(frame.class[i], SemanticClass::Road.id());
            let err = (frame.distance[i] as f64 - exact).abs() / exact;
            assert!(
                err < 1e-4,
                "pixel ({u}, {v}): {} m, exactly {exact} m",
                frame.distance[i]
            );
            worst = worst.max(err);
            checked += 1;
        }
    }
    (checked, worst)
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "calibration/woodscape/front.json".into());
    let calibration = Calibration::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let (checked, worst) = check(&calibration, 320, 242);
    println!("{path}: {checked} ground pixels match h / cos within {worst:.2e} relative");
}

#[test]
fn the_woodscape_front_camera_sees_the_ground_at_h_over_cos() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/calibration/woodscape/front.json");
    let (checked, worst) = check(&Calibration::load(path).unwrap(), 160, 121);
    assert!(checked > 5_000, "{checked}");
    assert!(worst < 1e-4, "{worst}");
}
