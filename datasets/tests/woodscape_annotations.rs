//! The files WoodScape's and OmniDet's tools read, checked against WoodScape's own conventions:
//! rgbLabels as WoodScape's generator writes them (BGR JSON, `cv2.imwrite`), the distance EXR
//! as OpenCV's reader finds its channel, and the polygon, box and motion annotations parsed back
//! to the exact ground truth they came from.

mod common;

use std::path::Path;

use glam::{DQuat, DVec3, Vec3};
use svdist_camera::*;
use svdist_datasets::annotations::{self, Box2d};
use svdist_datasets::codec;
use svdist_datasets::layout::{FileKind, Layout};
use svdist_datasets::*;
use svdist_renderer::{RenderSettings, Renderer, View};
use svdist_scenes::{Mesh, Motion, Scene, SemanticClass, Texture};

/// The on-disk RGB of every class in WoodScape's rgbLabels. WoodScape's
/// `scripts/configs/semantic_mapping_9_classes.json` lists `class_colors` under
/// `"color_scheme": "BGR"`, and `scripts/parsers/segmentation/image_annotator.py` writes them with
/// `cv2.imwrite`, which takes B, G, R: the file's R, G, B are each listed triple reversed.
const WOODSCAPE_RGB_ON_DISK: [(SemanticClass, [u8; 3]); 10] = [
    (SemanticClass::Void, [0, 0, 0]),             // background, `np.full(…, (0, 0, 0))`
    (SemanticClass::Road, [255, 0, 255]),         // listed [255, 0, 255]
    (SemanticClass::Lanemarks, [0, 0, 255]),      // listed [255, 0, 0]
    (SemanticClass::Curb, [0, 255, 0]),           // listed [0, 255, 0]
    (SemanticClass::Person, [255, 0, 0]),         // listed [0, 0, 255]
    (SemanticClass::Rider, [255, 255, 255]),      // listed [255, 255, 255]
    (SemanticClass::Vehicles, [0, 255, 255]),     // listed [255, 255, 0]
    (SemanticClass::Bicycle, [255, 255, 0]),      // listed [0, 255, 255]
    (SemanticClass::Motorcycle, [255, 128, 128]), // listed [128, 128, 255]
    (SemanticClass::TrafficSign, [128, 128, 0]),  // listed [0, 128, 128]
];

#[test]
fn rgb_labels_have_woodscapes_on_disk_colours() {
    let ids: Vec<u8> = WOODSCAPE_RGB_ON_DISK.iter().map(|(c, _)| c.id()).collect();
    let png = codec::encode_rgb_png(ids.len() as u32, 1, &codec::rgb_labels(&ids));
    let back = codec::decode_png(&png, Path::new("x")).unwrap().into_rgb8();
    for (k, (class, want)) in WOODSCAPE_RGB_ON_DISK.iter().enumerate() {
        assert_eq!(back.get_pixel(k as u32, 0).0, *want, "{}", class.name());
    }
    // And in a generated dataset: every pixel's colour is its gtLabels class's.
    let root = common::tiny();
    let layout = Layout::new(root);
    let mut seen = std::collections::BTreeSet::new();
    for cam in CameraName::ALL {
        let read = |k| codec::decode_png(&std::fs::read(layout.path(k, 0, cam)).unwrap(), Path::new("x")).unwrap();
        let gt = read(FileKind::GtLabels).into_luma8();
        let rgb = read(FileKind::RgbLabels).into_rgb8();
        for (g, c) in gt.pixels().zip(rgb.pixels()) {
            let want = WOODSCAPE_RGB_ON_DISK[g.0[0] as usize].1;
            assert_eq!(c.0, want, "class {}", g.0[0]);
            seen.insert(g.0[0]);
        }
    }
    assert!(seen.len() >= 3, "a tiny frame shows several classes: {seen:?}");
}

/// Reads a distance EXR the way OpenCV's `ExrDecoder::readHeader` finds its data: no R, G or
/// B, so the luminance channel `Y`, here the only channel, 32-bit float.
fn read_like_opencv(bytes: &[u8]) -> (u32, u32, Vec<f32>) {
    use exr::prelude::*;
    // Decoded as the reader decodes it; what OpenCV then picks from it is checked below.
    let layer = codec::read_exr_layer(bytes, Path::new("x")).unwrap();
    let names: Vec<String> = layer.channel_data.list.iter().map(|c| c.name.to_string()).collect();
    assert_eq!(names, ["Y"], "one luminance channel, which OpenCV's imread reads");
    let y = &layer.channel_data.list[0];
    assert!(!y.quantize_linearly, "pLinear is off: the channel is data");
    assert!(
        layer
            .attributes
            .comments
            .as_ref()
            .is_some_and(|c| c.to_string().contains("metres")),
        "the header says what the channel holds"
    );
    let FlatSamples::F32(v) = &y.sample_data else {
        panic!("Y is not FLOAT (OpenCV's IMREAD_ANYDEPTH wants it float32)");
    };
    (layer.size.width() as u32, layer.size.height() as u32, v.clone())
}

#[test]
fn distance_exr_has_the_channel_opencv_reads_bit_exactly() {
    let (w, h) = (7u32, 3u32);
    let distance: Vec<f32> = (0..w * h)
        .map(|i| match i % 5 {
            0 => 0.0,
            1 => f32::from_bits(0x3f80_0001), // just above 1 m
            2 => 1e-3,
            3 => 123.456_79,
            _ => i as f32 * 0.731,
        })
        .collect();
    let valid: Vec<bool> = distance.iter().map(|&d| d != 0.0).collect();
    let exr = codec::encode_distance_exr(w, h, &distance, &valid);
    let (rw, rh, y) = read_like_opencv(&exr);
    assert_eq!((rw, rh), (w, h));
    assert_eq!(
        y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        distance.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        "bit-exact"
    );
    let back = codec::decode_distance_exr(&exr, Path::new("x")).unwrap();
    assert_eq!((back.distance, back.valid), (distance.clone(), valid.clone()));

    // A file of the old layout (`distance` float32 and `valid` half) still reads.
    use exr::prelude::*;
    let old_valid: Vec<f16> = valid
        .iter()
        .map(|&v| f16::from_f32(if v { 1.0 } else { 0.0 }))
        .collect();
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        AnyChannel::new("distance", FlatSamples::F32(distance.clone())),
        AnyChannel::new("valid", FlatSamples::F16(old_valid)),
    ]));
    let layer = Layer::new(
        (w as usize, h as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let mut old = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer).write().to_buffered(&mut old).unwrap();
    let back = codec::decode_distance_exr(old.get_ref(), Path::new("old.exr")).unwrap();
    assert_eq!((back.distance, back.valid), (distance, valid));

    // The generated dataset's files too, against the reader's distance.
    let root = common::tiny();
    let ds = Dataset::open(root).unwrap();
    let e = &ds.entries()[0];
    let s = ds.load(e, &LoadOptions::default()).unwrap();
    let d = s.distance.unwrap();
    let (_, _, y) =
        read_like_opencv(&std::fs::read(Layout::new(root).path(FileKind::Distance, e.frame, e.camera)).unwrap());
    assert_eq!(y, d.distance);
    assert!(d.valid.iter().zip(&y).all(|(&v, &x)| v == (x != 0.0)));
}

/// A road, a parked car and a car driving past, seen by one fisheye camera.
fn two_cars() -> (Scene, u16, u16) {
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::plane(80.0, 80.0),
        Texture::solid([90, 90, 90, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "road",
    );
    let parked = scene.add_object(
        Mesh::cuboid(Vec3::new(4.2, 1.8, 1.5)),
        Texture::solid([200, 40, 40, 255]),
        [1.0; 4],
        SemanticClass::Vehicles,
        Motion::Static(Pose::new(DQuat::from_rotation_z(0.3), DVec3::new(9.0, -3.0, 0.75))),
        "parked",
    );
    let driving = scene.add_object(
        Mesh::cuboid(Vec3::new(4.2, 1.8, 1.5)),
        Texture::solid([40, 40, 200, 255]),
        [1.0; 4],
        SemanticClass::Vehicles,
        Motion::ConstantVelocity {
            start: Pose::new(DQuat::IDENTITY, DVec3::new(8.0, 3.5, 0.75)),
            velocity: DVec3::new(-6.0, 0.0, 0.0),
            yaw_rate: 0.0,
        },
        "driving",
    );
    let (p, d) = (scene.instances[parked].id, scene.instances[driving].id);
    (scene, p, d)
}

fn render(scene: &Scene, t: f64) -> svdist_renderer::Frame {
    let mut r = Renderer::new(RenderSettings {
        color_samples: 1,
        ..Default::default()
    })
    .expect("a Vulkan adapter (lavapipe on CPU machines)");
    let gpu = r.upload(scene).unwrap();
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(320, 242)
        .unwrap();
    let rotation = Orientation::Angles {
        yaw_deg: 0.0,
        pitch_down_deg: 20.0,
        roll_deg: 0.0,
    }
    .rotation();
    let view = View {
        lens: &camera,
        camera_to_world: Pose::new(rotation, DVec3::new(0.0, 0.0, 1.0)),
    };
    r.render_one(&gpu, scene, t, view).unwrap()
}

#[test]
fn motion_boxes_and_polygons_are_the_exact_ground_truth() {
    let (scene, parked, driving) = two_cars();
    let t = 0.25;
    let f = render(&scene, t);
    let (w, h) = (f.width, f.height);
    let count = |id: u16| f.instance.iter().filter(|&&i| i == id).count();
    let (np, nd) = (count(parked), count(driving));
    assert!(np > 20 && nd > 20, "both cars are in view: {np} and {nd} pixels");

    // Written as the generator writes them, then read back through the reader's functions.
    let dir = common::scratch("woodscape_annotations");
    let layout = Layout::new(dir.path());
    for d in layout.folders() {
        std::fs::create_dir_all(d).unwrap();
    }
    let moving = annotations::moving_instances(&scene, t);
    assert_eq!(moving, [driving], "the scene's velocities: only the driving car moves");
    annotations::write_annotations(
        &layout,
        (0, CameraName::FV),
        (w, h),
        (&f.class, &f.instance),
        &moving,
        None,
        codec::Encoding::default(),
    )
    .unwrap();
    let path = |k| layout.path(k, 0, CameraName::FV);

    // Motion: 1 exactly on the moving car's pixels.
    let motion = codec::decode_png(&std::fs::read(path(FileKind::MotionGtLabels)).unwrap(), Path::new("m"))
        .unwrap()
        .into_luma8()
        .into_raw();
    for (k, (&m, &id)) in motion.iter().zip(&f.instance).enumerate() {
        let (v, a) = scene
            .instances
            .iter()
            .position(|i| i.id == id)
            .map_or((DVec3::ZERO, DVec3::ZERO), |i| scene.instance_velocity(i, t));
        let moves = id != 0 && (v != DVec3::ZERO || a != DVec3::ZERO);
        assert_eq!(m == 1, moves, "pixel {k}: instance {id}");
    }
    let rgb = codec::decode_png(&std::fs::read(path(FileKind::MotionRgbLabels)).unwrap(), Path::new("m"))
        .unwrap()
        .into_rgb8();
    for (p, &id) in rgb.pixels().zip(&f.instance) {
        // motion_class_mapping.json lists car as [128, 128, 128]; static pixels are black.
        assert_eq!(p.0, if id == driving { [128, 128, 128] } else { [0, 0, 0] });
    }

    // Boxes: the exact inclusive pixel extents of each visible vehicle, in WoodScape's format.
    let text = std::fs::read_to_string(path(FileKind::Boxes2d)).unwrap();
    assert!(
        text.ends_with("\r\n") && text.lines().all(|l| l.starts_with("vehicles,0,")),
        "{text}"
    );
    let boxes: Vec<Box2d> = annotations::parse_boxes(text.as_bytes(), Path::new("b")).unwrap();
    let extent = |id: u16| {
        let px: Vec<(u32, u32)> = (0..w * h)
            .filter(|&k| f.instance[k as usize] == id)
            .map(|k| (k % w, k / w))
            .collect();
        let xs = px.iter().map(|p| p.0);
        let ys = px.iter().map(|p| p.1);
        [
            xs.clone().min().unwrap(),
            ys.clone().min().unwrap(),
            xs.max().unwrap(),
            ys.max().unwrap(),
        ]
    };
    let mut want = vec![extent(parked), extent(driving)];
    if parked > driving {
        want.reverse();
    }
    let got: Vec<[u32; 4]> = boxes.iter().map(|b| [b.x_min, b.y_min, b.x_max, b.y_max]).collect();
    assert_eq!(got, want);

    // Polygons: WoodScape's rasteriser (fill in z_order) gives back the instance map. The only
    // pixels that may differ are background (id 0) enclosed by an instance; this scene has none.
    let json = std::fs::read(path(FileKind::InstancePolygons)).unwrap();
    let polygons = annotations::parse_instance_json(&json, Path::new("p")).unwrap();
    assert_eq!((polygons.width, polygons.height), (w, h));
    assert!(polygons.tags.iter().all(|t| t == "car" || t == "road_surface"));
    let back = annotations::rasterise(w, h, &polygons.regions);
    let wrong = back.iter().zip(&f.instance).filter(|(a, b)| a != b).count();
    assert_eq!(wrong, 0, "pixels the polygons fill differently from the instance map");
}

#[test]
fn a_generated_dataset_has_every_woodscape_annotation_and_they_parse_back() {
    let root = common::tiny();
    let ds = Dataset::open(root).unwrap();
    let (mut enclosed_background, mut instance_pixels, mut boxes) = (0usize, 0usize, 0usize);
    for e in ds.entries().iter().filter(|e| e.frame < 3) {
        let s = ds
            .load(
                e,
                &LoadOptions {
                    neighbours: false,
                    instances: true,
                    ..Default::default()
                },
            )
            .unwrap();
        let (ids, class) = (&s.instances.unwrap().data, &s.semantics.unwrap().data);
        let (w, h) = (s.image.width, s.image.height);
        let polygons = ds.load_polygons(e).unwrap();
        let back = annotations::rasterise(w, h, &polygons.regions);
        for (&a, &b) in back.iter().zip(ids) {
            assert!(
                a == b || b == 0,
                "{}: the polygons fill an instance pixel with {a}, not {b}",
                e.name
            );
            enclosed_background += (a != b) as usize;
            instance_pixels += (b != 0) as usize;
        }
        let got = ds.load_boxes(e).unwrap();
        let want = annotations::boxes(w, ids, class);
        let key = |b: &Box2d| (b.class_id, b.x_min, b.y_min, b.x_max, b.y_max);
        assert_eq!(
            got.iter().map(key).collect::<Vec<_>>(),
            want.iter().map(key).collect::<Vec<_>>()
        );
        boxes += got.len();
        let motion = ds.load_motion(e).unwrap();
        assert!(motion.data.iter().zip(ids).all(|(&m, &i)| m <= 1 && (m == 0 || i != 0)));
    }
    assert!(boxes > 0, "a tiny dataset has vehicles or people in view");
    eprintln!(
        "polygons: {enclosed_background} enclosed background pixels filled, of {instance_pixels} instance pixels"
    );
}
