//! The online training source: the same seed gives the same bytes, a source started at step s
//! continues the stream where another left it, and what it renders is exact ground truth at the
//! network's size.

use glam::DVec2;
use svdist_camera::LensRegion;
use svdist_datasets::config::nominal_lens;
use svdist_datasets::online::{OnlineConfig, OnlineSource, draw};
use svdist_datasets::{GenerateConfig, Preset, Sample, SampleSource};

fn config() -> OnlineConfig {
    let mut c = OnlineConfig::new(GenerateConfig::preset(Preset::Tiny), 64, 48, 3);
    c.pool = 2;
    c.renew_every = 2;
    c.neighbours = true;
    c
}

fn batches(source: &mut OnlineSource, steps: std::ops::Range<usize>) -> Vec<Vec<Sample>> {
    steps.map(|s| source.batch(s, 2).expect("renders")).collect()
}

#[test]
fn the_stream_is_deterministic_and_resumes_where_it_left() {
    let mut a = OnlineSource::new(config()).unwrap();
    let straight = batches(&mut a, 0..4);
    assert_ne!(straight[0], straight[1], "every step has its own images");
    assert_ne!(straight[0][0].image, straight[0][1].image);

    // A fresh source gives the same bytes; one started at step 2 (a resumed run) continues them.
    let mut b = OnlineSource::new(config()).unwrap();
    assert_eq!(batches(&mut b, 0..2), straight[..2]);
    let mut c = OnlineSource::new(config()).unwrap();
    assert_eq!(batches(&mut c, 2..4), straight[2..]);
    // Asking out of order restarts the producer at the step asked for.
    assert_eq!(c.batch(1, 2).unwrap(), straight[1]);

    let other = OnlineConfig { seed: 4, ..config() };
    let mut d = OnlineSource::new(other).unwrap();
    assert_ne!(d.batch(0, 2).unwrap(), straight[0]);
    assert_ne!(a.describe(), d.describe());
}

#[test]
fn samples_are_exact_ground_truth_at_the_network_size() {
    let c = config();
    let mut source = OnlineSource::new(c.clone()).unwrap();
    let space = c.world.lens_space();
    let mut road = 0;
    for step in 0..3 {
        for (j, s) in source.batch(step, 2).unwrap().iter().enumerate() {
            let cam = s.calibration.camera;
            assert_eq!(cam.size(), (64, 48));
            let d = draw(&c, step, j).unwrap();
            assert_eq!(s.entry.camera, d.pose);
            // The calibration is the drawn lens scaled exactly, and the lens is a training one.
            assert_eq!(cam, d.lens.resized(64, 48).unwrap());
            let svdist_camera::Intrinsics::RadialPoly(lens) = cam.intrinsics() else {
                panic!("a radial polynomial lens")
            };
            assert_eq!(space.region_of(&nominal_lens(), lens), Some(LensRegion::Train));
            let dist = s.distance.as_ref().unwrap();
            assert_eq!((dist.width, dist.height, dist.distance.len()), (64, 48, 64 * 48));
            assert_eq!(s.image.data.len(), 64 * 48 * 3);
            assert!(s.previous.is_some() && s.next.is_some());
            let ego = s.ego.as_ref().unwrap();
            assert!(ego.body_instance.is_some(), "the own car's body is known");
            assert!(ego.previous.as_ref().unwrap().camera_to_neighbour.is_some());
            assert!(ego.next.as_ref().unwrap().dt > 0.0);
            // Road pixels lie on the ground plane z = 0: the distance along the pixel's exact ray,
            // from the camera's pose at that instant, lands on it.
            let camera_to_world = ego.vehicle_pose.unwrap() * s.calibration.extrinsic.pose();
            let classes = &s.semantics.as_ref().unwrap().data;
            for v in 0..48 {
                for u in 0..64 {
                    let i = (v * 64 + u) as usize;
                    if classes[i] != 1 || !dist.valid[i] {
                        continue;
                    }
                    let ray = cam.unproject(DVec2::new(u as f64, v as f64)).unwrap();
                    let p = camera_to_world.transform_point(ray * dist.distance[i] as f64);
                    let d = dist.distance[i] as f64;
                    assert!(
                        p.z.abs() < 2e-3 + 1e-5 * d,
                        "step {step} element {j} pixel ({u}, {v}): road point at z = {} m, distance {d} m",
                        p.z
                    );
                    road += 1;
                }
            }
        }
    }
    assert!(road > 200, "only {road} road pixels were checked");
}
