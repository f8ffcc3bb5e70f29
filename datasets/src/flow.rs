//! Exact dense motion ground truth: optical flow t → t − 1 and t → t + 1, and scene flow
//! t → t + 1, per pixel and per camera, from the exact geometry of the frames and the scene's
//! motions (docs/datasets.md, "Motion ground truth").
//!
//! For a pixel p = (u, v) (pixel centres at whole coordinates, as the renderer's rays) with a
//! valid distance d at time t, X = d · r(p) is the surface point in the camera frame at t (r the
//! lens's exact unit ray, `Camera::unproject`). The point is carried to time t′: into the world
//! (camera → world = vehicle pose · extrinsic), with the motion of the instance the instance map
//! gives it (`pose_i(t′) · pose_i(t)⁻¹`; the static world does not move), and into the camera
//! frame at t′: X′. Its pixel p′ = project(X′).
//!
//! - **Optical flow** p′ − p, valid where p′ exists (within θ_max), lies inside the image, and the
//!   point is visible at t′: the frame rendered at t′ shows the same instance there at the same
//!   distance ([`visible`]: the inverse distance interpolated bilinearly over the four pixels
//!   around p′, or the nearest pixel's, within [`TOLERANCE_RELATIVE`] · ‖X′‖ +
//!   [`TOLERANCE_ABSOLUTE`]).
//! - **Scene flow** X′ − X for t′ = t + 1: the point's motion as the camera sees it (ego motion
//!   included), metres, in the camera axes (OpenCV: x right, y down, z forward); so that
//!   project(X + s) − p is the forward optical flow. Valid wherever the distance at t is: a point
//!   moves whether or not it is seen at t + 1.
//!
//! Files: optical flow as KITTI's 16-bit flow PNG (u, v = flow · 64 + 2¹⁵, third channel 1 where
//! valid; all three 0 where not, as KITTI's devkit writes), so flows beyond −512 … +511.98 px are
//! written invalid; scene flow as a float32 OpenEXR with channels R, G, B = x, y, z (0 where the
//! distance is invalid) and a `svdistSceneFlow` text attribute that says so.

use std::path::Path;

use glam::{DMat3, DVec2, DVec3};
use rayon::prelude::*;
use svdist_camera::{Camera, CameraName, Pose};
use svdist_scenes::{Motion, Scene};

use crate::codec::{self, Encoding};
use crate::error::{DatasetError, Result};
use crate::fs;
use crate::layout::{FileKind, Layout};
use crate::reader::{Dataset, check_size};

/// A point is visible at t′ where the rendered distance there is within this fraction of its
/// distance ‖X′‖ …
pub const TOLERANCE_RELATIVE: f64 = 0.005;
/// … plus this many metres.
pub const TOLERANCE_ABSOLUTE: f64 = 0.005;

/// KITTI's flow PNG: value = flow · SCALE + OFFSET, in 16 bits.
pub const KITTI_SCALE: f64 = 64.0;
pub const KITTI_OFFSET: f64 = 32768.0;

/// The EXR attribute that says what a scene flow file holds.
pub const SCENE_FLOW_ATTRIBUTE: &str = "svdistSceneFlow";
pub const SCENE_FLOW_DESCRIPTION: &str = "forward scene flow: R, G, B = x, y, z of X_cam(t+1) - X_cam(t) in metres, \
     each point in the camera frame of its time (OpenCV axes: x right, y down, z forward; ego motion included); \
     0 where distance/ is invalid";

/// The distance, instance and validity maps of one camera at one instant.
#[derive(Clone, Copy, Debug)]
pub struct Depth<'a> {
    pub width: u32,
    pub height: u32,
    pub distance: &'a [f32],
    pub instance: &'a [u16],
    pub valid: &'a [bool],
}

impl Depth<'_> {
    fn check(&self, what: &str) -> Result<()> {
        let n = self.width as usize * self.height as usize;
        if self.distance.len() != n || self.instance.len() != n || self.valid.len() != n {
            return Err(DatasetError::Invalid(format!(
                "flow: the {what} maps hold {}, {} and {} pixels, a {}×{} image has {n}",
                self.distance.len(),
                self.instance.len(),
                self.valid.len(),
                self.width,
                self.height
            )));
        }
        Ok(())
    }
}

#[cfg(feature = "render")]
impl<'a> From<&'a svdist_renderer::Frame> for Depth<'a> {
    fn from(f: &'a svdist_renderer::Frame) -> Depth<'a> {
        Depth {
            width: f.width,
            height: f.height,
            distance: &f.distance,
            instance: &f.instance,
            valid: &f.valid,
        }
    }
}

/// One unit ray per pixel centre, in f64 (`Camera::unproject`); zero beyond θ_max.
#[derive(Clone, Debug, PartialEq)]
pub struct Rays {
    pub width: u32,
    pub height: u32,
    pub rays: Vec<DVec3>,
}

impl Rays {
    pub fn new(camera: &Camera) -> Rays {
        let (w, h) = camera.size();
        let rays = (0..w as usize * h as usize)
            .into_par_iter()
            .map(|i| {
                let px = DVec2::new((i % w as usize) as f64, (i / w as usize) as f64);
                camera.unproject(px).unwrap_or(DVec3::ZERO)
            })
            .collect();
        Rays {
            width: w,
            height: h,
            rays,
        }
    }
}

/// A rigid map of points as a matrix and a translation.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rigid {
    rotation: DMat3,
    translation: DVec3,
}

impl Rigid {
    fn of(p: &Pose) -> Rigid {
        Rigid {
            rotation: p.rotation_matrix(),
            translation: p.translation,
        }
    }

    fn apply(&self, x: DVec3) -> DVec3 {
        self.rotation * x + self.translation
    }
}

/// What carries a point of one camera's frame at t into the same camera's frame at t′, for each
/// instance id (the id's own motion between the two times, or none for the static world).
#[derive(Clone, Debug, PartialEq)]
pub struct PointMotion {
    /// By instance id; ids beyond it, and 0, are the static world.
    by_id: Vec<Rigid>,
    world: Rigid,
}

impl PointMotion {
    /// The camera's pose (camera → world) at t and at t′, and the scene whose instances move.
    pub fn new(scene: &Scene, camera_to_world_t: Pose, camera_to_world_t2: Pose, t: f64, t2: f64) -> PointMotion {
        let world_to_camera_t2 = camera_to_world_t2.inverse();
        let world = world_to_camera_t2 * camera_to_world_t;
        let max_id = scene.instances.iter().map(|i| i.id as usize).max().unwrap_or(0);
        let mut by_id = vec![Rigid::of(&world); max_id + 1];
        for (i, inst) in scene.instances.iter().enumerate() {
            if inst.id == 0 || matches!(inst.motion, Motion::Static(_)) {
                continue;
            }
            let moved = scene.instance_pose(i, t2) * scene.instance_pose(i, t).inverse();
            by_id[inst.id as usize] = Rigid::of(&(world_to_camera_t2 * moved * camera_to_world_t));
        }
        PointMotion {
            by_id,
            world: Rigid::of(&world),
        }
    }

    /// The point `x` of the camera frame at t, on instance `id`, in the camera frame at t′.
    pub fn apply(&self, id: u16, x: DVec3) -> DVec3 {
        self.by_id.get(id as usize).unwrap_or(&self.world).apply(x)
    }
}

/// Dense optical flow of one camera, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct OpticalFlow {
    pub width: u32,
    pub height: u32,
    /// Pixels, (Δu, Δv); 0 where not valid.
    pub flow: Vec<[f32; 2]>,
    pub valid: Vec<bool>,
}

impl OpticalFlow {
    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }
}

/// Dense scene flow of one camera, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFlow {
    pub width: u32,
    pub height: u32,
    /// Metres, (x, y, z) in the camera axes; 0 where not valid.
    pub flow: Vec<[f32; 3]>,
    /// Where the distance at t is valid.
    pub valid: Vec<bool>,
}

/// Whether a point at distance `range` from the camera whose pixel at t′ is `q`, on instance
/// `id`, is what the frame `to` shows there: either the four pixels around q are valid, show
/// `id`, and the distance they give at q (the bilinear interpolation of their inverse distances,
/// exact on a plane up to the lens's ray curvature) agrees with `range`, or the nearest pixel
/// shows `id` at a distance that agrees (for the edges of instances), each within the
/// tolerance. `q` must lie
/// inside the image (`Camera::in_image`); pixels beyond its edge are clamped to it.
pub fn visible(to: &Depth, q: DVec2, id: u16, range: f64) -> bool {
    let (w, h) = (to.width as i64, to.height as i64);
    let tolerance = TOLERANCE_RELATIVE * range + TOLERANCE_ABSOLUTE;
    let at = |x: i64, y: i64| (y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize;
    let shows = |i: usize| to.valid[i] && to.instance[i] == id;
    let (x0, y0) = (q.x.floor(), q.y.floor());
    let (fx, fy) = (q.x - x0, q.y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let corners = [
        (at(x0, y0), (1.0 - fx) * (1.0 - fy)),
        (at(x0 + 1, y0), fx * (1.0 - fy)),
        (at(x0, y0 + 1), (1.0 - fx) * fy),
        (at(x0 + 1, y0 + 1), fx * fy),
    ];
    if corners.iter().all(|&(i, _)| shows(i)) {
        // The inverse distance, which is linear in the ray on a plane however grazing (the
        // distance itself is not: it grows as 1 / sin of the angle of incidence).
        let inverse: f64 = corners.iter().map(|&(i, wt)| wt / to.distance[i] as f64).sum();
        if (1.0 / inverse - range).abs() <= tolerance {
            return true;
        }
    }
    let nearest = at(q.x.round() as i64, q.y.round() as i64);
    shows(nearest) && (to.distance[nearest] as f64 - range).abs() <= tolerance
}

/// Optical flow from the frame `from` (time t) to the frame `to` (time t′) of one camera, and the
/// scene flow X′ − X; `motion` carries points from t to t′ ([`PointMotion::new`]).
pub fn compute(
    camera: &Camera,
    rays: &Rays,
    from: Depth,
    to: Depth,
    motion: &PointMotion,
) -> Result<(OpticalFlow, SceneFlow)> {
    let (w, h) = camera.size();
    from.check("t")?;
    to.check("t′")?;
    if (from.width, from.height) != (w, h) || (to.width, to.height) != (w, h) || (rays.width, rays.height) != (w, h) {
        return Err(DatasetError::Invalid(format!(
            "flow: frames of {}×{} and {}×{} and rays of {}×{} for a {w}×{h} camera",
            from.width, from.height, to.width, to.height, rays.width, rays.height
        )));
    }
    let n = w as usize * h as usize;
    let mut flow = vec![[0f32; 2]; n];
    let mut flow_valid = vec![false; n];
    let mut scene = vec![[0f32; 3]; n];
    let mut scene_valid = vec![false; n];
    flow.par_chunks_mut(w as usize)
        .zip(flow_valid.par_chunks_mut(w as usize))
        .zip(scene.par_chunks_mut(w as usize))
        .zip(scene_valid.par_chunks_mut(w as usize))
        .enumerate()
        .for_each(|(v, (((flow, flow_valid), scene), scene_valid))| {
            for u in 0..w as usize {
                let i = v * w as usize + u;
                let r = rays.rays[i];
                if !from.valid[i] || r == DVec3::ZERO {
                    continue;
                }
                let id = from.instance[i];
                let x = r * from.distance[i] as f64;
                let x2 = motion.apply(id, x);
                let s = x2 - x;
                scene[u] = [s.x as f32, s.y as f32, s.z as f32];
                scene_valid[u] = true;
                let Some(q) = camera.project(x2) else { continue };
                if camera.in_image(q) && visible(&to, q, id, x2.length()) {
                    flow[u] = [(q.x - u as f64) as f32, (q.y - v as f64) as f32];
                    flow_valid[u] = true;
                }
            }
        });
    Ok((
        OpticalFlow {
            width: w,
            height: h,
            flow,
            valid: flow_valid,
        },
        SceneFlow {
            width: w,
            height: h,
            flow: scene,
            valid: scene_valid,
        },
    ))
}

/// The 16-bit value KITTI's format stores for a flow component, or None beyond its range.
fn kitti_value(f: f32) -> Option<u16> {
    let v = (f as f64 * KITTI_SCALE + KITTI_OFFSET).round();
    (0.0..=65535.0).contains(&v).then_some(v as u16)
}

/// KITTI's 16-bit flow PNG (RGB16: u, v, valid). Flows beyond the format's range
/// (−512 … +511.98 px) are written invalid.
pub fn encode_kitti_flow_png(flow: &OpticalFlow, encoding: Encoding) -> Vec<u8> {
    let n = flow.width as usize * flow.height as usize;
    assert_eq!(flow.flow.len(), n);
    assert_eq!(flow.valid.len(), n);
    let mut bytes = Vec::with_capacity(n * 6);
    for (f, &ok) in flow.flow.iter().zip(&flow.valid) {
        let px = match (ok, kitti_value(f[0]), kitti_value(f[1])) {
            (true, Some(u), Some(v)) => [u, v, 1],
            _ => [0, 0, 0],
        };
        for c in px {
            bytes.extend_from_slice(&c.to_ne_bytes());
        }
    }
    encoding.rgb16_png(flow.width, flow.height, &bytes)
}

/// A KITTI flow PNG, decoded: flow (value − 2¹⁵) / 64 where the third channel is not 0.
pub fn decode_kitti_flow_png(bytes: &[u8], path: &Path) -> Result<OpticalFlow> {
    let img = codec::decode_png(bytes, path)?;
    if img.color() != image::ColorType::Rgb16 {
        return Err(DatasetError::corrupt(
            path,
            format!("is {:?}, a KITTI flow PNG is 16-bit RGB (Rgb16)", img.color()),
        ));
    }
    let (width, height) = (img.width(), img.height());
    let raw = img.into_rgb16().into_raw();
    let mut flow = Vec::with_capacity(raw.len() / 3);
    let mut valid = Vec::with_capacity(raw.len() / 3);
    for px in raw.chunks_exact(3) {
        let ok = px[2] != 0;
        let c = |x: u16| ((x as f64 - KITTI_OFFSET) / KITTI_SCALE) as f32;
        flow.push(if ok { [c(px[0]), c(px[1])] } else { [0.0; 2] });
        valid.push(ok);
    }
    Ok(OpticalFlow {
        width,
        height,
        flow,
        valid,
    })
}

/// The scene flow as a float32 OpenEXR: channels R, G, B = x, y, z (0 where not valid), ZIP per
/// 16 scan lines, and the [`SCENE_FLOW_ATTRIBUTE`] text.
pub fn encode_scene_flow_exr(flow: &SceneFlow, encoding: Encoding) -> Vec<u8> {
    use exr::prelude::*;
    let n = flow.width as usize * flow.height as usize;
    assert_eq!(flow.flow.len(), n);
    assert_eq!(flow.valid.len(), n);
    let channel = |c: usize| -> Vec<f32> {
        flow.flow
            .iter()
            .zip(&flow.valid)
            .map(|(f, &ok)| if ok { f[c] } else { 0.0 })
            .collect()
    };
    // R, G, B: OpenCV, imageio and Blender read these as a 3-channel float image; the names
    // also mark the samples non-linear for lossy codecs (pLinear = 0), which ZIP ignores.
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        AnyChannel::new("R", FlatSamples::F32(channel(0))),
        AnyChannel::new("G", FlatSamples::F32(channel(1))),
        AnyChannel::new("B", FlatSamples::F32(channel(2))),
    ]));
    let mut attributes = LayerAttributes::default();
    // One attribute only: the crate writes these from a hash map, whose order would vary.
    attributes.other.insert(
        Text::from(SCENE_FLOW_ATTRIBUTE),
        AttributeValue::Text(Text::from(SCENE_FLOW_DESCRIPTION)),
    );
    encoding.exr_layer(flow.width, flow.height, attributes, channels)
}

/// A scene flow file, decoded (the file has no validity: take the distance file's).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFlowImage {
    pub width: u32,
    pub height: u32,
    /// Metres, (x, y, z).
    pub flow: Vec<[f32; 3]>,
}

pub fn decode_scene_flow_exr(bytes: &[u8], path: &Path) -> Result<SceneFlowImage> {
    use exr::prelude::*;
    let bad = |m: String| DatasetError::corrupt(path, m);
    let layer = codec::read_exr_layer(bytes, path)?;
    let (width, height) = (layer.size.width() as u32, layer.size.height() as u32);
    let n = width as usize * height as usize;
    let mut xyz = Vec::with_capacity(3);
    for name in ["R", "G", "B"] {
        let c = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .ok_or_else(|| {
                bad(format!(
                    "OpenEXR file has no `{name}` channel (scene flow x, y, z are R, G, B)"
                ))
            })?;
        match &c.sample_data {
            FlatSamples::F32(v) if v.len() == n => xyz.push(v),
            FlatSamples::F32(v) => {
                return Err(bad(format!(
                    "channel `{name}` holds {} samples, a {width}×{height} image has {n}",
                    v.len()
                )));
            }
            _ => return Err(bad(format!("channel `{name}` is not float32"))),
        }
    }
    let flow = (0..n).map(|i| [xyz[0][i], xyz[1][i], xyz[2][i]]).collect();
    Ok(SceneFlowImage { width, height, flow })
}

/// The motion files of one image, for the reader.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionSample {
    /// t → t − 1.
    pub backward: OpticalFlow,
    /// t → t + 1.
    pub forward: OpticalFlow,
    /// t → t + 1 (valid where the sample's distance is).
    pub scene_flow: SceneFlowImage,
}

impl Dataset {
    /// Whether the dataset has motion files (written with `[outputs] flow = true`).
    pub fn has_flow(&self) -> bool {
        self.manifest.as_ref().is_some_and(|m| m.config.outputs.flow)
    }

    /// Reads an image's optical and scene flow, at the dataset's size (flow cannot be resized
    /// exactly through a fisheye lens); None where the dataset has none.
    pub fn load_flow(&self, entry: &crate::reader::Entry) -> Result<Option<MotionSample>> {
        if !self.has_flow() {
            return Ok(None);
        }
        let size = self
            .manifest
            .as_ref()
            .map(|m| (m.resolution[0], m.resolution[1]))
            .unwrap_or_default();
        let optical = |kind: FileKind| -> Result<OpticalFlow> {
            let p = self.layout.path(kind, entry.frame, entry.camera);
            let bytes = fs::read(&p)?;
            let (w, h, _) = codec::png_header(&bytes, &p)?;
            check_size(&p, (w, h), size, "the dataset's images are")?;
            decode_kitti_flow_png(&bytes, &p)
        };
        let p = self.layout.path(FileKind::SceneFlowForward, entry.frame, entry.camera);
        let bytes = fs::read(&p)?;
        check_size(&p, codec::exr_size(&bytes, &p)?, size, "the dataset's images are")?;
        Ok(Some(MotionSample {
            backward: optical(FileKind::FlowBackward)?,
            forward: optical(FileKind::FlowForward)?,
            scene_flow: decode_scene_flow_exr(&bytes, &p)?,
        }))
    }
}

/// `svdist inspect`'s checks of one image's motion files: present, decodable, of the image's
/// size; KITTI's valid channel 0 or 1 and all three channels 0 where invalid; flow valid only
/// where the distance is; scene flow finite, and 0 where the distance is invalid. Each problem
/// starts with its file. `distance_valid` is the image's distance validity where it decoded.
pub fn check_files(
    layout: &Layout,
    frame: u64,
    cam: CameraName,
    (w, h): (u32, u32),
    distance_valid: Option<&[bool]>,
) -> Vec<String> {
    let mut problems = Vec::new();
    let at = |path: &Path, problem: String| format!("{}: {problem}", path.display());
    let pixel = |i: usize| format!("pixel ({}, {})", i % w as usize, i / w as usize);
    for kind in [FileKind::FlowBackward, FileKind::FlowForward] {
        let path = layout.path(kind, frame, cam);
        let raw = fs::read(&path).and_then(|b| {
            let (fw, fh, color) = codec::png_header(&b, &path)?;
            if (fw, fh) != (w, h) {
                return Err(DatasetError::corrupt(
                    &path,
                    format!("is {fw}×{fh}, its calibration says {w}×{h}"),
                ));
            }
            if color != image::ColorType::Rgb16 {
                return Err(DatasetError::corrupt(
                    &path,
                    format!("is {color:?}, a KITTI flow PNG is 16-bit RGB (Rgb16)"),
                ));
            }
            let img = codec::decode_png(&b, &path)?;
            if (img.width(), img.height()) != (w, h) || img.color() != image::ColorType::Rgb16 {
                return Err(DatasetError::corrupt(&path, "decodes to another size or colour type"));
            }
            Ok(img.into_rgb16().into_raw())
        });
        let raw = match raw {
            Ok(r) => r,
            Err(e) => {
                problems.push(e.to_string());
                continue;
            }
        };
        for (i, px) in raw.chunks_exact(3).enumerate() {
            let problem = match px {
                [_, _, v] if *v > 1 => format!("valid channel {v} (must be 0 or 1)"),
                [u, v, 0] if (*u, *v) != (0, 0) => "an invalid pixel has a flow (KITTI writes 0, 0, 0)".to_owned(),
                [_, _, 1] if distance_valid.is_some_and(|d| !d[i]) => {
                    "flow valid where the distance is invalid".to_owned()
                }
                _ => continue,
            };
            problems.push(at(&path, format!("{}: {problem}", pixel(i))));
            break;
        }
    }
    let path = layout.path(FileKind::SceneFlowForward, frame, cam);
    let flow = fs::read(&path).and_then(|b| {
        let size = codec::exr_size(&b, &path)?;
        if size != (w, h) {
            return Err(DatasetError::corrupt(
                &path,
                format!("is {}×{}, its calibration says {w}×{h}", size.0, size.1),
            ));
        }
        decode_scene_flow_exr(&b, &path)
    });
    match flow {
        Err(e) => problems.push(e.to_string()),
        Ok(f) => {
            let bad = f.flow.iter().enumerate().find_map(|(i, s)| {
                if s.iter().any(|x| !x.is_finite()) {
                    Some((i, format!("scene flow {s:?} is not finite")))
                } else if distance_valid.is_some_and(|d| !d[i]) && s.iter().any(|&x| x != 0.0) {
                    Some((i, "scene flow where the distance is invalid (must be 0)".to_owned()))
                } else {
                    None
                }
            });
            if let Some((i, problem)) = bad {
                problems.push(at(&path, format!("{}: {problem}", pixel(i))));
            }
        }
    }
    problems
}

/// Generation: what the encoder threads need to write an image's motion files.
#[cfg(feature = "render")]
pub use generation::*;

#[cfg(feature = "render")]
mod generation {
    use std::sync::Arc;

    use svdist_camera::{Camera, CameraName, Rig};
    use svdist_renderer::Frame;
    use svdist_scenes::Scene;

    use super::*;
    use crate::fs::write_atomic;

    /// One camera's lens, rays and point motions t → t − 1 and t → t + 1.
    #[derive(Clone, Debug)]
    pub struct CameraMotion {
        pub camera: Camera,
        pub rays: Arc<Rays>,
        pub backward: PointMotion,
        pub forward: PointMotion,
    }

    /// The rig's frames at t − 1 and t + 1 and each camera's motions, for the frame at t.
    #[derive(Clone, Debug)]
    pub struct FlowJob {
        pub previous: Arc<Vec<Frame>>,
        pub next: Arc<Vec<Frame>>,
        /// In the rig's camera order.
        pub cameras: Vec<CameraMotion>,
    }

    /// Each rig camera's rays, computed once per sequence.
    pub fn rig_rays(rig: &Rig) -> Vec<Arc<Rays>> {
        rig.cameras.iter().map(|c| Arc::new(Rays::new(&c.lens))).collect()
    }

    impl FlowJob {
        /// The job for the rig's frame at `t`, with the frames rendered at `t_previous` and
        /// `t_next` (the scene's ego carries the rig).
        pub fn new(
            scene: &Scene,
            rig: &Rig,
            rays: &[Arc<Rays>],
            (t_previous, t, t_next): (f64, f64, f64),
            previous: Arc<Vec<Frame>>,
            next: Arc<Vec<Frame>>,
        ) -> FlowJob {
            let trajectory = &scene.ego.trajectory;
            let (v_prev, v, v_next) = (
                trajectory.pose_at(t_previous),
                trajectory.pose_at(t),
                trajectory.pose_at(t_next),
            );
            let cameras = rig
                .cameras
                .iter()
                .zip(rays)
                .map(|(c, rays)| CameraMotion {
                    camera: c.lens,
                    rays: rays.clone(),
                    backward: PointMotion::new(scene, v * c.extrinsic, v_prev * c.extrinsic, t, t_previous),
                    forward: PointMotion::new(scene, v * c.extrinsic, v_next * c.extrinsic, t, t_next),
                })
                .collect();
            FlowJob {
                previous,
                next,
                cameras,
            }
        }

        /// Computes and writes the motion files of camera `index` (`cam`) of frame `frame`,
        /// whose render at t is `current`.
        pub fn write(
            &self,
            layout: &Layout,
            encoding: Encoding,
            frame: u64,
            index: usize,
            cam: CameraName,
            current: &Frame,
        ) -> Result<()> {
            let missing = || DatasetError::Invalid(format!("flow: frame {frame} has no camera {index} ({cam})"));
            let c = self.cameras.get(index).ok_or_else(missing)?;
            let previous = self.previous.get(index).ok_or_else(missing)?;
            let next = self.next.get(index).ok_or_else(missing)?;
            let (backward, _) = compute(&c.camera, &c.rays, current.into(), previous.into(), &c.backward)?;
            let (forward, scene) = compute(&c.camera, &c.rays, current.into(), next.into(), &c.forward)?;
            let path = |kind| layout.path(kind, frame, cam);
            write_atomic(
                &path(FileKind::FlowBackward),
                &encode_kitti_flow_png(&backward, encoding),
            )?;
            write_atomic(&path(FileKind::FlowForward), &encode_kitti_flow_png(&forward, encoding))?;
            write_atomic(
                &path(FileKind::SceneFlowForward),
                &encode_scene_flow_exr(&scene, encoding),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_round_trip() {
        let p = Path::new("x");
        let (w, h) = (4u32, 3u32);
        let flow = OpticalFlow {
            width: w,
            height: h,
            flow: (0..12)
                .map(|i| [i as f32 * 10.3 - 50.0, 600.0 - i as f32 * 100.7])
                .collect(),
            valid: (0..12).map(|i| i % 5 != 0).collect(),
        };
        let png = encode_kitti_flow_png(&flow, Encoding::default());
        assert_eq!(
            png,
            encode_kitti_flow_png(&flow, Encoding::default()),
            "same flow, same bytes"
        );
        let back = decode_kitti_flow_png(&png, p).unwrap();
        for i in 0..12 {
            let in_range = flow.flow[i].iter().all(|&f| (-512.0..=511.98).contains(&f));
            assert_eq!(back.valid[i], flow.valid[i] && in_range, "pixel {i}");
            if back.valid[i] {
                for c in 0..2 {
                    assert!((back.flow[i][c] - flow.flow[i][c]).abs() <= 0.5 / 64.0 + 1e-6);
                }
            }
        }
        let scene = SceneFlow {
            width: w,
            height: h,
            flow: (0..12)
                .map(|i| [i as f32 * 0.1, -(i as f32), 1e-7 * i as f32])
                .collect(),
            valid: (0..12).map(|i| i != 3).collect(),
        };
        let exr = encode_scene_flow_exr(&scene, Encoding::default());
        assert_eq!(
            exr,
            encode_scene_flow_exr(&scene, Encoding::default()),
            "same flow, same bytes"
        );
        let back = decode_scene_flow_exr(&exr, p).unwrap();
        assert_eq!((back.width, back.height), (w, h));
        for i in 0..12 {
            assert_eq!(back.flow[i], if i == 3 { [0.0; 3] } else { scene.flow[i] });
        }
        assert!(decode_scene_flow_exr(&exr[..exr.len() / 2], p).is_err());
        assert!(decode_kitti_flow_png(&png[..png.len() / 2], p).is_err());
    }
}
