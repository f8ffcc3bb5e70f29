//! The scene: everything the renderer draws at any time t, plus helpers for CPU-side checks
//! (world-space triangles, brute-force ray casting) that exact-ground-truth tests compare the GPU
//! against.

use glam::{DQuat, DVec3, Vec3};
use svdist_camera::Pose;

use crate::class::SemanticClass;
use crate::ego::{Ego, Trajectory};
use crate::error::SceneError;
use crate::hash::StableHasher;
use crate::material::{Material, Texture};
use crate::mesh::Mesh;
use crate::motion::Motion;

#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// Unique, ≥ 1; 0 is reserved for "no instance" (sky) in instance maps.
    pub id: u16,
    pub class: SemanticClass,
    /// Index into `Scene::meshes` (meshes may be shared between instances).
    pub mesh: usize,
    /// Index into `Scene::materials`.
    pub material: usize,
    pub motion: Motion,
    pub name: String,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// Unit vector from the scene towards the sun (world frame, z up).
    pub sun_direction: DVec3,
    /// Linear RGB irradiance of the sun.
    pub sun_color: [f32; 3],
    /// Linear RGB radiance of the sky seen by rays that hit nothing.
    pub sky_color: [f32; 3],
    /// Linear RGB ambient term (sky light on shaded surfaces).
    pub ambient: [f32; 3],
}

impl Default for Lighting {
    fn default() -> Self {
        let e = 45f64.to_radians();
        let a = 135f64.to_radians();
        Lighting {
            sun_direction: DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin()),
            sun_color: [2.8, 2.7, 2.5],
            sky_color: [0.45, 0.6, 0.9],
            ambient: [0.25, 0.28, 0.33],
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub instances: Vec<Instance>,
    pub ego: Ego,
    pub lighting: Lighting,
}

/// One triangle of the scene at a time, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldTriangle {
    /// Index into `Scene::instances`.
    pub instance: usize,
    /// Triangle index within the instance's mesh.
    pub triangle: usize,
    pub vertices: [DVec3; 3],
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Ray parameter; with a unit direction this is the Euclidean distance.
    pub distance: f64,
    pub instance: usize,
    pub triangle: usize,
    /// Barycentric weights of the triangle's vertices 1 and 2 (vertex 0 has 1 − u − v).
    pub barycentric: [f64; 2],
}

impl Default for Scene {
    fn default() -> Self {
        Scene::empty()
    }
}

impl Scene {
    /// No geometry, default lighting, an ego standing still at the origin without a body.
    pub fn empty() -> Scene {
        Scene {
            meshes: Vec::new(),
            materials: Vec::new(),
            textures: Vec::new(),
            instances: Vec::new(),
            ego: Ego {
                trajectory: Trajectory::stationary(Pose::IDENTITY),
                body: Ego::NO_BODY,
            },
            lighting: Lighting::default(),
        }
    }

    pub fn add_mesh(&mut self, mesh: Mesh) -> usize {
        self.meshes.push(mesh);
        self.meshes.len() - 1
    }

    pub fn add_texture(&mut self, texture: Texture) -> usize {
        self.textures.push(texture);
        self.textures.len() - 1
    }

    pub fn add_material(&mut self, material: Material) -> usize {
        self.materials.push(material);
        self.materials.len() - 1
    }

    /// The id the next instance gets.
    pub fn next_instance_id(&self) -> u32 {
        self.instances.iter().map(|i| i.id as u32).max().unwrap_or(0) + 1
    }

    /// Adds an instance with the next free id and returns its index.
    ///
    /// # Panics
    /// When all 65 535 ids are used (a programming error; the generators check their counts).
    pub fn add_instance(
        &mut self,
        class: SemanticClass,
        mesh: usize,
        material: usize,
        motion: Motion,
        name: impl Into<String>,
    ) -> usize {
        let id = u16::try_from(self.next_instance_id()).expect("more than 65535 instances");
        self.instances.push(Instance {
            id,
            class,
            mesh,
            material,
            motion,
            name: name.into(),
        });
        self.instances.len() - 1
    }

    /// Mesh, texture, material and instance in one call (analytic test scenes).
    pub fn add_object(
        &mut self,
        mesh: Mesh,
        texture: Texture,
        base_color: [f32; 4],
        class: SemanticClass,
        motion: Motion,
        name: impl Into<String>,
    ) -> usize {
        let m = self.add_mesh(mesh);
        let t = self.add_texture(texture);
        let mat = self.add_material(Material { base_color, texture: t });
        self.add_instance(class, m, mat, motion, name)
    }

    pub fn ego_body(&self) -> Option<usize> {
        (self.ego.body < self.instances.len()).then_some(self.ego.body)
    }

    pub fn instance_pose(&self, i: usize, t: f64) -> Pose {
        self.instances[i].motion.pose_at(t)
    }

    /// (linear, angular) world velocity of instance `i`'s origin at t.
    pub fn instance_velocity(&self, i: usize, t: f64) -> (DVec3, DVec3) {
        self.instances[i].motion.velocity_at(t)
    }

    pub fn triangle_count(&self) -> usize {
        self.instances
            .iter()
            .map(|i| self.meshes.get(i.mesh).map_or(0, |m| m.triangle_count()))
            .sum()
    }

    pub fn texture_bytes(&self) -> usize {
        self.textures.iter().map(|t| t.byte_len()).sum()
    }

    pub fn class_of_id(&self, id: u16) -> Option<SemanticClass> {
        self.instances.iter().find(|i| i.id == id).map(|i| i.class)
    }

    /// Every triangle of every instance at time t, in world coordinates (f64).
    pub fn world_triangles_at(&self, t: f64) -> impl Iterator<Item = WorldTriangle> + '_ {
        self.instances.iter().enumerate().flat_map(move |(ii, inst)| {
            let pose = inst.motion.pose_at(t);
            let mesh = &self.meshes[inst.mesh];
            mesh.indices
                .chunks_exact(3)
                .enumerate()
                .map(move |(ti, tri)| WorldTriangle {
                    instance: ii,
                    triangle: ti,
                    vertices: [0, 1, 2]
                        .map(|k| pose.transform_point(Vec3::from(mesh.positions[tri[k] as usize]).as_dvec3())),
                })
        })
    }

    /// World-space axis-aligned bounds of instance `i` at t (of its transformed vertices).
    pub fn instance_bounds_at(&self, i: usize, t: f64) -> Option<[DVec3; 2]> {
        let pose = self.instance_pose(i, t);
        let mesh = &self.meshes[self.instances[i].mesh];
        let mut it = mesh
            .positions
            .iter()
            .map(|p| pose.transform_point(Vec3::from(*p).as_dvec3()));
        let first = it.next()?;
        Some(it.fold([first, first], |[lo, hi], p| [lo.min(p), hi.max(p)]))
    }

    /// World-space bounds of the whole scene at t.
    pub fn bounds_at(&self, t: f64) -> Option<[DVec3; 2]> {
        (0..self.instances.len())
            .filter_map(|i| self.instance_bounds_at(i, t))
            .reduce(|[a, b], [c, d]| [a.min(c), b.max(d)])
    }

    /// The nearest surface along a ray at time t (brute force with a bounding-sphere test per
    /// instance; for tests and small scenes, not for rendering). Both faces count.
    pub fn ray_cast(&self, origin: DVec3, direction: DVec3, t: f64) -> Option<RayHit> {
        let mut best: Option<RayHit> = None;
        for (ii, inst) in self.instances.iter().enumerate() {
            let mesh = &self.meshes[inst.mesh];
            let Some([lo, hi]) = mesh.bounds() else {
                continue;
            };
            let pose = inst.motion.pose_at(t);
            // Work in the instance frame: one inverse transform per instance instead of one
            // transform per vertex.
            let inv = pose.inverse();
            let o = inv.transform_point(origin);
            let d = inv.transform_vector(direction);
            let centre = ((lo + hi) * 0.5).as_dvec3();
            let radius = ((hi - lo) * 0.5).length() as f64;
            if !ray_hits_sphere(o, d, centre, radius * 1.0001 + 1e-9) {
                continue;
            }
            for (ti, tri) in mesh.indices.chunks_exact(3).enumerate() {
                let v = [0, 1, 2].map(|k| Vec3::from(mesh.positions[tri[k] as usize]).as_dvec3());
                if let Some((dist, bu, bv)) = intersect(o, d, v)
                    && best.is_none_or(|b| dist < b.distance)
                {
                    best = Some(RayHit {
                        distance: dist,
                        instance: ii,
                        triangle: ti,
                        barycentric: [bu, bv],
                    });
                }
            }
        }
        best
    }

    /// Checks every cross-reference and invariant the renderer relies on.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |m: String| Err(SceneError::InvalidScene(m));
        for (i, m) in self.meshes.iter().enumerate() {
            if let Err(e) = m.validate() {
                return bad(format!("mesh {i}: {e}"));
            }
        }
        for (i, t) in self.textures.iter().enumerate() {
            if let Err(e) = t.validate() {
                return bad(format!("texture {i}: {e}"));
            }
        }
        for (i, m) in self.materials.iter().enumerate() {
            if m.texture >= self.textures.len() {
                return bad(format!("material {i} refers to missing texture {}", m.texture));
            }
        }
        let mut ids = std::collections::HashSet::new();
        for (i, inst) in self.instances.iter().enumerate() {
            if inst.id == 0 || !ids.insert(inst.id) {
                return bad(format!(
                    "instance {i} `{}` has id {} (0 or duplicate)",
                    inst.name, inst.id
                ));
            }
            if inst.mesh >= self.meshes.len() || inst.material >= self.materials.len() {
                return bad(format!(
                    "instance {i} `{}` refers to a missing mesh or material",
                    inst.name
                ));
            }
        }
        if self.ego.body != Ego::NO_BODY && self.ego.body >= self.instances.len() {
            return bad(format!("ego body {} is not an instance", self.ego.body));
        }
        Ok(())
    }

    /// A stable hash over all vertex data, materials, textures, instances (with their motion),
    /// the ego trajectory and the lighting: equal scenes hash equal on every machine.
    pub fn content_hash(&self) -> u64 {
        let mut h = StableHasher::default();
        h.u64(self.meshes.len() as u64);
        for m in &self.meshes {
            h.u64(m.positions.len() as u64);
            for p in &m.positions {
                h.f32s(p);
            }
            for n in &m.normals {
                h.f32s(n);
            }
            for uv in &m.uvs {
                h.f32s(uv);
            }
            h.u64(m.indices.len() as u64);
            for &i in &m.indices {
                h.u32(i);
            }
        }
        h.u64(self.materials.len() as u64);
        for m in &self.materials {
            h.f32s(&m.base_color);
            h.u64(m.texture as u64);
        }
        h.u64(self.textures.len() as u64);
        for t in &self.textures {
            h.u32(t.width);
            h.u32(t.height);
            h.bytes(&t.rgba8);
        }
        h.u64(self.instances.len() as u64);
        for i in &self.instances {
            h.u32(i.id as u32);
            h.u32(i.class.id() as u32);
            h.u64(i.mesh as u64);
            h.u64(i.material as u64);
            h.str(&i.name);
            i.motion.hash_into(&mut h);
        }
        self.ego.trajectory.hash_into(&mut h);
        h.u64(self.ego.body as u64);
        let l = &self.lighting;
        for v in l.sun_direction.to_array() {
            h.f64(v);
        }
        h.f32s(&l.sun_color);
        h.f32s(&l.sky_color);
        h.f32s(&l.ambient);
        h.finish()
    }
}

fn ray_hits_sphere(o: DVec3, d: DVec3, c: DVec3, r: f64) -> bool {
    let dd = d.length_squared();
    if dd == 0.0 {
        return false;
    }
    let oc = o - c;
    let b = oc.dot(d);
    let cc = oc.length_squared() - r * r;
    if cc <= 0.0 {
        return true;
    }
    b < 0.0 && b * b >= dd * cc
}

/// Möller–Trumbore, both faces, t > 0.
fn intersect(o: DVec3, d: DVec3, v: [DVec3; 3]) -> Option<(f64, f64, f64)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - v[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let w = d.dot(q) * inv;
    if w < 0.0 || u + w > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > 1e-12).then_some((t, u, w))
}

/// A pose from a yaw angle (radians about z) and a position.
pub fn yaw_pose(yaw: f64, translation: DVec3) -> Pose {
    Pose::new(DQuat::from_rotation_z(yaw), translation)
}
