//! The renderer: owns the pipelines and the per-view GPU resources, and turns (scene at time t,
//! cameras) into frames. Each view is rasterised into the cube's visibility buffer, resolved
//! exactly per pixel, and read back, in that order.

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::DVec3;
use svdist_camera::{Camera, Pose, RayTable, Rig};
use svdist_scenes::Scene;
use wgpu::util::DeviceExt;

use crate::cube;
use crate::error::RenderError;
use crate::frame::{Frame, Timings};
use crate::gpu::{self, Gpu};
use crate::scene_gpu::GpuScene;
use crate::self_check;
use crate::settings::RenderSettings;

const SHARED_WGSL: &str = include_str!("shared.wgsl");
const VISIBILITY_WGSL: &str = include_str!("visibility.wgsl");
const RESOLVE_WGSL: &str = include_str!("resolve.wgsl");
const TRANSFORM_WGSL: &str = include_str!("transform.wgsl");

const FACE_UNIFORM_STRIDE: u64 = 256;
/// Cube faces: one layer each of the visibility texture, whose texels hold the fill's
/// (instance, triangle) in red and green and the edge layer's in blue and alpha.
const FACES: u32 = 6;
const WORKGROUP: u32 = 8;
/// Fill (instance, triangle) in red and green, the edge layer's in blue and alpha.
const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
const MAX_SAMPLES: u32 = 16;
/// Nearer than a micrometre or farther than a kilometre is no camera's near plane.
pub const NEAR_RANGE: std::ops::RangeInclusive<f64> = 1e-6..=1e3;
const MAX_OVERSAMPLING: f64 = 16.0;
/// Lenses whose ray tables stay on the GPU between frames (a sequence reuses its four).
const RAY_CACHE: usize = 8;

/// One camera to render: its lens and its pose in the world.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub lens: &'a Camera,
    /// Camera → world.
    pub camera_to_world: Pose,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FaceUniform {
    index: u32,
    near: f32,
    epoch: u32,
    _pad: u32,
}

/// The six faces' uniforms, each at its dynamic-offset stride.
fn face_uniforms(near: f32, epoch: u32) -> Vec<u8> {
    let mut faces = vec![0u8; 6 * FACE_UNIFORM_STRIDE as usize];
    for f in 0..6 {
        let u = FaceUniform {
            index: f as u32,
            near,
            epoch,
            _pad: 0,
        };
        let at = f * FACE_UNIFORM_STRIDE as usize;
        faces[at..at + size_of::<FaceUniform>()].copy_from_slice(bytemuck::bytes_of(&u));
    }
    faces
}

/// Views drawn between two clears of the visibility targets: the epochs 1..=MAX_EPOCH that a
/// texel's ids carry (shared.wgsl's EPOCH_SHIFT leaves 8 bits for it).
const MAX_EPOCH: u32 = 255;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    width: u32,
    height: u32,
    face_size: u32,
    face_count: u32,
    samples: u32,
    near: f32,
    epoch: u32,
    _pad: u32,
    sun_direction: [f32; 4],
    sun_color: [f32; 4],
    ambient: [f32; 4],
    sky_color: [f32; 4],
    jitter: [[f32; 4]; MAX_SAMPLES as usize],
    srgb_to_linear: [[f32; 4]; 64],
}

/// The cube faces' visibility buffer (fill and edge ids in one texel) and depth. Sized for the largest face any lens has needed
/// so far; a lens with smaller faces draws into the top-left corner through the viewport, so a
/// rig of lenses with different pitches never reallocates.
struct CubeTargets {
    capacity: u32,
    layers: Vec<wgpu::TextureView>,
    array_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
}

/// The packed per-pixel output, its staging copy and the resolve's pixel lists, sized for a
/// pixel count.
struct Outputs {
    pixels: u64,
    buffer: wgpu::Buffer,
    staging: wgpu::Buffer,
    /// Four counts, then the pixels of each list in turn (resolve.wgsl).
    lists: wgpu::Buffer,
    /// The further search's and the colour pass's indirect dispatch arguments.
    later_dispatch: wgpu::Buffer,
    /// The general pass's, counted by the main pass.
    general_dispatch: wgpu::Buffer,
    /// The slow pass's, counted by the general pass.
    slow_dispatch: wgpu::Buffer,
}

/// The resolve's pixel lists (resolve.wgsl): the further search, the slow pass, jittered colour,
/// the general pass.
const LISTS: u64 = 4;
/// Listed pixels per workgroup of the later passes (resolve.wgsl's LIST_GROUP).
const LIST_GROUP: u64 = 256;

/// Bytes of the pixel lists for a pixel count: four words of counts, then each list.
fn list_bytes(pixels: u64) -> u64 {
    4 * (4 + LISTS * pixels)
}

/// The layouts, pipelines and fixed resources of one device, made once.
struct Pipelines {
    scene_layout: wgpu::BindGroupLayout,
    resolve_layout: wgpu::BindGroupLayout,
    dispatch_layout: wgpu::BindGroupLayout,
    transform_layout: wgpu::BindGroupLayout,
    transform_pipeline: wgpu::ComputePipeline,
    /// Triangles, their edges and their corners.
    visibility_pipelines: [wgpu::RenderPipeline; 3],
    /// `cs_main`, `cs_general`, `cs_slow`, `cs_further`, `cs_color`, in the order they run.
    resolve_pipelines: [wgpu::ComputePipeline; 5],
    /// The faces' uniforms (`face_uniforms`), rewritten per view for its epoch.
    faces: wgpu::Buffer,
    face_bind_group: wgpu::BindGroup,
    params: wgpu::Buffer,
}

pub struct Renderer {
    gpu: Gpu,
    settings: RenderSettings,
    pipelines: Pipelines,
    targets: Option<CubeTargets>,
    outputs: Option<Outputs>,
    lenses: Vec<LensTables>,
    /// The epoch of the last view drawn into the visibility targets (0: none since they were
    /// cleared or made).
    epoch: u32,
}

/// What the renderer keeps per lens: its ray table on the GPU, and the cube texels the resolve
/// reads for it (`cube::read_windows`), which are all the visibility pass draws.
struct LensTables {
    lens: Camera,
    rays: wgpu::Buffer,
    windows: [Option<cube::FaceWindow>; FACES as usize],
}

fn buffer_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BufferBindingType,
    has_dynamic_offset: bool,
    min_binding_size: Option<wgpu::BufferSize>,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset,
            min_binding_size,
        },
        count: None,
    }
}

fn storage_entry(binding: u32, visibility: wgpu::ShaderStages, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        visibility,
        wgpu::BufferBindingType::Storage { read_only },
        false,
        None,
    )
}

/// Each resource bound at its index in the list, as every layout here numbers its bindings.
fn bindings<'a>(resources: impl IntoIterator<Item = wgpu::BindingResource<'a>>) -> Vec<wgpu::BindGroupEntry<'a>> {
    resources
        .into_iter()
        .zip(0..)
        .map(|(resource, binding)| wgpu::BindGroupEntry { binding, resource })
        .collect()
}

/// Halton (2, 3) points centred on the pixel: any prefix covers the pixel evenly.
fn jitter() -> [[f32; 4]; MAX_SAMPLES as usize] {
    let halton = |mut i: u32, base: u32| {
        let (mut f, mut r) = (1.0f32, 0.0f32);
        while i > 0 {
            f /= base as f32;
            r += f * (i % base) as f32;
            i /= base;
        }
        r
    };
    std::array::from_fn(|k| [halton(k as u32 + 1, 2) - 0.5, halton(k as u32 + 1, 3) - 0.5, 0.0, 0.0])
}

/// The 256 sRGB-encoded byte values in linear light (IEC 61966-2-1).
fn srgb_table() -> [[f32; 4]; 64] {
    std::array::from_fn(|i| {
        std::array::from_fn(|k| {
            let c = (4 * i + k) as f64 / 255.0;
            (if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }) as f32
        })
    })
}

impl Renderer {
    /// A renderer on the best adapter that passes the start-up self-check (`WGPU_BACKEND` may
    /// restrict the backends).
    pub fn new(settings: RenderSettings) -> Result<Renderer, RenderError> {
        Renderer::with(None, settings)
    }

    /// A renderer on an adapter of these backends only (tests run the same cases on each).
    pub fn on(backends: wgpu::Backends, settings: RenderSettings) -> Result<Renderer, RenderError> {
        Renderer::with(Some(backends), settings)
    }

    fn with(backends: Option<wgpu::Backends>, settings: RenderSettings) -> Result<Renderer, RenderError> {
        if !(1..=MAX_SAMPLES).contains(&settings.color_samples) {
            return Err(RenderError::Settings(format!(
                "color_samples must be 1..={MAX_SAMPLES}, got {}",
                settings.color_samples
            )));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(settings.oversampling) || !positive(settings.near) {
            return Err(RenderError::Settings(format!(
                "oversampling and near must be positive, got {settings:?}"
            )));
        }
        if !NEAR_RANGE.contains(&settings.near) || settings.oversampling > MAX_OVERSAMPLING {
            return Err(RenderError::Settings(format!(
                "near must be within {NEAR_RANGE:?} m and oversampling at most {MAX_OVERSAMPLING}, got {settings:?}"
            )));
        }
        let mut tried = Vec::new();
        for adapter in Gpu::adapters(backends)? {
            let name = gpu::describe(&adapter.get_info());
            let built = Gpu::open(&adapter).and_then(|gpu| Renderer::build(settings, gpu));
            let checked = built.map_err(|e| e.to_string()).and_then(|mut renderer| {
                self_check::check(&mut renderer)?;
                Ok(renderer)
            });
            match checked {
                Ok(renderer) => return Ok(renderer),
                Err(why) => tried.push((name, why)),
            }
        }
        if tried.is_empty() {
            return Err(RenderError::NoAdapter("wgpu lists none".into()));
        }
        Err(self_check::refusal(tried))
    }

    /// The pipelines and fixed resources on one device, inside error scopes so that a shader or
    /// pipeline the driver rejects is an error of this adapter's.
    fn build(settings: RenderSettings, gpu: Gpu) -> Result<Renderer, RenderError> {
        let pipelines = gpu.scoped(|| Ok(Renderer::pipelines(&gpu, &settings)))?;
        Ok(Renderer {
            gpu,
            settings,
            pipelines,
            targets: None,
            outputs: None,
            lenses: Vec::new(),
            epoch: 0,
        })
    }

    fn pipelines(gpu: &Gpu, settings: &RenderSettings) -> Pipelines {
        let device = &gpu.device;
        let both = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::COMPUTE;
        let compute = wgpu::ShaderStages::COMPUTE;
        let scene_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene"),
            entries: &[
                storage_entry(0, both, true),
                storage_entry(1, both, true),
                storage_entry(2, both, true),
                storage_entry(3, compute, true),
                storage_entry(4, compute, true),
                storage_entry(5, compute, true),
                storage_entry(6, both, true),
                storage_entry(7, wgpu::ShaderStages::VERTEX, true),
            ],
        });
        let transform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("transform"),
            entries: &[
                storage_entry(0, compute, true),
                storage_entry(1, compute, true),
                storage_entry(2, compute, true),
                storage_entry(3, compute, false),
            ],
        });
        let face_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("face"),
            entries: &[buffer_entry(
                0,
                wgpu::ShaderStages::VERTEX,
                wgpu::BufferBindingType::Uniform,
                true,
                wgpu::BufferSize::new(size_of::<FaceUniform>() as u64),
            )],
        });
        let resolve_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("resolve"),
            entries: &[
                buffer_entry(0, compute, wgpu::BufferBindingType::Uniform, false, None),
                storage_entry(1, compute, true),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: compute,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Uint,
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                storage_entry(3, compute, false),
                storage_entry(4, compute, false),
            ],
        });
        let dispatch_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("resolve dispatch"),
            entries: &[storage_entry(0, compute, false)],
        });
        let module = |label: &str, source: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(format!("{SHARED_WGSL}\n{source}").into()),
            })
        };
        let visibility_module = module("visibility", VISIBILITY_WGSL);
        let resolve_module = module("resolve", RESOLVE_WGSL);
        let transform_module = module("transform", TRANSFORM_WGSL);
        let transform_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("transform"),
            bind_group_layouts: &[Some(&transform_layout)],
            immediate_size: 0,
        });
        let transform_pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("transform"),
            layout: Some(&transform_pipeline_layout),
            module: &transform_module,
            entry_point: Some("cs_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let visibility_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("visibility"),
            bind_group_layouts: &[Some(&scene_layout), Some(&face_layout)],
            immediate_size: 0,
        });
        let visibility_pipeline = |label: &str, entry_point: &str, topology: wgpu::PrimitiveTopology, layer: usize| {
            // The fill writes red and green, the edges and corners blue and alpha.
            let id_target = Some(wgpu::ColorTargetState {
                format: VISIBILITY_FORMAT,
                blend: None,
                write_mask: [
                    wgpu::ColorWrites::RED | wgpu::ColorWrites::GREEN,
                    wgpu::ColorWrites::BLUE | wgpu::ColorWrites::ALPHA,
                ][layer],
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&visibility_layout),
                vertex: wgpu::VertexState {
                    module: &visibility_module,
                    entry_point: Some(entry_point),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: wgpu::TextureFormat::Depth32Float,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &visibility_module,
                    entry_point: Some(["fs_main", "fs_edge"][layer]),
                    compilation_options: Default::default(),
                    targets: &[id_target],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        // The fill into the fill layer, then edges and corners into the edge layer
        // (visibility.wgsl says why), one depth buffer for all three.
        let visibility_pipelines = [
            visibility_pipeline("visibility", "vs_main", wgpu::PrimitiveTopology::TriangleList, 0),
            visibility_pipeline("visibility edges", "vs_edge", wgpu::PrimitiveTopology::LineList, 1),
            visibility_pipeline("visibility corners", "vs_corner", wgpu::PrimitiveTopology::PointList, 1),
        ];
        let resolve_pipeline = |entry_point: &str, groups: &[Option<&wgpu::BindGroupLayout>]| {
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(entry_point),
                bind_group_layouts: groups,
                immediate_size: 0,
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry_point),
                layout: Some(&layout),
                module: &resolve_module,
                entry_point: Some(entry_point),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        // The main pass, then the passes over the pixels listed before them (resolve.wgsl).
        let (scene, resolve, dispatch) = (Some(&scene_layout), Some(&resolve_layout), Some(&dispatch_layout));
        let resolve_pipelines = [
            resolve_pipeline("cs_main", &[scene, resolve, None, dispatch]),
            resolve_pipeline("cs_general", &[scene, resolve, dispatch, dispatch]),
            resolve_pipeline("cs_slow", &[scene, resolve, dispatch]),
            resolve_pipeline("cs_further", &[scene, resolve]),
            resolve_pipeline("cs_color", &[scene, resolve]),
        ];
        let faces = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("faces"),
            contents: &face_uniforms(settings.near as f32, 0),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let face_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("faces"),
            layout: &face_layout,
            entries: &bindings([wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &faces,
                offset: 0,
                size: wgpu::BufferSize::new(size_of::<FaceUniform>() as u64),
            })]),
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Pipelines {
            scene_layout,
            resolve_layout,
            dispatch_layout,
            transform_layout,
            transform_pipeline,
            visibility_pipelines,
            resolve_pipelines,
            faces,
            face_bind_group,
            params,
        }
    }

    /// Refuses, before anything is drawn, a lens whose per-pixel buffers this adapter cannot
    /// bind. Callers validating a whole config ask it for every lens before writing anything.
    pub fn check_view(&self, lens: &Camera) -> Result<(), RenderError> {
        let (width, height) = lens.size();
        let pixels = width as u64 * height as u64;
        let size = format!("a {width}×{height} image");
        self.gpu.fits(&format!("the per-pixel output of {size}"), pixels * 12)?;
        self.gpu.fits(
            &format!("the ray table of {size}"),
            pixels * size_of::<[f32; 4]>() as u64,
        )?;
        self.gpu
            .fits(&format!("the resolve's pixel lists for {size}"), list_bytes(pixels))?;
        // A later pass may list every pixel, one workgroup per LIST_GROUP of them.
        let groups = pixels.div_ceil(LIST_GROUP);
        let most = self.gpu.device.limits().max_compute_workgroups_per_dimension as u64;
        if groups > most {
            return Err(RenderError::TooLarge {
                what: format!("the resolve's later passes over {size}"),
                needed: groups,
                unit: "workgroups in one dispatch",
                limit: most,
                adapter: self.gpu.describe(),
            });
        }
        Ok(())
    }

    /// The adapter in use, for logs and benchmark reports.
    pub fn adapter(&self) -> String {
        self.gpu.describe()
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Uploads a scene's static data once; render it at any time t afterwards.
    pub fn upload(&self, scene: &Scene) -> Result<GpuScene, RenderError> {
        self.gpu.scoped(|| GpuScene::new(&self.gpu, scene))
    }

    /// Renders the four cameras of a rig mounted on the scene's ego vehicle at time t.
    pub fn render_rig(
        &mut self,
        gpu_scene: &GpuScene,
        scene: &Scene,
        t: f64,
        rig: &Rig,
    ) -> Result<Vec<Frame>, RenderError> {
        let vehicle_to_world = scene.ego.trajectory.pose_at(t);
        let views: Vec<View> = rig
            .cameras
            .iter()
            .map(|c| View {
                lens: &c.lens,
                camera_to_world: vehicle_to_world * c.extrinsic,
            })
            .collect();
        self.render(gpu_scene, scene, t, &views)
    }

    /// Renders each view of the scene at time t.
    pub fn render(
        &mut self,
        gpu_scene: &GpuScene,
        scene: &Scene,
        t: f64,
        views: &[View],
    ) -> Result<Vec<Frame>, RenderError> {
        if gpu_scene.instance_count() != scene.instances.len() {
            return Err(RenderError::Scene(
                "the uploaded scene is not this scene (instance counts differ)".into(),
            ));
        }
        views
            .iter()
            .map(|view| self.render_view(gpu_scene, scene, t, view))
            .collect()
    }

    /// Renders one view of the scene at time t.
    pub fn render_one(
        &mut self,
        gpu_scene: &GpuScene,
        scene: &Scene,
        t: f64,
        view: View,
    ) -> Result<Frame, RenderError> {
        let mut frames = self.render(gpu_scene, scene, t, &[view])?;
        Ok(frames.remove(0))
    }

    fn render_view(&mut self, gpu_scene: &GpuScene, scene: &Scene, t: f64, view: &View) -> Result<Frame, RenderError> {
        self.check_view(view.lens)?;
        let scope = self.gpu.open_scope();
        let frame = self.render_view_in_scope(gpu_scene, scene, t, view);
        self.gpu.close(scope)?;
        frame
    }

    fn render_view_in_scope(
        &mut self,
        gpu_scene: &GpuScene,
        scene: &Scene,
        t: f64,
        view: &View,
    ) -> Result<Frame, RenderError> {
        let (width, height) = view.lens.size();
        let face_count = cube::face_count(view.lens);
        let face_size =
            cube::face_size(view.lens, &self.settings).min(self.gpu.device.limits().max_texture_dimension_2d);
        self.ensure_targets(face_size);
        self.ensure_outputs(width as u64 * height as u64);
        let lens_index = self.lens_tables(view.lens, face_size, face_count);
        let (epoch, clear) = self.next_epoch();
        self.gpu.queue.write_buffer(
            &self.pipelines.faces,
            0,
            &face_uniforms(self.settings.near as f32, epoch),
        );
        let device = &self.gpu.device;

        let start = Instant::now();
        let bounds = gpu_scene.write_instances(&self.gpu, scene, t, &view.camera_to_world);
        let scene_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &self.pipelines.scene_layout,
            entries: &bindings([
                gpu_scene.vertices.as_entire_binding(),
                gpu_scene.indices.as_entire_binding(),
                gpu_scene.instances.as_entire_binding(),
                gpu_scene.materials.as_entire_binding(),
                gpu_scene.texels.as_entire_binding(),
                gpu_scene.adjacency.as_entire_binding(),
                gpu_scene.camera_positions.as_entire_binding(),
                gpu_scene.corners.as_entire_binding(),
            ]),
        });
        let targets = self.targets.as_ref().expect("ensured above");
        let mut encoder = device.create_command_encoder(&Default::default());
        if gpu_scene.camera_vertex_count > 0 {
            let transform_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("transform"),
                layout: &self.pipelines.transform_layout,
                entries: &bindings([
                    gpu_scene.vertices.as_entire_binding(),
                    gpu_scene.instances.as_entire_binding(),
                    gpu_scene.owners.as_entire_binding(),
                    gpu_scene.camera_positions.as_entire_binding(),
                ]),
            });
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipelines.transform_pipeline);
            pass.set_bind_group(0, &transform_group, &[]);
            let groups = gpu_scene.camera_vertex_count.div_ceil(64);
            pass.dispatch_workgroups(groups.min(65535), groups.div_ceil(65535), 1);
        }
        let windows = self.lenses[lens_index].windows;
        for f in 0..FACES {
            // A face the lens reads nothing of is not drawn (nor read). When the epochs start
            // again every face is cleared, drawn or not: a face this lens skips may hold ids of
            // the new round's epochs from the last round, for a later lens that reads it.
            let window = if f < face_count { windows[f as usize] } else { None };
            if window.is_none() && !clear {
                continue;
            }
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("visibility"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &targets.layers[f as usize],
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        // Ids of earlier epochs read as empty, so the ids need no clear but
                        // at a new round of epochs: on lavapipe, clearing 16-byte texels took 15 ms per
                        // 1280×966 camera (a call to memcpy per texel).
                        load: if clear {
                            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                        } else {
                            wgpu::LoadOp::Load
                        },
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let Some(window) = window else {
                continue;
            };
            pass.set_viewport(0.0, 0.0, face_size as f32, face_size as f32, 0.0, 1.0);
            pass.set_scissor_rect(window.x, window.y, window.width, window.height);
            pass.set_bind_group(0, &scene_group, &[]);
            pass.set_bind_group(1, &self.pipelines.face_bind_group, &[f * FACE_UNIFORM_STRIDE as u32]);
            for (p, pipeline) in self.pipelines.visibility_pipelines.iter().enumerate() {
                pass.set_pipeline(pipeline);
                for (i, &(centre, radius)) in bounds.iter().enumerate() {
                    let triangles = gpu_scene.triangles_of(scene, i);
                    // Triangles (3 vertices each), their edges (6), their corners (one point per vertex).
                    let vertices = [3 * triangles, 6 * triangles, gpu_scene.corners_of(scene, i)][p];
                    if triangles > 0 && cube::sphere_reaches_face(f as usize, centre, radius, self.settings.near) {
                        pass.draw(0..vertices, i as u32..i as u32 + 1);
                    }
                }
            }
        }
        self.gpu.queue.submit([encoder.finish()]);
        self.gpu.wait()?;
        let raster = start.elapsed();

        let start = Instant::now();
        let camera_to_world = view.camera_to_world;
        let sun = camera_to_world
            .inverse()
            .transform_vector(scene.lighting.sun_direction.normalize_or(DVec3::Z));
        let rgb4 = |c: [f32; 3]| [c[0], c[1], c[2], 0.0];
        let params = Params {
            width,
            height,
            face_size,
            face_count,
            samples: self.settings.color_samples,
            near: self.settings.near as f32,
            epoch,
            _pad: 0,
            sun_direction: [sun.x as f32, sun.y as f32, sun.z as f32, 0.0],
            sun_color: rgb4(scene.lighting.sun_color),
            ambient: rgb4(scene.lighting.ambient),
            sky_color: rgb4(scene.lighting.sky_color),
            jitter: jitter(),
            srgb_to_linear: srgb_table(),
        };
        self.gpu
            .queue
            .write_buffer(&self.pipelines.params, 0, bytemuck::bytes_of(&params));
        let outputs = self.outputs.as_ref().expect("ensured above");
        let resolve_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("resolve"),
            layout: &self.pipelines.resolve_layout,
            entries: &bindings([
                self.pipelines.params.as_entire_binding(),
                self.lenses[lens_index].rays.as_entire_binding(),
                wgpu::BindingResource::TextureView(&targets.array_view),
                outputs.buffer.as_entire_binding(),
                outputs.lists.as_entire_binding(),
            ]),
        });
        let dispatch_group = |label: &str, buffer: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout: &self.pipelines.dispatch_layout,
                entries: &bindings([buffer.as_entire_binding()]),
            })
        };
        let later_group = dispatch_group("later dispatch", &outputs.later_dispatch);
        let general_group = dispatch_group("general dispatch", &outputs.general_dispatch);
        let slow_group = dispatch_group("slow dispatch", &outputs.slow_dispatch);
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.clear_buffer(&outputs.lists, 0, Some(16));
        let queue = &self.gpu.queue;
        queue.write_buffer(&outputs.later_dispatch, 0, bytemuck::cast_slice(&[0u32, 1, 1, 0, 1, 1]));
        queue.write_buffer(&outputs.general_dispatch, 0, bytemuck::cast_slice(&[0u32, 1, 1]));
        queue.write_buffer(&outputs.slow_dispatch, 0, bytemuck::cast_slice(&[0u32, 1, 1]));
        let [main, general, slow, further, color] = &self.pipelines.resolve_pipelines;
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(main);
            pass.set_bind_group(0, &scene_group, &[]);
            pass.set_bind_group(1, &resolve_group, &[]);
            pass.set_bind_group(3, &general_group, &[]);
            pass.dispatch_workgroups(width.div_ceil(WORKGROUP), height.div_ceil(WORKGROUP), 1);
        }
        // Each later pass runs as many workgroups as the passes before it counted (a direct
        // dispatch over every pixel cost lavapipe more than all the added work), in a pass of
        // its own: a dispatch's arguments cannot be bound for writing in the same dispatch.
        {
            // The general pass hands its walks to the slow pass.
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(general);
            pass.set_bind_group(0, &scene_group, &[]);
            pass.set_bind_group(1, &resolve_group, &[]);
            pass.set_bind_group(2, &later_group, &[]);
            pass.set_bind_group(3, &slow_group, &[]);
            pass.dispatch_workgroups_indirect(&outputs.general_dispatch, 0);
        }
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(slow);
            pass.set_bind_group(0, &scene_group, &[]);
            pass.set_bind_group(1, &resolve_group, &[]);
            pass.set_bind_group(2, &later_group, &[]);
            pass.dispatch_workgroups_indirect(&outputs.slow_dispatch, 0);
        }
        for (pipeline, offset) in [(further, 0), (color, 12)] {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &scene_group, &[]);
            pass.set_bind_group(1, &resolve_group, &[]);
            pass.dispatch_workgroups_indirect(&outputs.later_dispatch, offset);
        }
        self.gpu.queue.submit([encoder.finish()]);
        self.gpu.wait()?;
        let resolve = start.elapsed();

        let start = Instant::now();
        let bytes = width as u64 * height as u64 * 12;
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(&outputs.buffer, 0, &outputs.staging, 0, bytes);
        self.gpu.queue.submit([encoder.finish()]);
        let slice = outputs.staging.slice(..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.gpu.wait()?;
        rx.recv()
            .map_err(|e| RenderError::Gpu(e.to_string()))?
            .map_err(|e| RenderError::Gpu(format!("reading the frame back failed: {e}")))?;
        let frame = {
            let view = slice.get_mapped_range().map_err(|e| RenderError::Gpu(e.to_string()))?;
            unpack(width, height, bytemuck::cast_slice(&view))
        };
        outputs.staging.unmap();
        let readback = start.elapsed();
        Ok(Frame {
            timings: Timings {
                raster,
                resolve,
                readback,
            },
            ..frame
        })
    }

    /// The epoch of the view about to be drawn, and whether the targets must be cleared first:
    /// after MAX_EPOCH views, or when they are new.
    fn next_epoch(&mut self) -> (u32, bool) {
        self.epoch = if self.epoch >= MAX_EPOCH { 1 } else { self.epoch + 1 };
        (self.epoch, self.epoch == 1)
    }

    fn ensure_targets(&mut self, face_size: u32) {
        if self.targets.as_ref().is_some_and(|t| t.capacity >= face_size) {
            return;
        }
        // New targets hold no ids of this epoch's: the next view clears them (`next_epoch`).
        self.epoch = 0;
        let device = &self.gpu.device;
        let capacity = face_size;
        // One row more than a face needs: wgpu's OpenGL backend makes every square texture
        // with a multiple of six layers a cube-map array, which then reads back as zeros through
        // the resolve's 2-D array binding (an empty visibility buffer, every pixel sky).
        let size = wgpu::Extent3d {
            width: capacity,
            height: capacity + 1,
            depth_or_array_layers: FACES,
        };
        let visibility = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("visibility"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: VISIBILITY_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let layers = (0..FACES)
            .map(|layer| {
                visibility.create_view(&wgpu::TextureViewDescriptor {
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: layer,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let array_view = visibility.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d {
                depth_or_array_layers: 1,
                ..size
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let depth_view = depth.create_view(&Default::default());
        self.targets = Some(CubeTargets {
            capacity,
            layers,
            array_view,
            depth_view,
        });
    }

    fn ensure_outputs(&mut self, pixels: u64) {
        if self.outputs.as_ref().is_some_and(|o| o.pixels >= pixels) {
            return;
        }
        let device = &self.gpu.device;
        let size = pixels * 12;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("output"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("staging"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let lists = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pixel lists"),
            size: list_bytes(pixels),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let dispatch = |label: &str, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let later_dispatch = dispatch("later dispatch", 24);
        let general_dispatch = dispatch("general dispatch", 12);
        let slow_dispatch = dispatch("slow dispatch", 12);
        self.outputs = Some(Outputs {
            pixels,
            buffer,
            staging,
            lists,
            later_dispatch,
            general_dispatch,
            slow_dispatch,
        });
    }

    /// The lens's ray table on the GPU and the texels it reads, computed once per lens (its
    /// face size and count are the lens's, given the settings).
    fn lens_tables(&mut self, camera: &Camera, face_size: u32, face_count: u32) -> usize {
        if let Some(i) = self.lenses.iter().position(|t| t.lens == *camera) {
            return i;
        }
        let table = RayTable::new(camera);
        // The jittered colour rays, which only the colour pass casts, and only with samples > 1.
        let samples = self.settings.color_samples as usize;
        let offsets: Vec<[f32; 2]> = jitter()[..if samples > 1 { samples } else { 0 }]
            .iter()
            .map(|j| [j[0], j[1]])
            .collect();
        let windows = cube::read_windows(&table.rays, table.width, table.height, &offsets, face_size, face_count);
        let buffer = self.gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("rays"),
            contents: bytemuck::cast_slice(&table.rays),
            usage: wgpu::BufferUsages::STORAGE,
        });
        if self.lenses.len() >= RAY_CACHE {
            self.lenses.remove(0);
        }
        self.lenses.push(LensTables {
            lens: *camera,
            rays: buffer,
            windows,
        });
        self.lenses.len() - 1
    }
}

fn unpack(width: u32, height: u32, words: &[u32]) -> Frame {
    let n = (width * height) as usize;
    let mut frame = Frame {
        width,
        height,
        rgb: Vec::with_capacity(3 * n),
        distance: Vec::with_capacity(n),
        class: Vec::with_capacity(n),
        instance: Vec::with_capacity(n),
        valid: Vec::with_capacity(n),
        timings: Timings::default(),
    };
    for px in words[..3 * n].chunks_exact(3) {
        frame.distance.push(f32::from_bits(px[0]));
        frame.class.push((px[1] & 0xff) as u8);
        frame.instance.push((px[1] >> 8 & 0xffff) as u16);
        frame.valid.push(px[1] >> 24 & 1 == 1);
        frame.rgb.extend_from_slice(&px[2].to_le_bytes()[..3]);
    }
    frame
}
