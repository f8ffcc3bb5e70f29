//! The annotations WoodScape ships besides semantics, derived exactly from svdist's per-pixel
//! ground truth: instance polygons (`instance_annotations/*.json`), 2D boxes
//! (`box_2d_annotations/*.txt`) and motion segmentation (`motion_annotations/{gtLabels,
//! rgbLabels}/*.png`). The formats follow WoodScape's own scripts (docs/datasets.md lists what
//! was checked in which file):
//!
//! - **Polygons**: `{ "<image>.png": { "annotation": [ { "id", "group_id", "tags": [tag],
//!   "segmentation": [[x, y], …], "z_order" } ], "image_width", "image_height",
//!   "image_channels" } }`, read by `scripts/semantic_map_generator.py`
//!   (`parsers/segmentation/image_annotator.py`) and `scripts/box_2d_generator.py`
//!   (`parsers/detection/annotation_detection_parser.py`). One annotation per 4-connected region
//!   of an instance: its outer border traced through pixel centres (the points `cv2.findContours`
//!   gives, with 4-neighbour steps), so that `cv2.fillPoly`, which WoodScape's rasteriser calls with the points cast to int,
//!   fills exactly the region. Holes are painted over by what lies in them: regions are ordered
//!   by `z_order` (ascending, as `parse_annotation` sorts them) so that a region enclosed by
//!   another is painted after it. The parts of one instance share `group_id` (= `id` = the
//!   instance id), which WoodScape's detection parser merges into one object.
//! - **Boxes**: `class_name,class_id,x_min,y_min,x_max,y_max` lines (CRLF, as Python's
//!   `csv.writer` ends them), the classes and ids of `configs/box_2d_mapping_5_classes.json`,
//!   inclusive pixel extents, as `parsers/detection/helpers.py` writes and OmniDet's
//!   `WoodScapeRawDataset.get_detection_label` reads (`np.loadtxt(…, delimiter=",",
//!   usecols=(1, 2, 3, 4, 5))`).
//! - **Motion**: gtLabels 0 static, 1 moving (OmniDet's `to_tensor_motion_label` takes any value
//!   above 0 as motion); rgbLabels black where static and, where moving, the colour that
//!   `mappers/motion_class_mapping.json` gives the pixel's class, written as `cv2.imwrite` writes
//!   a listed triple (reversed, [`crate::codec::bgr_on_disk`]).

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{Value, json};
use svdist_scenes::SemanticClass;

use crate::codec::bgr_on_disk;
use crate::error::{DatasetError, Result};

/// `image_channels` of the polygon files (the RGB images are 3-channel).
pub const IMAGE_CHANNELS: u64 = 3;

/// The WoodScape (MightyAI) tag of an instance: a key of `scripts/mappers/class_names.json`
/// that maps back to the instance's class. The ego car's own body is `ego_vehicle` (void).
pub fn tag(class: SemanticClass, ego_body: bool) -> &'static str {
    match class {
        SemanticClass::Void if ego_body => "ego_vehicle",
        SemanticClass::Void => "void",
        SemanticClass::Road => "road_surface",
        SemanticClass::Lanemarks => "lane_marking",
        SemanticClass::Curb => "curb",
        SemanticClass::Person => "person",
        SemanticClass::Rider => "rider",
        SemanticClass::Vehicles => "car",
        SemanticClass::Bicycle => "bicycle",
        SemanticClass::Motorcycle => "motorcycle",
        SemanticClass::TrafficSign => "traffic_sign",
    }
}

/// The class a tag stands for (`class_names.json`'s mapping, for the tags svdist writes and
/// the other vehicle tags WoodScape uses).
pub fn class_of_tag(tag: &str) -> Option<SemanticClass> {
    Some(match tag {
        "void" | "ego_vehicle" => SemanticClass::Void,
        "road_surface" => SemanticClass::Road,
        "lane_marking" | "parking_marking" | "parking_line" | "other_ground_marking" | "zebra_crossing" => {
            SemanticClass::Lanemarks
        }
        "curb" => SemanticClass::Curb,
        "person" => SemanticClass::Person,
        "rider" => SemanticClass::Rider,
        "car" | "train/tram" | "truck" | "trailer" | "van" | "caravan" | "bus" => SemanticClass::Vehicles,
        "bicycle" => SemanticClass::Bicycle,
        "motorcycle" => SemanticClass::Motorcycle,
        "traffic_sign" => SemanticClass::TrafficSign,
        _ => return None,
    })
}

/// One 4-connected region of one instance. 4-connected, not 8: two regions of 4-connected
/// pixels cannot cross each other diagonally, so a region's polygon never takes in a pixel of
/// another region that lies outside its holes, and painting in `z_order` is exact.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Region {
    pub instance: u16,
    pub class: SemanticClass,
    /// Outer border through pixel centres, consecutive points a straight horizontal or vertical
    /// run apart; a single point for a one-pixel region.
    pub points: Vec<[i64; 2]>,
    pub z_order: i64,
}

/// What an instance-polygon file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct InstancePolygons {
    pub width: u32,
    pub height: u32,
    pub regions: Vec<Region>,
    /// Tags as written (parallel to `regions`).
    pub tags: Vec<String>,
}

/// 4-neighbour steps, clockwise on screen (y down): E, S, W, N.
const STEPS: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];

/// The 4-connected regions of an instance map, traced. `class` is the gtLabels map (an instance's class is
/// that of its pixels).
pub fn trace_regions(width: u32, height: u32, instance: &[u16], class: &[u8]) -> Vec<Region> {
    let (w, h) = (width as i64, height as i64);
    let n = instance.len();
    debug_assert_eq!(n, (width * height) as usize);
    let mut label = vec![u32::MAX; n];
    let mut regions: Vec<(Region, u64)> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n {
        let id = instance[start];
        if id == 0 || label[start] != u32::MAX {
            continue;
        }
        let k = regions.len() as u32;
        label[start] = k;
        stack.push(start);
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, -1, -1);
        while let Some(i) = stack.pop() {
            let (x, y) = ((i as i64) % w, (i as i64) / w);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            for (dx, dy) in STEPS {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w || ny >= h {
                    continue;
                }
                let j = (ny * w + nx) as usize;
                if instance[j] == id && label[j] == u32::MAX {
                    label[j] = k;
                    stack.push(j);
                }
            }
        }
        let sx = (start as i64) % w;
        let sy = (start as i64) / w;
        let inside = |x: i64, y: i64| x >= 0 && y >= 0 && x < w && y < h && label[(y * w + x) as usize] == k;
        let points = trace_border(sx, sy, inside);
        let filled = filled_count(&points, [x0, y0, x1, y1]);
        regions.push((
            Region {
                instance: id,
                class: SemanticClass::from_id(class[start]).unwrap_or_default(),
                points,
                z_order: 0,
            },
            filled,
        ));
    }
    // Enclosing regions first: a region inside another's hole fills fewer pixels than it.
    let mut order: Vec<usize> = (0..regions.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(regions[i].1), i));
    let mut out: Vec<Region> = Vec::with_capacity(regions.len());
    let mut z = vec![0i64; regions.len()];
    for (rank, &i) in order.iter().enumerate() {
        z[i] = rank as i64;
    }
    for (i, (mut r, _)) in regions.into_iter().enumerate() {
        r.z_order = z[i];
        out.push(r);
    }
    out
}

/// The outer border of the 4-connected region containing (sx, sy), its first pixel in raster
/// order, traced clockwise on screen through pixel centres (4-neighbour wall following, Jacob's
/// stopping rule), with runs of equal steps merged.
fn trace_border(sx: i64, sy: i64, inside: impl Fn(i64, i64) -> bool) -> Vec<[i64; 2]> {
    // Wall following with the outside on the left: having arrived by direction `d`, try left
    // (d − 1), straight, right, back.
    let next = |x: i64, y: i64, from: usize| {
        (0..4)
            .map(|k| (from + k) % 4)
            .find(|&d| inside(x + STEPS[d].0, y + STEPS[d].1))
    };
    let mut pts = vec![[sx, sy]];
    // The pixel west of the start and the row above are outside (raster order): from W.
    let Some(first_dir) = next(sx, sy, 2) else {
        return pts;
    };
    let (mut x, mut y, mut dir) = (sx, sy, first_dir);
    loop {
        x += STEPS[dir].0;
        y += STEPS[dir].1;
        dir = next(x, y, (dir + 3) % 4).expect("a pixel reached from a neighbour has that neighbour");
        // Back at the start about to take the first step again: closed (Jacob's rule).
        if (x, y) == (sx, sy) && dir == first_dir {
            break;
        }
        pts.push([x, y]);
    }
    simplify(pts)
}

/// Drops the points between equal steps (OpenCV's CHAIN_APPROX_SIMPLE): the polygon and the
/// lattice points on its edges stay the same.
fn simplify(pts: Vec<[i64; 2]>) -> Vec<[i64; 2]> {
    let n = pts.len();
    if n < 3 {
        return pts;
    }
    let step = |a: [i64; 2], b: [i64; 2]| [b[0] - a[0], b[1] - a[1]];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let prev = pts[(i + n - 1) % n];
        let next = pts[(i + 1) % n];
        if step(prev, pts[i]) != step(pts[i], next) {
            out.push(pts[i]);
        }
    }
    if out.is_empty() { vec![pts[0]] } else { out }
}

/// Pixels that [`fill_polygon`] fills for `points`, within the region's bounds.
fn filled_count(points: &[[i64; 2]], bounds: [i64; 4]) -> u64 {
    let mut n = 0u64;
    fill_polygon(points, bounds, |_, _| n += 1);
    n
}

/// Calls `f(x, y)` once for every pixel of `bounds` (x0, y0, x1, y1, inclusive) that
/// `cv2.fillPoly` fills for the integer polygon `points`: the lattice points on its edges and
/// those inside it by the even-odd rule.
pub fn fill_polygon(points: &[[i64; 2]], bounds: [i64; 4], mut f: impl FnMut(i64, i64)) {
    let [x0, y0, x1, y1] = bounds;
    if x1 < x0 || y1 < y0 || points.is_empty() {
        return;
    }
    let bw = (x1 - x0 + 1) as usize;
    let bh = (y1 - y0 + 1) as usize;
    let mut mark = vec![false; bw * bh];
    let set = |x: i64, y: i64, mark: &mut Vec<bool>| {
        if x >= x0 && x <= x1 && y >= y0 && y <= y1 {
            mark[(y - y0) as usize * bw + (x - x0) as usize] = true;
        }
    };
    let n = points.len();
    for i in 0..n {
        let a = points[i];
        let b = points[(i + 1) % n];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let g = gcd(dx.unsigned_abs(), dy.unsigned_abs()).max(1) as i64;
        for k in 0..=g {
            set(a[0] + dx / g * k, a[1] + dy / g * k, &mut mark);
        }
    }
    let mut xs: Vec<f64> = Vec::new();
    for y in y0..=y1 {
        xs.clear();
        for i in 0..n {
            let a = points[i];
            let b = points[(i + 1) % n];
            let (lo, hi) = if a[1] < b[1] { (a, b) } else { (b, a) };
            if lo[1] == hi[1] || y < lo[1] || y >= hi[1] {
                continue;
            }
            let t = (y - lo[1]) as f64 / (hi[1] - lo[1]) as f64;
            xs.push(lo[0] as f64 + t * (hi[0] - lo[0]) as f64);
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            let from = (pair[0].ceil() as i64).max(x0);
            let to = (pair[1].floor() as i64).min(x1);
            for x in from..=to {
                set(x, y, &mut mark);
            }
        }
    }
    for (i, &m) in mark.iter().enumerate() {
        if m {
            f(x0 + (i % bw) as i64, y0 + (i / bw) as i64);
        }
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// Rasterises polygons as WoodScape's `semantic_map_generator.py` does (sorted by `z_order`,
/// each filled over what was painted before), into an instance map (0 where nothing is).
pub fn rasterise(width: u32, height: u32, regions: &[Region]) -> Vec<u16> {
    let (w, h) = (width as i64, height as i64);
    let mut out = vec![0u16; (width * height) as usize];
    let mut order: Vec<&Region> = regions.iter().collect();
    order.sort_by_key(|r| r.z_order);
    for r in order {
        fill_polygon(&r.points, [0, 0, w - 1, h - 1], |x, y| {
            out[(y * w + x) as usize] = r.instance;
        });
    }
    out
}

/// The polygon file of one image (`image` is the RGB image's file name, the key).
pub fn encode_instance_json(
    image: &str,
    width: u32,
    height: u32,
    regions: &[Region],
    ego_body: Option<u16>,
) -> Vec<u8> {
    let annotation: Vec<Value> = regions
        .iter()
        .map(|r| {
            json!({
                "id": r.instance,
                "group_id": r.instance,
                "tags": [tag(r.class, Some(r.instance) == ego_body)],
                "segmentation": r.points,
                "z_order": r.z_order,
            })
        })
        .collect();
    let value = json!({
        image: {
            "annotation": annotation,
            "image_width": width,
            "image_height": height,
            "image_channels": IMAGE_CHANNELS,
        }
    });
    let mut out = serde_json::to_vec(&value).expect("a JSON value always serialises");
    out.push(b'\n');
    out
}

/// Parses a polygon file (svdist's or WoodScape's). Every error names the file and the field.
pub fn parse_instance_json(bytes: &[u8], path: &Path) -> Result<InstancePolygons> {
    let bad = |m: String| DatasetError::corrupt(path, m);
    let v: Value = serde_json::from_slice(bytes).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    let obj = v.as_object().ok_or_else(|| bad("must be a JSON object".into()))?;
    let (key, image) = match obj.iter().next() {
        Some(e) if obj.len() == 1 => e,
        _ => return Err(bad(format!("must hold one image, holds {}", obj.len()))),
    };
    let image = image
        .as_object()
        .ok_or_else(|| bad(format!("field `{key}`: must be an object")))?;
    let size = |field: &str| -> Result<u32> {
        image
            .get(field)
            .and_then(Value::as_u64)
            .and_then(|v| u32::try_from(v).ok())
            .filter(|&v| v > 0)
            .ok_or_else(|| bad(format!("field `{key}.{field}`: must be a positive integer")))
    };
    let (width, height) = (size("image_width")?, size("image_height")?);
    let list = image
        .get("annotation")
        .and_then(Value::as_array)
        .ok_or_else(|| bad(format!("field `{key}.annotation`: must be a list")))?;
    let mut regions = Vec::with_capacity(list.len());
    let mut tags = Vec::with_capacity(list.len());
    for (i, a) in list.iter().enumerate() {
        let field = |f: &str| format!("field `{key}.annotation[{i}].{f}`");
        let id = a
            .get("id")
            .and_then(Value::as_u64)
            .and_then(|v| u16::try_from(v).ok())
            .filter(|&v| v > 0)
            .ok_or_else(|| bad(format!("{}: must be an instance id 1–65535", field("id"))))?;
        let tag = match a.get("tags").and_then(Value::as_array).map(|t| t.as_slice()) {
            Some([Value::String(t)]) => t.clone(),
            _ => return Err(bad(format!("{}: must be a list of one string", field("tags")))),
        };
        let class = class_of_tag(&tag).unwrap_or_default();
        let z_order = a
            .get("z_order")
            .and_then(Value::as_i64)
            .ok_or_else(|| bad(format!("{}: must be an integer", field("z_order"))))?;
        let pts = a
            .get("segmentation")
            .and_then(Value::as_array)
            .filter(|p| !p.is_empty())
            .ok_or_else(|| bad(format!("{}: must be a non-empty list of [x, y]", field("segmentation"))))?;
        let mut points = Vec::with_capacity(pts.len());
        for (k, p) in pts.iter().enumerate() {
            let xy = p
                .as_array()
                .filter(|p| p.len() == 2)
                .and_then(|p| Some([p[0].as_f64()?, p[1].as_f64()?]))
                .filter(|p| p.iter().all(|c| c.is_finite() && c.abs() < 1e9))
                .ok_or_else(|| bad(format!("{}[{k}]: must be [x, y], two numbers", field("segmentation"))))?;
            // WoodScape's rasteriser casts the points to int (`astype(int)` truncates).
            points.push([xy[0].trunc() as i64, xy[1].trunc() as i64]);
        }
        regions.push(Region {
            instance: id,
            class,
            points,
            z_order,
        });
        tags.push(tag);
    }
    Ok(InstancePolygons {
        width,
        height,
        regions,
        tags,
    })
}

/// WoodScape's detection classes (`scripts/configs/box_2d_mapping_5_classes.json`, whose
/// `class_indexes` are the ids): vehicles 0, person 1, bicycle 2, traffic_light 3, traffic_sign 4.
/// Riders and motorcycles are not among them (WoodScape's generator drops them), nor is void.
pub fn detection_class(class: SemanticClass) -> Option<(&'static str, u8)> {
    match class {
        SemanticClass::Vehicles => Some(("vehicles", 0)),
        SemanticClass::Person => Some(("person", 1)),
        SemanticClass::Bicycle => Some(("bicycle", 2)),
        SemanticClass::TrafficSign => Some(("traffic_sign", 4)),
        _ => None,
    }
}

/// The five detection class names by id.
pub const DETECTION_CLASSES: [&str; 5] = ["vehicles", "person", "bicycle", "traffic_light", "traffic_sign"];

/// One 2D box: inclusive pixel extents of an instance's visible pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Box2d {
    pub class_name: String,
    pub class_id: u8,
    pub x_min: u32,
    pub y_min: u32,
    pub x_max: u32,
    pub y_max: u32,
    /// The instance it bounds (svdist's files; lines are in instance order).
    pub instance: Option<u16>,
}

/// A box per instance of a detection class that has a visible pixel, in instance-id order.
pub fn boxes(width: u32, instance: &[u16], class: &[u8]) -> Vec<Box2d> {
    let w = width as usize;
    let mut by_id: BTreeMap<u16, (u8, [u32; 4])> = BTreeMap::new();
    for (i, (&id, &c)) in instance.iter().zip(class).enumerate() {
        if id == 0 {
            continue;
        }
        let (x, y) = ((i % w) as u32, (i / w) as u32);
        let e = by_id.entry(id).or_insert((c, [x, y, x, y]));
        let b = &mut e.1;
        *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    }
    by_id
        .into_iter()
        .filter_map(|(id, (c, [x0, y0, x1, y1]))| {
            let (name, cid) = detection_class(SemanticClass::from_id(c)?)?;
            Some(Box2d {
                class_name: name.to_owned(),
                class_id: cid,
                x_min: x0,
                y_min: y0,
                x_max: x1,
                y_max: y1,
                instance: Some(id),
            })
        })
        .collect()
}

/// WoodScape's box file: `name,id,x_min,y_min,x_max,y_max`, CRLF line ends (Python's
/// `csv.writer`, which `write_to_file` in `parsers/detection/helpers.py` uses); empty when there
/// is no box.
pub fn encode_boxes(boxes: &[Box2d]) -> Vec<u8> {
    let mut out = String::new();
    for b in boxes {
        out.push_str(&format!(
            "{},{},{},{},{},{}\r\n",
            b.class_name, b.class_id, b.x_min, b.y_min, b.x_max, b.y_max
        ));
    }
    out.into_bytes()
}

/// Parses a box file (LF or CRLF; spaces after commas allowed). Errors name file, line, field.
pub fn parse_boxes(bytes: &[u8], path: &Path) -> Result<Vec<Box2d>> {
    let text = std::str::from_utf8(bytes).map_err(|_| DatasetError::corrupt(path, "not UTF-8 text"))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let bad = |m: String| DatasetError::corrupt(path, format!("line {}: {m}", n + 1));
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 6 {
            return Err(bad(format!(
                "expected 6 fields (class_name,class_id,x_min,y_min,x_max,y_max), got {}",
                f.len()
            )));
        }
        const NAMES: [&str; 6] = ["class_name", "class_id", "x_min", "y_min", "x_max", "y_max"];
        let num = |k: usize| -> Result<u32> {
            f[k].parse::<u32>().map_err(|_| {
                bad(format!(
                    "field `{}`: `{}` is not a non-negative integer",
                    NAMES[k], f[k]
                ))
            })
        };
        let class_id = num(1)?;
        let class_id = u8::try_from(class_id)
            .ok()
            .filter(|&c| (c as usize) < DETECTION_CLASSES.len())
            .ok_or_else(|| bad(format!("field `class_id`: {class_id} is not a detection class (0–4)")))?;
        if f[0] != DETECTION_CLASSES[class_id as usize] {
            return Err(bad(format!(
                "field `class_name`: `{}` is not class {class_id}'s name `{}`",
                f[0], DETECTION_CLASSES[class_id as usize]
            )));
        }
        let b = Box2d {
            class_name: f[0].to_owned(),
            class_id,
            x_min: num(2)?,
            y_min: num(3)?,
            x_max: num(4)?,
            y_max: num(5)?,
            instance: None,
        };
        if b.x_max < b.x_min || b.y_max < b.y_min {
            return Err(bad("x_max/y_max are below x_min/y_min".into()));
        }
        out.push(b);
    }
    Ok(out)
}

/// `motion_class_mapping.json`'s class names and colours (as listed, BGR like WoodScape's other
/// colour JSONs), for the classes svdist has.
pub fn motion_class(class: SemanticClass) -> (&'static str, [u8; 3]) {
    match class {
        SemanticClass::Person => ("person", [255, 255, 0]),
        SemanticClass::Rider => ("rider", [0, 0, 255]),
        SemanticClass::Bicycle => ("bicycle", [0, 255, 255]),
        SemanticClass::Motorcycle => ("motorcycle", [255, 0, 255]),
        SemanticClass::Vehicles => ("car", [128, 128, 128]),
        // Anything else that moves.
        _ => ("moveable_objects", [127, 255, 0]),
    }
}

/// Motion gtLabels value of a moving pixel (0: static).
pub const MOVING: u8 = 1;

/// Motion gtLabels: 1 where the pixel's instance moves in the world (`moving` holds their ids).
pub fn motion_labels(instance: &[u16], moving: &[u16]) -> Vec<u8> {
    instance
        .iter()
        .map(|&id| {
            if id != 0 && moving.binary_search(&id).is_ok() {
                MOVING
            } else {
                0
            }
        })
        .collect()
}

/// Motion rgbLabels from motion gtLabels and the semantic gtLabels, as on disk.
pub fn motion_rgb_labels(motion: &[u8], class: &[u8]) -> Vec<u8> {
    motion
        .iter()
        .zip(class)
        .flat_map(|(&m, &c)| {
            if m == 0 {
                [0, 0, 0]
            } else {
                bgr_on_disk(motion_class(SemanticClass::from_id(c).unwrap_or_default()).1)
            }
        })
        .collect()
}

/// The instances that move in the world at `t` (a linear or an angular velocity that is not
/// zero), sorted by id. The ego car's body is not among them: WoodScape's motion classes are the
/// other road users (`motion_class_mapping.json`), and its own car (`ego_vehicle`, void) is
/// static in its motion labels, as a hood fixed to the camera is.
pub fn moving_instances(scene: &svdist_scenes::Scene, t: f64) -> Vec<u16> {
    let mut out: Vec<u16> = (0..scene.instances.len())
        .filter(|&i| i != scene.ego.body)
        .filter(|&i| {
            let (v, w) = scene.instance_velocity(i, t);
            v != glam::DVec3::ZERO || w != glam::DVec3::ZERO
        })
        .map(|i| scene.instances[i].id)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The polygon, box and motion files of one image, encoded from its class and instance maps
/// (`image` is its name, `00012_FV`), each with its kind.
pub fn encode_files(
    image: &str,
    (w, h): (u32, u32),
    (class, instance): (&[u8], &[u16]),
    moving: &[u16],
    ego_body: Option<u16>,
    encoding: crate::codec::Encoding,
) -> Result<[(crate::layout::FileKind, Vec<u8>); 4]> {
    use crate::layout::FileKind;
    let n = (w as usize) * (h as usize);
    if class.len() != n || instance.len() != n {
        return Err(DatasetError::Invalid(format!(
            "image {image}: class and instance maps hold {} and {} pixels, a {w}×{h} image has {n}",
            class.len(),
            instance.len()
        )));
    }
    let regions = trace_regions(w, h, instance, class);
    let motion = motion_labels(instance, moving);
    Ok([
        (
            FileKind::InstancePolygons,
            encode_instance_json(&format!("{image}.png"), w, h, &regions, ego_body),
        ),
        (FileKind::Boxes2d, encode_boxes(&boxes(w, instance, class))),
        (FileKind::MotionGtLabels, encoding.gray8_png(w, h, &motion)),
        (
            FileKind::MotionRgbLabels,
            encoding.rgb_png(w, h, &motion_rgb_labels(&motion, class)),
        ),
    ])
}

/// Encodes and writes (atomically, all encoded before the first is written) the polygon, box
/// and motion files of one image from its class and instance maps.
pub fn write_annotations(
    layout: &crate::layout::Layout,
    (frame, cam): (u64, svdist_camera::CameraName),
    size: (u32, u32),
    maps: (&[u8], &[u16]),
    moving: &[u16],
    ego_body: Option<u16>,
    encoding: crate::codec::Encoding,
) -> Result<()> {
    let image = crate::layout::image_name(frame, cam);
    for (kind, bytes) in encode_files(&image, size, maps, moving, ego_body, encoding)? {
        crate::fs::write_atomic(&layout.path(kind, frame, cam), &bytes)?;
    }
    Ok(())
}

/// A PNG of the given size and colour type, or the problem (naming the file).
fn read_png(
    path: &Path,
    (w, h): (u32, u32),
    color: image::ColorType,
) -> std::result::Result<image::DynamicImage, String> {
    let bytes = crate::fs::read(path).map_err(|e| {
        if path.exists() {
            e.to_string()
        } else {
            format!("{}: missing", path.display())
        }
    })?;
    let (hw, hh, _) = crate::codec::png_header(&bytes, path).map_err(|e| e.to_string())?;
    if (hw, hh) != (w, h) {
        return Err(format!(
            "{}: is {hw}×{hh}, its calibration says {w}×{h}",
            path.display()
        ));
    }
    let img = crate::codec::decode_png(&bytes, path).map_err(|e| e.to_string())?;
    if img.color() != color || (img.width(), img.height()) != (w, h) {
        return Err(format!("{}: is {:?}, expected {color:?}", path.display(), img.color()));
    }
    Ok(img)
}

fn read_text(path: &Path) -> std::result::Result<Vec<u8>, String> {
    crate::fs::read(path).map_err(|e| {
        if path.exists() {
            e.to_string()
        } else {
            format!("{}: missing", path.display())
        }
    })
}

/// `svdist inspect`'s checks of the polygon, box and motion files of one image: present,
/// decodable, the right size, and (where the class and instance maps decoded) the polygons
/// those the instance map gives, the boxes its exact extents, the motion labels one value per
/// instance, only on instances, and the colours those of the labels. Each problem names its file.
pub fn check_files(
    layout: &crate::layout::Layout,
    frame: u64,
    cam: svdist_camera::CameraName,
    (w, h): (u32, u32),
    class: Option<&[u8]>,
    instance: Option<&[u16]>,
) -> Vec<String> {
    use crate::layout::{FileKind, image_name};
    let mut p = Vec::new();
    let path = |k| layout.path(k, frame, cam);
    let n = (w as usize) * (h as usize);
    let maps = class.zip(instance).filter(|(c, i)| c.len() == n && i.len() == n);
    let at = |f: &Path, m: String| format!("{}: {m}", f.display());

    // Polygons.
    let file = path(FileKind::InstancePolygons);
    match read_text(&file).and_then(|b| {
        parse_instance_json(&b, &file)
            .map(|j| (b, j))
            .map_err(|e| e.to_string())
    }) {
        Err(e) => p.push(e),
        Ok((_, j)) if (j.width, j.height) != (w, h) => p.push(at(
            &file,
            format!(
                "fields `image_width`, `image_height` are {}×{}, its calibration says {w}×{h}",
                j.width, j.height
            ),
        )),
        Ok((bytes, j)) => {
            if let Some((c, i)) = maps {
                let ego = crate::codec::VehicleData::parse(
                    &crate::fs::read(&path(FileKind::VehicleData)).unwrap_or_default(),
                    &path(FileKind::VehicleData),
                )
                .ok()
                .and_then(|v| v.ego_body_instance);
                let regions = trace_regions(w, h, i, c);
                let want = encode_instance_json(&format!("{}.png", image_name(frame, cam)), w, h, &regions, ego);
                if bytes != want {
                    let back = rasterise(w, h, &j.regions);
                    let bad = (0..n).find(|&k| i[k] != 0 && back[k] != i[k]);
                    p.push(at(
                        &file,
                        match bad {
                            Some(k) => format!(
                                "its polygons fill pixel ({}, {}) with instance {}, the instance map has {}",
                                k % w as usize,
                                k / w as usize,
                                back[k],
                                i[k]
                            ),
                            None => "not the polygons the generator traces from the instance map (other points, \
                                     tags or order)"
                                .to_owned(),
                        },
                    ));
                }
            }
        }
    }

    // Boxes.
    let file = path(FileKind::Boxes2d);
    match read_text(&file).and_then(|b| parse_boxes(&b, &file).map_err(|e| e.to_string())) {
        Err(e) => p.push(e),
        Ok(got) => {
            if let Some(b) = got.iter().position(|b| b.x_max >= w || b.y_max >= h) {
                p.push(at(&file, format!("line {}: the box leaves the {w}×{h} image", b + 1)));
            } else if let Some((c, i)) = maps {
                let want = boxes(w, i, c);
                let key = |b: &Box2d| (b.class_id, b.x_min, b.y_min, b.x_max, b.y_max);
                if got.len() != want.len() {
                    p.push(at(
                        &file,
                        format!(
                            "holds {} boxes, the instance map has {} visible instances of detection classes",
                            got.len(),
                            want.len()
                        ),
                    ));
                } else if let Some(k) = got.iter().zip(&want).position(|(a, b)| key(a) != key(b)) {
                    p.push(at(
                        &file,
                        format!(
                            "line {}: not the exact extent of instance {} in the instance map",
                            k + 1,
                            want[k].instance.unwrap_or(0)
                        ),
                    ));
                }
            }
        }
    }

    // Motion.
    let file = path(FileKind::MotionGtLabels);
    let motion = match read_png(&file, (w, h), image::ColorType::L8) {
        Err(e) => {
            p.push(e);
            None
        }
        Ok(img) => Some(img.into_luma8().into_raw()),
    };
    if let Some(m) = &motion {
        if let Some(k) = m.iter().position(|&v| v > MOVING) {
            p.push(at(
                &file,
                format!(
                    "pixel ({}, {}): value {} is not 0 (static) or 1 (moving)",
                    k % w as usize,
                    k / w as usize,
                    m[k]
                ),
            ));
        } else if let Some((_, i)) = maps {
            let mut of: BTreeMap<u16, u8> = BTreeMap::new();
            let bad = (0..n).find(|&k| {
                if i[k] == 0 {
                    return m[k] != 0;
                }
                *of.entry(i[k]).or_insert(m[k]) != m[k]
            });
            if let Some(k) = bad {
                p.push(at(
                    &file,
                    format!(
                        "pixel ({}, {}): motion {} disagrees with the rest of instance {} (one value per instance, 0 \
                         where there is none)",
                        k % w as usize,
                        k / w as usize,
                        m[k],
                        i[k]
                    ),
                ));
            }
        }
    }
    let file = path(FileKind::MotionRgbLabels);
    match read_png(&file, (w, h), image::ColorType::Rgb8) {
        Err(e) => p.push(e),
        Ok(img) => {
            if let (Some(m), Some((c, _))) = (&motion, maps) {
                let want = motion_rgb_labels(m, c);
                if let Some(k) = img
                    .as_bytes()
                    .chunks_exact(3)
                    .zip(want.chunks_exact(3))
                    .position(|(a, b)| a != b)
                {
                    p.push(at(
                        &file,
                        format!(
                            "colour at pixel ({}, {}) is not the motion colour of its motion gtLabels and class",
                            k % w as usize,
                            k / w as usize
                        ),
                    ));
                }
            }
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_shape(w: u32, h: u32, ids: &[u16]) {
        let class: Vec<u8> = ids.iter().map(|&i| (i % 10) as u8).collect();
        let regions = trace_regions(w, h, ids, &class);
        assert_eq!(rasterise(w, h, &regions), ids, "{w}×{h} {ids:?}");
    }

    #[test]
    fn polygons_fill_back_to_their_regions() {
        // A hole holding another instance, a diagonal bridge, a one-pixel region, thin lines.
        #[rustfmt::skip]
        let ids: Vec<u16> = vec![
            1, 1, 1, 1, 1, 0, 3,
            1, 2, 2, 2, 1, 0, 0,
            1, 2, 4, 2, 1, 5, 0,
            1, 2, 2, 2, 1, 0, 5,
            1, 1, 1, 1, 1, 5, 0,
            0, 6, 0, 6, 0, 6, 6,
            6, 0, 6, 0, 6, 0, 6,
        ];
        check_shape(7, 7, &ids);
        // Pseudo-random blobs.
        let mut s = 12345u64;
        for _ in 0..300 {
            let (w, h) = (1 + (s % 9) as u32, 1 + ((s >> 8) % 9) as u32);
            let ids: Vec<u16> = (0..w * h)
                .map(|_| {
                    s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    ((s >> 33) % 3) as u16
                })
                .collect();
            let regions = trace_regions(w, h, &ids, &vec![0; ids.len()]);
            let back = rasterise(w, h, &regions);
            // Only background (0) enclosed by a region can differ.
            for (i, (&a, &b)) in ids.iter().zip(&back).enumerate() {
                assert!(a == b || a == 0, "{w}×{h} {ids:?} pixel {i}: {a} → {b}");
            }
        }
    }

    #[test]
    fn boxes_and_json_round_trip() {
        let p = Path::new("x");
        let ids = [0u16, 7, 7, 0, 0, 9, 9, 9];
        let class = [0u8, 6, 6, 0, 0, 4, 4, 5];
        let b = boxes(4, &ids, &class);
        assert_eq!(b.len(), 2);
        let text = encode_boxes(&b);
        assert_eq!(
            std::str::from_utf8(&text).unwrap(),
            "vehicles,0,1,0,2,0\r\nperson,1,1,1,3,1\r\n"
        );
        let back = parse_boxes(&text, p).unwrap();
        assert_eq!(back.iter().map(|b| b.x_max).collect::<Vec<_>>(), [2, 3]);
        assert!(
            parse_boxes(b"car,0,1,2,3\n", p)
                .unwrap_err()
                .to_string()
                .contains("6 fields")
        );
        let regions = trace_regions(4, 2, &ids, &class);
        let json = encode_instance_json("00000_FV.png", 4, 2, &regions, None);
        let parsed = parse_instance_json(&json, p).unwrap();
        assert_eq!(parsed.regions, regions);
        assert_eq!(rasterise(4, 2, &parsed.regions), ids);
        assert!(
            parse_instance_json(b"{\"a\": {}}", p)
                .unwrap_err()
                .to_string()
                .contains("image_width")
        );
    }
}
