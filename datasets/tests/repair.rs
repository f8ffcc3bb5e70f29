//! Issue 13 on a rendered `--preset tiny` dataset: every image of a clean run has valid pixels
//! and passes the degenerate-render checks; edited vehicle data and a blank render are named by
//! inspect and by generate, which run again rewrites exactly those frames to a clean run's
//! bytes; and the vehicle data inspect expects are the renderer module's, bit for bit.

mod common;

use common::{assert_same_files, copy_dataset, scratch, tiny};
use serde_json::json;
use svdist_camera::CameraName;
use svdist_datasets::codec::{self, to_json_pretty};
use svdist_datasets::expected::SequenceEgo;
use svdist_datasets::validate::ImageChecker;
use svdist_datasets::*;

#[test]
fn every_tiny_image_has_valid_pixels() {
    let root = tiny();
    let manifest = Manifest::load(&root.join("manifest.json")).unwrap();
    let checker = ImageChecker::new(Layout::new(root), manifest.clone());
    for f in &manifest.frames {
        for &cam in &manifest.cameras {
            let check = checker.check(f.frame, cam);
            assert!(check.problems.is_empty(), "{:?}", check.problems);
            assert!(
                check.stats.valid * 4 > check.stats.pixels,
                "{} valid of {}",
                check.stats.valid,
                check.stats.pixels
            );
        }
    }
}

#[test]
fn expected_vehicle_data_are_the_renderers() {
    let plan = Plan::new(&GenerateConfig::preset(Preset::Tiny)).unwrap();
    let manifest = plan.manifest();
    for (seq, entry) in plan.sequences.iter().zip(&manifest.sequences) {
        let scene = svdist_scenes::generate(plan.scene_config(seq.kind), seq.scene_seed).unwrap();
        let ego = SequenceEgo::of_scene(&scene);
        assert_eq!(SequenceEgo::of_sequence(&manifest, entry).unwrap(), ego);
        for k in -1..seq.frames as i64 {
            let t = seq.time(k, plan.frame_rate());
            assert_eq!(ego.at(t), render::vehicle_at(&scene, t));
        }
    }
}

#[test]
fn edited_vehicle_data_and_blank_renders_are_named_and_repaired() {
    let clean = tiny();
    let dir = scratch("edited");
    let root = dir.path();
    copy_dataset(clean, root);
    let layout = Layout::new(root);
    let edit = |kind, frame, cam, f: &dyn Fn(&mut serde_json::Value)| {
        let path = layout.path(kind, frame, cam);
        let mut v = json::parse_exact(&std::fs::read(&path).unwrap()).unwrap();
        f(&mut v);
        std::fs::write(&path, to_json_pretty(&v)).unwrap();
        path
    };
    let moved = edit(FileKind::VehicleData, 1, CameraName::FV, &|v| {
        let x = v["ego_pose"]["translation"][0].as_f64().unwrap();
        v["ego_pose"]["translation"][0] = json!(x + 50.0);
    });
    let fast = edit(FileKind::VehicleData, 2, CameraName::MVL, &|v| {
        v["ego_speed"] = json!(999)
    });
    let renumbered = edit(FileKind::VehicleDataPrevious, 4, CameraName::RV, &|v| {
        v["frame"] = json!(77)
    });
    let blank = layout.path(FileKind::Rgb, 6, CameraName::MVR);
    std::fs::write(
        &blank,
        codec::encode_rgb_png(320, 242, &[135, 180, 230].repeat(320 * 242)),
    )
    .unwrap();

    let expect = [
        (&moved, "field `ego_pose`"),
        (&fast, "field `ego_speed`"),
        (&renumbered, "field `frame`"),
        (&blank, "every pixel is the colour"),
    ];
    let report = validate(root);
    assert_eq!(report.problems.len(), 4, "{:?}", report.problems);
    for (path, problem) in expect {
        assert!(
            report
                .problems
                .iter()
                .any(|p| p.starts_with(&path.display().to_string()) && p.contains(problem)),
            "inspect does not name {} with `{problem}`: {:?}",
            path.display(),
            report.problems
        );
    }

    // generate does not count those frames complete: it names the files and renders them again.
    let report = generate(&GenerateConfig::preset(Preset::Tiny), &GenerateOptions::new(root)).unwrap();
    assert_eq!((report.rendered, report.skipped), (4, 5), "{report:?}");
    for (path, problem) in expect {
        assert!(
            report
                .damaged
                .iter()
                .any(|p| p.starts_with(&path.display().to_string()) && p.contains(problem)),
            "generate does not name {}: {:?}",
            path.display(),
            report.damaged
        );
    }
    assert_same_files(clean, root);
    assert!(validate(root).is_ok());
}
