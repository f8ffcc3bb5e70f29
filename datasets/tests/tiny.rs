//! `--preset tiny` end to end, and the consistency of what it writes, judged from the written
//! files alone (read back through the reader: calibration, distance, ego poses). One tiny
//! dataset is rendered per run of this file and shared by the tests.

mod common;

use std::collections::BTreeSet;

use glam::DVec2;
use svdist_camera::CameraName;
use svdist_datasets::layout::FileKind;
use svdist_datasets::reader::RgbImage;
use svdist_datasets::*;

use common::*;

#[test]
fn tiny_preset_end_to_end() {
    let root = tiny();
    let report = validate(root);
    assert!(report.is_ok(), "inspect finds problems: {:#?}", report.problems);
    let summary = report.summary.unwrap();
    assert_eq!(
        (summary.frames, summary.images, summary.resolution),
        (9, 36, [320, 242])
    );

    let manifest = Manifest::load(&root.join("manifest.json")).unwrap();
    assert_eq!(manifest.lens_sets.len(), 12, "all twelve lens sets are in the manifest");
    for cam in CameraName::ALL {
        let sets: Vec<_> = manifest.lens_sets.iter().filter(|l| l.pose == cam).collect();
        assert_eq!(sets.len(), 3, "three sets for {cam}");
        assert_eq!(
            sets.iter().filter(|l| l.held_out).count(),
            1,
            "one held-out set for {cam}"
        );
    }
    assert!(
        manifest
            .lens_sets
            .iter()
            .all(|l| l.intrinsic["width"] == 320.0 && l.intrinsic["model"] == "radial_poly")
    );
    // The twelve lenses differ: a network cannot memorise one.
    let k1s: BTreeSet<String> = manifest
        .lens_sets
        .iter()
        .map(|l| l.intrinsic["k1"].to_string())
        .collect();
    assert_eq!(k1s.len(), 12);

    // No test_unseen lens appears in train, judged from the calibration files the reader reads.
    let ds = Dataset::open(root).unwrap();
    let lenses_of = |split: Split| -> BTreeSet<usize> {
        ds.select(&Filter::split(split))
            .iter()
            .map(|e| {
                let s = ds
                    .load(
                        e,
                        &LoadOptions {
                            neighbours: false,
                            semantics: false,
                            distance: false,
                            ..Default::default()
                        },
                    )
                    .unwrap();
                let intrinsic = svdist_datasets::manifest::intrinsic_json(&s.calibration);
                let lens = manifest
                    .lens_sets
                    .iter()
                    .find(|l| l.intrinsic == intrinsic)
                    .expect("a lens of the manifest");
                assert_eq!(Some(lens.id), e.lens_set);
                lens.id
            })
            .collect()
    };
    let (train, val, unseen) = (
        lenses_of(Split::Train),
        lenses_of(Split::Val),
        lenses_of(Split::TestUnseen),
    );
    assert_eq!(unseen, BTreeSet::from([8, 9, 10, 11]));
    assert!(
        train.is_disjoint(&unseen),
        "train {train:?} shares a lens with test_unseen {unseen:?}"
    );
    assert!(val.is_disjoint(&unseen));
    for split in Split::ALL {
        // Split files list every frame that has t − 1 and t + 1: two of each three-frame sequence.
        let listed = std::fs::read_to_string(root.join(split.file_name())).unwrap();
        assert_eq!(listed.lines().count(), 8, "{split}");
        assert!(listed.lines().all(|l| l.ends_with(".png")));
    }
}

#[test]
fn road_pixels_land_on_the_ground_plane() {
    let ds = Dataset::open(tiny()).unwrap();
    let (mut checked, mut worst) = (0usize, 0f64);
    for e in ds.entries() {
        let s = ds
            .load(
                e,
                &LoadOptions {
                    neighbours: false,
                    ..Default::default()
                },
            )
            .unwrap();
        let (d, classes) = (s.distance.unwrap(), s.semantics.unwrap());
        let cam = &s.calibration.camera;
        let to_vehicle = s.calibration.extrinsic.pose();
        for v in 0..d.height {
            for u in 0..d.width {
                let i = (v * d.width + u) as usize;
                if !d.valid[i] || classes.data[i] != 1 || d.distance[i] > 10.0 {
                    continue;
                }
                let ray = cam
                    .unproject(DVec2::new(u as f64, v as f64))
                    .expect("a valid pixel has a ray");
                let p = to_vehicle.transform_point(ray * d.distance[i] as f64);
                worst = worst.max(p.z.abs());
                assert!(
                    p.z.abs() <= 0.01,
                    "{}: road pixel ({u}, {v}) at {d} m lands at z = {} m",
                    e.name,
                    p.z,
                    d = d.distance[i]
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 20_000, "only {checked} road pixels within 10 m");
    eprintln!("{checked} road pixels within 10 m: worst |z| = {worst:.2e} m");
}

fn bilinear(img: &RgbImage, x: f64, y: f64) -> [f64; 3] {
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let mut out = [0.0; 3];
    for (dx, dy, w) in [
        (0, 0, (1.0 - fx) * (1.0 - fy)),
        (1, 0, fx * (1.0 - fy)),
        (0, 1, (1.0 - fx) * fy),
        (1, 1, fx * fy),
    ] {
        let p = img.pixel(x0 + dx, y0 + dy);
        for c in 0..3 {
            out[c] += w * p[c] as f64;
        }
    }
    out
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Frame t − 1 (previous_images) warped into frame t with frame t's written distance and the
/// written ego poses reproduces frame t's colour on static surfaces (road, lane marks, kerbs)
/// within 10 m. Shading is Lambertian without shadows, so a static surface's colour does not
/// depend on the viewpoint; what remains is texture resampling (the colour of a pixel averages
/// jittered rays over its footprint, which differs between the two views, and the warp samples
/// t − 1 bilinearly). Pixels next to a class edge or an invalid pixel, and points that t − 1
/// sees occluded (its own written distance disagrees), are left out. Asserted: the mean absolute
/// difference over R, G, B is at most 2 levels (of 255) at the median and 6 at the 90th
/// percentile (measured: 0.56 and 2.9 on the tiny preset), and the 90th percentile is under half
/// of what comparing the same pixel without the warp gives (measured: 13), so wrong ego poses
/// or distances fail.
#[test]
fn previous_frame_warps_onto_the_current_frame() {
    let root = tiny();
    let ds = Dataset::open(root).unwrap();
    let manifest = ds.manifest.clone().unwrap();
    let (mut warped, mut unwarped) = (Vec::new(), Vec::new());
    for e in ds.entries() {
        if manifest.frame(e.frame).unwrap().index == 0 {
            continue;
        }
        // previous_images holds the frame before, as WoodScape has it.
        let layout = Layout::new(root);
        assert_eq!(
            std::fs::read(layout.path(FileKind::Previous, e.frame, e.camera)).unwrap(),
            std::fs::read(layout.path(FileKind::Rgb, e.frame - 1, e.camera)).unwrap(),
            "{}: the previous image is not frame t − 1",
            e.name
        );
        let s = ds.load(e, &LoadOptions::default()).unwrap();
        let before = ds
            .load(
                ds.entry(&image_name(e.frame - 1, e.camera)).unwrap(),
                &LoadOptions::default(),
            )
            .unwrap();
        let (d, classes, src) = (
            s.distance.as_ref().unwrap(),
            s.semantics.as_ref().unwrap(),
            s.previous.as_ref().unwrap(),
        );
        let d_before = before.distance.as_ref().unwrap();
        let motion = s
            .ego
            .as_ref()
            .unwrap()
            .previous
            .as_ref()
            .unwrap()
            .camera_to_neighbour
            .unwrap();
        let cam = &s.calibration.camera;
        let (w, h) = (d.width, d.height);
        for v in 1..h - 1 {
            for u in 1..w - 1 {
                let i = (v * w + u) as usize;
                let class = classes.data[i];
                if !d.valid[i] || !(1..=3).contains(&class) || d.distance[i] > 10.0 {
                    continue;
                }
                let interior = (-1i32..=1).all(|dy| {
                    (-1i32..=1).all(|dx| {
                        let j = ((v as i32 + dy) as u32 * w + (u as i32 + dx) as u32) as usize;
                        d.valid[j] && classes.data[j] == class
                    })
                });
                if !interior {
                    continue;
                }
                let ray = cam.unproject(DVec2::new(u as f64, v as f64)).unwrap();
                let p = motion.transform_point(ray * d.distance[i] as f64);
                let Some(px) = cam.project(p) else { continue };
                if !(px.x >= 1.0 && px.y >= 1.0 && px.x <= (w - 2) as f64 && px.y <= (h - 2) as f64) {
                    continue;
                }
                let j = (px.y.round() as u32 * w + px.x.round() as u32) as usize;
                let seen =
                    d_before.valid[j] && (d_before.distance[j] as f64 - p.length()).abs() <= 0.02 * p.length() + 0.05;
                if !seen {
                    continue;
                }
                let target = s.image.pixel(u, v).map(f64::from);
                let sampled = bilinear(src, px.x, px.y);
                let same_pixel = src.pixel(u, v).map(f64::from);
                let err = |c: [f64; 3]| (0..3).map(|k| (c[k] - target[k]).abs()).sum::<f64>() / 3.0;
                warped.push(err(sampled));
                unwarped.push(err(same_pixel));
            }
        }
    }
    let n = warped.len();
    let (median, p90) = (percentile(&mut warped, 0.5), percentile(&mut warped, 0.9));
    let (median_still, p90_still) = (percentile(&mut unwarped, 0.5), percentile(&mut unwarped, 0.9));
    eprintln!(
        "{n} static pixels: warped error median {median:.2}, p90 {p90:.2} (8-bit levels); without the warp median {median_still:.2}, p90 {p90_still:.2}"
    );
    assert!(n > 20_000, "only {n} static pixels checked");
    assert!(
        median <= 2.0 && p90 <= 6.0,
        "warped error median {median:.2}, p90 {p90:.2} levels"
    );
    assert!(
        p90 < 0.5 * p90_still,
        "the warp ({p90:.2}) does not beat no warp ({p90_still:.2}): are the ego poses wrong?"
    );
}

/// Determinism and sharding: the same config rendered again, as two shards into one folder,
/// gives exactly the files of the first run.
#[test]
fn two_runs_and_two_shards_give_the_same_bytes() {
    let a = tiny();
    let b = scratch("sharded");
    let config = GenerateConfig::preset(Preset::Tiny);
    let mut frames = 0;
    for index in 0..2 {
        let options = GenerateOptions {
            shard: Shard { index, count: 2 },
            ..GenerateOptions::new(b.path())
        };
        let report = generate(&config, &options).unwrap();
        assert_eq!(report.skipped, 0);
        frames += report.rendered;
    }
    assert_eq!(frames, 9);
    assert_same_files(a, b.path());
}

/// A damaged dataset: inspect and the reader name each broken file and its problem; generate,
/// run again, repairs exactly those frames (and removes a killed run's temporary file), ending
/// with the bytes of a clean run.
#[test]
fn damaged_files_are_named_and_a_rerun_repairs_them() {
    let clean = tiny();
    let dir = scratch("damaged");
    let root = dir.path();
    copy_dataset(clean, root);
    let layout = Layout::new(root);
    let png = layout.path(FileKind::Rgb, 1, CameraName::FV);
    let bytes = std::fs::read(&png).unwrap();
    std::fs::write(&png, &bytes[..bytes.len() / 2]).unwrap();
    let exr = layout.path(FileKind::Distance, 2, CameraName::MVL);
    std::fs::write(&exr, b"not an exr at all").unwrap();
    let calibration = layout.path(FileKind::Calibration, 4, CameraName::RV);
    std::fs::remove_file(&calibration).unwrap();
    let vehicle = layout.path(FileKind::VehicleData, 5, CameraName::MVR);
    std::fs::write(&vehicle, b"{\"timestamp\": 12, ").unwrap();
    let temp = layout.folder(FileKind::Rgb).join(".00007_FV.png.otherhost-4242-0.tmp");
    std::fs::write(&temp, b"half a file").unwrap();

    let report = validate(root);
    let problems = report.problems.join("\n");
    for (path, problem) in [
        (&png, "not a readable PNG"),
        (&exr, "not a readable OpenEXR file"),
        (&calibration, "missing"),
        (&vehicle, "not valid JSON"),
        (&temp, "temporary file of an interrupted run"),
    ] {
        let named = report
            .problems
            .iter()
            .any(|p| p.starts_with(&path.display().to_string()) && p.contains(problem));
        assert!(
            named,
            "inspect does not name {} with `{problem}`:\n{problems}",
            path.display()
        );
    }

    let ds = Dataset::open(root).unwrap();
    for (name, path, problem) in [
        ("00001_FV", &png, "not a readable PNG"),
        ("00002_MVL", &exr, "not a readable OpenEXR file"),
        ("00004_RV", &calibration, "cannot read"),
        ("00005_MVR", &vehicle, "not valid JSON"),
    ] {
        let e = ds
            .load(ds.entry(name).unwrap(), &LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(&path.display().to_string()) && e.contains(problem),
            "{name}: {e}"
        );
    }

    let report = generate(&GenerateConfig::preset(Preset::Tiny), &GenerateOptions::new(root)).unwrap();
    assert_eq!(
        (report.rendered, report.skipped, report.removed_temp_files),
        (4, 5, 1),
        "{report:?}"
    );
    // generate names what it found broken before it rewrites it (the missing calibration is
    // merely absent, as after a killed run, so it is not reported as damaged).
    for (path, problem) in [
        (&png, "not a readable PNG"),
        (&exr, "not a readable OpenEXR file"),
        (&vehicle, "not valid JSON"),
    ] {
        let named = report
            .damaged
            .iter()
            .any(|p| p.starts_with(&path.display().to_string()) && p.contains(problem));
        assert!(named, "generate does not name {}: {:?}", path.display(), report.damaged);
    }
    assert_same_files(clean, root);

    // A damaged manifest: inspect and the reader name it; generate refuses another dataset's folder.
    std::fs::write(layout.manifest(), b"{\"format\": ").unwrap();
    let report = validate(root);
    assert!(
        report.problems[0].starts_with(&layout.manifest().display().to_string()),
        "{:?}",
        report.problems
    );
    let e = Dataset::open(root).err().unwrap().to_string();
    assert!(e.contains("manifest.json") && e.contains("not a valid manifest"), "{e}");
    let other = GenerateConfig::load(
        Preset::Tiny,
        None,
        &Overrides {
            seed: Some(7),
            ..Default::default()
        },
    )
    .unwrap();
    let e = generate(&other, &GenerateOptions::new(root)).unwrap_err().to_string();
    assert!(e.contains("manifest is damaged"), "{e}");
}

/// The own car's instance id in the vehicle data marks exactly the body: every such pixel is
/// void and within a car's length of the camera, and the body is seen by the rig.
#[test]
fn ego_body_instance_marks_the_own_car() {
    let ds = Dataset::open(tiny()).unwrap();
    let options = LoadOptions {
        neighbours: false,
        semantics: true,
        distance: true,
        instances: true,
        ..Default::default()
    };
    let mut body_pixels = 0;
    for e in ds.select(&Filter::default()) {
        let s = ds.load(e, &options).unwrap();
        let id = s
            .ego
            .as_ref()
            .and_then(|g| g.body_instance)
            .expect("svdist writes the body's id");
        let (instances, classes, distance) = (s.instances.unwrap(), s.semantics.unwrap(), s.distance.unwrap());
        for (i, &inst) in instances.data.iter().enumerate() {
            if inst == id {
                body_pixels += 1;
                assert_eq!(classes.data[i], 0, "{}: the body is void", e.name);
                assert!(
                    distance.valid[i] && distance.distance[i] < 5.0,
                    "{}: body pixel {i} at {} m",
                    e.name,
                    distance.distance[i]
                );
            }
        }
    }
    assert!(body_pixels > 1000, "the rig sees its own car: {body_pixels} pixels");
}

/// FNV-1a, 64 bits: a digest that stays the same across Rust versions (std's hasher may not).
fn fnv(hash: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *hash = (*hash ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// A digest of a dataset's decoded ground truth, image by image: class, instance, distance (bits)
/// and validity. File bytes may change with the encoding; these may not.
fn ground_truth_digest(root: &std::path::Path) -> u64 {
    let data = Dataset::open(root).unwrap();
    let options = LoadOptions {
        semantics: true,
        distance: true,
        instances: true,
        ..Default::default()
    };
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for entry in data.entries() {
        let s = data.load(entry, &options).unwrap();
        fnv(&mut hash, &s.semantics.unwrap().data);
        let instances = s.instances.unwrap().data;
        fnv(
            &mut hash,
            &instances.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>(),
        );
        let d = s.distance.unwrap();
        fnv(
            &mut hash,
            &d.distance
                .iter()
                .flat_map(|v| v.to_bits().to_le_bytes())
                .collect::<Vec<_>>(),
        );
        fnv(&mut hash, &d.valid.iter().map(|&v| v as u8).collect::<Vec<_>>());
    }
    hash
}

/// The tiny preset's ground truth (distance, class, instance, validity of all 36 images), as
/// lavapipe rendered it before the adaptive colour sampling, texture filtering and faster
/// encodings (commit 2cd4286): colour and file encodings may change, the ground truth may not.
/// Another adapter's floating point may differ in the last bit, so the digest is checked on
/// lavapipe (llvmpipe through Vulkan), the adapter of CPU machines and CI; llvmpipe through
/// OpenGL, which a machine without a Vulkan driver gets, gives another digest
/// (0x7b3c_d609_96fb_3003 with Mesa 22.3.6), and is not compared. `SVDIST_DIGEST_OF=DIR` prints
/// the digest of another dataset, to record a new one on purpose.
#[test]
fn ground_truth_is_what_it_was() {
    const TINY_LAVAPIPE: u64 = 0x7cb9_612b_97e4_fbc1;
    if let Ok(dir) = std::env::var("SVDIST_DIGEST_OF") {
        eprintln!(
            "ground-truth digest of {dir}: {:#018x}",
            ground_truth_digest(std::path::Path::new(&dir))
        );
    }
    let root = tiny();
    let digest = ground_truth_digest(root);
    let renderer = svdist_renderer::Renderer::new(Default::default()).unwrap().adapter();
    if !(renderer.contains("llvmpipe") && renderer.contains("Vulkan")) {
        eprintln!("adapter {renderer}: the recorded digest is lavapipe's, not compared (this one: {digest:#018x})");
        return;
    }
    assert_eq!(
        digest, TINY_LAVAPIPE,
        "the tiny preset's ground truth changed: {digest:#018x}"
    );
}
