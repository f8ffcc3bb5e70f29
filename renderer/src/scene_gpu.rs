//! A scene's static data on the GPU: every mesh's vertices and indices, materials and textures,
//! uploaded once. Per view only the instance table (one small record per instance) is written.

use std::collections::HashMap;

use bytemuck::{Pod, Zeroable};
use glam::{DVec3, Mat4};
use svdist_camera::Pose;
use svdist_scenes::Scene;
use wgpu::util::DeviceExt;

use crate::error::RenderError;
use crate::gpu::Gpu;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct GpuVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct GpuInstance {
    pub model: [[f32; 4]; 4],
    pub base_vertex: u32,
    pub first_index: u32,
    pub triangle_count: u32,
    pub material: u32,
    pub label: u32,
    pub camera_base: u32,
    pub first_corner: u32,
    pub _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct GpuMaterial {
    pub base_color: [f32; 4],
    pub texel_offset: u32,
    pub width: u32,
    pub height: u32,
    /// Mip levels after level 0 in the texel buffer ([`crate::mip`]).
    pub levels: u32,
}

/// Where each mesh's data starts in the shared buffers.
#[derive(Clone, Copy)]
struct MeshRange {
    vertex_count: u32,
    base_vertex: u32,
    first_index: u32,
    triangle_count: u32,
    /// This mesh's entries in the scene's corner list (`first_corners`).
    first_corner: u32,
    corner_count: u32,
    /// A sphere around the mesh in its own frame (centre, radius), for culling cube faces.
    bound: (DVec3, f64),
}

pub struct GpuScene {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) adjacency: wgpu::Buffer,
    pub(crate) corners: wgpu::Buffer,
    pub(crate) materials: wgpu::Buffer,
    pub(crate) texels: wgpu::Buffer,
    pub(crate) instances: wgpu::Buffer,
    /// Which instance each per-view camera-space vertex belongs to (static).
    pub(crate) owners: wgpu::Buffer,
    /// Every instance's vertices in the frame of the view being rendered (rewritten per view).
    pub(crate) camera_positions: wgpu::Buffer,
    pub(crate) camera_vertex_count: u32,
    camera_bases: Vec<u32>,
    meshes: Vec<MeshRange>,
    instance_count: usize,
    triangle_count: usize,
}

fn storage(gpu: &Gpu, label: &str, bytes: &[u8]) -> Result<wgpu::Buffer, RenderError> {
    gpu.fits(&format!("the scene's {label}"), bytes.len() as u64)?;
    // Empty bindings are not allowed, and a binding must hold at least one element of the
    // shader's array (at most 96 bytes, an instance): an empty scene binds 256 zero bytes.
    let bytes = if bytes.is_empty() { &[0u8; 256][..] } else { bytes };
    Ok(gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    }))
}

impl GpuScene {
    pub fn new(gpu: &Gpu, scene: &Scene) -> Result<GpuScene, RenderError> {
        scene.validate().map_err(|e| RenderError::Scene(e.to_string()))?;
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut adjacency = Vec::new();
        let mut corners = Vec::new();
        let mut meshes = Vec::with_capacity(scene.meshes.len());
        for mesh in &scene.meshes {
            let first = first_corners(&mesh.indices);
            meshes.push(MeshRange {
                first_corner: corners.len() as u32,
                corner_count: first.len() as u32,
                vertex_count: mesh.positions.len() as u32,
                base_vertex: vertices.len() as u32,
                first_index: indices.len() as u32,
                triangle_count: (mesh.indices.len() / 3) as u32,
                bound: mesh.bounds().map_or((DVec3::ZERO, 0.0), |[lo, hi]| {
                    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
                    // f32 corners: a hair more than half the diagonal, so that no corner lies outside.
                    ((lo + hi) / 2.0, (hi - lo).length() / 2.0 * (1.0 + 1e-6) + 1e-6)
                }),
            });
            for i in 0..mesh.positions.len() {
                vertices.push(GpuVertex {
                    position: mesh.positions[i],
                    normal: mesh.normals.get(i).copied().unwrap_or([0.0, 0.0, 1.0]),
                    uv: mesh.uvs.get(i).copied().unwrap_or([0.0, 0.0]),
                });
            }
            indices.extend_from_slice(&mesh.indices);
            adjacency.extend(triangle_neighbours(&mesh.positions, &mesh.indices));
            corners.extend(first);
        }
        // The mip chains index every texel: a texture whose bytes do not match its size is an
        // error here, not a panic.
        for (i, tex) in scene.textures.iter().enumerate() {
            tex.validate()
                .map_err(|e| RenderError::Scene(format!("texture {i}: {e}")))?;
        }
        let mut texel_offsets = Vec::with_capacity(scene.textures.len());
        let mut texels: Vec<u8> = Vec::new();
        for tex in &scene.textures {
            texel_offsets.push((texels.len() / 4) as u32);
            texels.extend(crate::mip::chain(tex.width, tex.height, &tex.rgba8));
        }
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| {
                let tex = &scene.textures[m.texture];
                GpuMaterial {
                    base_color: m.base_color,
                    texel_offset: texel_offsets[m.texture],
                    width: tex.width,
                    height: tex.height,
                    levels: crate::mip::level_count(tex.width, tex.height),
                }
            })
            .collect();
        let limit = gpu.device.limits().max_storage_buffer_binding_size as usize;
        for (what, len) in [
            ("vertex data", vertices.len() * size_of::<GpuVertex>()),
            ("index data", indices.len() * 4),
            ("texture data", texels.len()),
            (
                "per-view vertex data",
                camera_vertex_count_estimate(scene, &meshes) * 16,
            ),
        ] {
            if len > limit {
                return Err(RenderError::Scene(format!(
                    "{what} is {len} bytes, more than this adapter's largest storage buffer ({limit} bytes)"
                )));
            }
        }
        let instance_count = scene.instances.len();
        let mut camera_bases = Vec::with_capacity(instance_count);
        let mut owners: Vec<u32> = Vec::new();
        for (i, inst) in scene.instances.iter().enumerate() {
            camera_bases.push(owners.len() as u32);
            owners.extend(std::iter::repeat_n(i as u32, meshes[inst.mesh].vertex_count as usize));
        }
        let camera_vertex_count = owners.len() as u32;
        gpu.fits("the scene's camera-space vertices", owners.len() as u64 * 16)?;
        let camera_positions = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera positions"),
            size: (owners.len().max(1) * 16) as u64,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let instances = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("instances"),
            size: (instance_count.max(1) * size_of::<GpuInstance>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(GpuScene {
            vertices: storage(gpu, "vertices", bytemuck::cast_slice(&vertices))?,
            indices: storage(gpu, "indices", bytemuck::cast_slice(&indices))?,
            adjacency: storage(gpu, "adjacency", bytemuck::cast_slice(&adjacency))?,
            corners: storage(gpu, "corners", bytemuck::cast_slice(&corners))?,
            materials: storage(gpu, "materials", bytemuck::cast_slice(&materials))?,
            texels: storage(gpu, "texels", &texels)?,
            instances,
            owners: storage(gpu, "owners", bytemuck::cast_slice(&owners))?,
            camera_positions,
            camera_vertex_count,
            camera_bases,
            meshes,
            instance_count,
            triangle_count: scene.triangle_count(),
        })
    }

    pub fn instance_count(&self) -> usize {
        self.instance_count
    }

    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    pub(crate) fn triangles_of(&self, scene: &Scene, instance: usize) -> u32 {
        self.meshes[scene.instances[instance].mesh].triangle_count
    }

    /// How many corners the visibility pass draws as points for an instance: one per vertex.
    pub(crate) fn corners_of(&self, scene: &Scene, instance: usize) -> u32 {
        self.meshes[scene.instances[instance].mesh].corner_count
    }

    /// The instance table for a camera at `camera_to_world`, at time t: every transform relative
    /// to the camera, composed in f64 so that f32 on the GPU only ever holds small numbers.
    /// Returns every instance's bounding sphere in the camera frame.
    pub(crate) fn write_instances(
        &self,
        gpu: &Gpu,
        scene: &Scene,
        t: f64,
        camera_to_world: &Pose,
    ) -> Vec<(DVec3, f64)> {
        let world_to_camera = camera_to_world.inverse();
        let bounds = (0..scene.instances.len())
            .map(|i| {
                let (centre, radius) = self.meshes[scene.instances[i].mesh].bound;
                (
                    (world_to_camera * scene.instance_pose(i, t)).transform_point(centre),
                    radius,
                )
            })
            .collect();
        let records: Vec<GpuInstance> = scene
            .instances
            .iter()
            .enumerate()
            .map(|(i, inst)| {
                let range = self.meshes[inst.mesh];
                let model = (world_to_camera * scene.instance_pose(i, t)).to_mat4();
                GpuInstance {
                    model: Mat4::from_cols_array(&model.to_cols_array().map(|x| x as f32)).to_cols_array_2d(),
                    base_vertex: range.base_vertex,
                    first_index: range.first_index,
                    triangle_count: range.triangle_count,
                    material: inst.material as u32,
                    label: inst.class.id() as u32 | (inst.id as u32) << 8,
                    camera_base: self.camera_bases[i],
                    first_corner: range.first_corner,
                    _pad: 0,
                }
            })
            .collect();
        if !records.is_empty() {
            gpu.queue
                .write_buffer(&self.instances, 0, bytemuck::cast_slice(&records));
        }
        bounds
    }
}

fn camera_vertex_count_estimate(scene: &Scene, meshes: &[MeshRange]) -> usize {
    scene
        .instances
        .iter()
        .map(|i| meshes[i.mesh].vertex_count as usize)
        .sum()
}

/// For each vertex the triangles use, the first place in the index list that names it
/// (3 · triangle + corner), in that order. The visibility pass draws each vertex once as a point, for the first
/// triangle that has it: a point per triangle corner drew every shared vertex again at the same
/// depth, where it loses the depth test to the first (`Greater`), so the texels end the same.
pub(crate) fn first_corners(indices: &[u32]) -> Vec<u32> {
    let mut seen = std::collections::HashSet::new();
    (0..indices.len() as u32 / 3 * 3)
        .filter(|&q| seen.insert(indices[q as usize]))
        .collect()
}

/// No neighbour across this edge.
pub(crate) const NO_NEIGHBOUR: u32 = u32::MAX;

/// For every triangle, the triangle across each edge (edge k is the one opposite corner k), or
/// [`NO_NEIGHBOUR`]. Corners are matched by position (welded to a millionth of the mesh's size),
/// not by index, so that seams where vertices are duplicated for UVs or normals still connect, as
/// do the copies of a UV sphere's pole that sin(π) ≠ 0 leaves apart. The resolve walks this graph
/// when a ray falls between the triangles the visibility buffer shows (grazing ground, slivers at
/// a pole).
pub(crate) fn triangle_neighbours(positions: &[[f32; 3]], indices: &[u32]) -> Vec<u32> {
    let extent = positions
        .iter()
        .flatten()
        .fold(0.0f32, |m, &x| m.max(x.abs()))
        .max(f32::MIN_POSITIVE);
    let weld = extent * 1e-6;
    let key = |i: u32| positions[i as usize].map(|x| (x / weld).round() as i64);
    // Welded corner pair → the (triangle, opposite corner) on each side.
    type Corner = [i64; 3];
    let mut edges: HashMap<(Corner, Corner), Vec<(u32, u32)>> = HashMap::new();
    for (t, tri) in indices.chunks_exact(3).enumerate() {
        // A triangle with two corners in one place (a UV sphere's pole row) has no area and
        // would make its real neighbours' edges look shared by three.
        let corners = [key(tri[0]), key(tri[1]), key(tri[2])];
        if corners[0] == corners[1] || corners[1] == corners[2] || corners[2] == corners[0] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (key(tri[(k + 1) % 3]), key(tri[(k + 2) % 3]));
            if a != b {
                edges
                    .entry(if a < b { (a, b) } else { (b, a) })
                    .or_default()
                    .push((t as u32, k as u32));
            }
        }
    }
    let mut out = vec![NO_NEIGHBOUR; indices.len() / 3 * 3];
    for sides in edges.values() {
        // Only manifold edges connect; a fin shared by three triangles is a boundary for the walk.
        if let [(t0, k0), (t1, k1)] = sides[..] {
            out[(3 * t0 + k0) as usize] = t1;
            out[(3 * t1 + k1) as usize] = t0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_vertex_is_drawn_once_at_its_first_corner() {
        // Two triangles sharing vertices 1 and 2, and a trailing index that is no triangle.
        assert_eq!(first_corners(&[0, 1, 2, 2, 1, 3, 4]), vec![0, 1, 2, 5]);
        assert!(first_corners(&[]).is_empty());
    }

    #[test]
    fn neighbours_connect_across_shared_and_duplicated_corners() {
        // Two triangles of a unit square sharing the diagonal, the second with its own copies of
        // the diagonal's corners (as a UV seam would have).
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let n = triangle_neighbours(&p, &[0, 1, 2, 4, 5, 3]);
        // Triangle 0's edge opposite corner 1 is the diagonal (2, 0); triangle 1's is opposite corner 2.
        assert_eq!(n, vec![NO_NEIGHBOUR, 1, NO_NEIGHBOUR, NO_NEIGHBOUR, NO_NEIGHBOUR, 0]);
    }
}
