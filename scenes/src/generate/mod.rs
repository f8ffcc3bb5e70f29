//! Procedural scene generation: shared building blocks (textures, materials, actors, ground,
//! markings) used by the parking-lot and street generators.

mod parking_lot;
mod street;

use std::collections::HashMap;

use glam::{DVec3, Vec2, Vec3};
use svdist_camera::Pose;

use crate::assets::{self, PersonPose, SignKind, VehicleParams, VehicleStyle};
use crate::class::SemanticClass;
use crate::config::{Rgb, SceneConfig, SceneKind};
use crate::ego::{Ego, Trajectory};
use crate::error::{Result, SceneError};
use crate::material::{Material, Texture};
use crate::mesh::Mesh;
use crate::motion::Motion;
use crate::rng::Rng;
use crate::scene::{Lighting, Scene, yaw_pose};
use crate::textures::{self, Pattern, bake};
use crate::user_assets::{Prototype, UserAssets};

/// Height of painted markings above the surface they lie on: enough to stay in front of it in
/// a depth buffer at the distances fisheye cameras resolve, too little to see.
pub const PAINT_OFFSET: f32 = 0.006;
/// The terrain under everything lies this far below z = 0 so that it never competes with the
/// ground surfaces in depth.
pub const TERRAIN_DEPTH: f32 = 0.03;

/// Generates a scene from a config and a seed. The same (config, seed) gives the same scene,
/// bit for bit, on every machine.
pub fn generate(config: &SceneConfig, seed: u64) -> Result<Scene> {
    config.validate()?;
    let user = UserAssets::load(config)?;
    let mut b = Builder::new(config, seed, user);
    b.scene.lighting = lighting(config, &mut Rng::new(seed, 1));
    match config.kind {
        SceneKind::ParkingLot => parking_lot::build(&mut b)?,
        SceneKind::Street => street::build(&mut b)?,
    }
    let scene = b.finish();
    scene.validate().map_err(|e| {
        SceneError::config(
            config.source.clone().unwrap_or_else(|| "<scene config>".into()),
            format!("the generated scene is not valid: {e}"),
        )
    })?;
    Ok(scene)
}

fn lighting(config: &SceneConfig, rng: &mut Rng) -> Lighting {
    let l = &config.lighting;
    let elev = rng.in_range(l.sun_elevation_deg).to_radians();
    let az = rng.in_range(l.sun_azimuth_deg).to_radians();
    let sun_i = rng.in_range(l.sun_intensity) as f32;
    let sky_i = rng.in_range(l.sky_intensity) as f32;
    let amb = rng.in_range(l.ambient_fraction) as f32;
    let warmth = rng.in_range(l.warmth) as f32;
    let haze = rng.uniform() as f32;
    // Low sun: warmer light through more atmosphere.
    let low = (1.0 - elev as f32 / std::f32::consts::FRAC_PI_2).clamp(0.0, 1.0);
    let w = (warmth * low * low).clamp(0.0, 1.0);
    let mix = |a: [f32; 3], b: [f32; 3], t: f32| [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t);
    let sun = mix([1.0, 0.97, 0.92], [1.0, 0.68, 0.4], w).map(|c| c * sun_i);
    let sky = mix([0.32, 0.48, 0.85], [0.55, 0.6, 0.68], haze * 0.7).map(|c| c * sky_i);
    Lighting {
        sun_direction: DVec3::new(elev.cos() * az.cos(), elev.cos() * az.sin(), elev.sin()).normalize(),
        sun_color: sun,
        sky_color: sky,
        ambient: sky.map(|c| c * amb),
    }
}

fn srgb8(c: Rgb) -> [u8; 3] {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

pub(crate) struct Builder<'a> {
    pub scene: Scene,
    pub cfg: &'a SceneConfig,
    pub rng: Rng,
    textures: HashMap<(Pattern, u32), usize>,
    materials: HashMap<(usize, [u32; 4]), usize>,
    user: UserAssets,
    counters: HashMap<&'static str, usize>,
}

impl<'a> Builder<'a> {
    fn new(cfg: &'a SceneConfig, seed: u64, user: UserAssets) -> Self {
        let mut scene = Scene::empty();
        let user = user.install(&mut scene);
        Builder {
            scene,
            cfg,
            rng: Rng::new(seed, 2),
            textures: HashMap::new(),
            materials: HashMap::new(),
            user,
            counters: HashMap::new(),
        }
    }

    fn finish(self) -> Scene {
        self.scene
    }

    fn name(&mut self, kind: &'static str) -> String {
        let c = self.counters.entry(kind).or_insert(0);
        *c += 1;
        format!("{kind}_{}", *c)
    }

    pub fn texture(&mut self, p: Pattern, ground: bool) -> usize {
        let size = if ground {
            self.cfg.ground_texture_size
        } else {
            self.cfg.texture_size
        };
        if let Some(&i) = self.textures.get(&(p, size)) {
            return i;
        }
        let t: Texture = bake(p, size).as_ref().clone();
        let i = self.scene.add_texture(t);
        self.textures.insert((p, size), i);
        i
    }

    pub fn material(&mut self, p: Pattern, ground: bool, tint: [f32; 4]) -> usize {
        let tex = self.texture(p, ground);
        let key = (tex, tint.map(f32::to_bits));
        if let Some(&m) = self.materials.get(&key) {
            return m;
        }
        let m = self.scene.add_material(Material {
            base_color: tint,
            texture: tex,
        });
        self.materials.insert(key, m);
        m
    }

    pub fn add(
        &mut self,
        class: SemanticClass,
        mesh: Mesh,
        material: usize,
        motion: Motion,
        name: String,
    ) -> Result<usize> {
        let m = self.scene.add_mesh(mesh);
        self.add_shared(class, m, material, motion, name)
    }

    pub fn add_shared(
        &mut self,
        class: SemanticClass,
        mesh: usize,
        material: usize,
        motion: Motion,
        name: String,
    ) -> Result<usize> {
        if self.scene.next_instance_id() > u16::MAX as u32 {
            return Err(SceneError::config(
                self.cfg.source.clone().unwrap_or_else(|| "<scene config>".into()),
                "the scene would have more than 65535 instances; reduce the counts",
            ));
        }
        Ok(self.scene.add_instance(class, mesh, material, motion, name))
    }

    /// [`Builder::add`] for what stays where it is, named after `kind`.
    fn add_static(&mut self, class: SemanticClass, mesh: Mesh, material: usize, kind: &'static str) -> Result<()> {
        let name = self.name(kind);
        self.add(class, mesh, material, Motion::Static(Pose::IDENTITY), name)?;
        Ok(())
    }

    // ---------------------------------------------------------------- ground and markings

    /// The ground under everything (void): grass out to the horizon.
    pub fn terrain(&mut self, centre: Vec2, half: f32) -> Result<()> {
        let mat = self.material(Pattern::Grass, true, [1.0; 4]);
        let mesh = assets::ground_rect(centre - half, centre + half, -TERRAIN_DEPTH, 4.0);
        self.add_static(SemanticClass::Void, mesh, mat, "terrain")
    }

    pub fn asphalt(&mut self, min: Vec2, max: Vec2) -> Result<()> {
        let variant = self.rng.index(textures::ASPHALT_VARIANTS as usize) as u32;
        let mat = self.material(Pattern::Asphalt { variant }, true, [1.0; 4]);
        let mesh = assets::ground_rect(min, max, 0.0, 5.0);
        self.add_static(SemanticClass::Road, mesh, mat, "road")
    }

    /// Painted markings: axis-aligned rectangles (min, max) merged into one instance.
    pub fn markings(&mut self, rects: &[(Vec2, Vec2)], z: f32, yellow: bool) -> Result<()> {
        if rects.is_empty() {
            return Ok(());
        }
        let mut mesh = Mesh::new();
        for (a, b) in rects {
            mesh.append(&assets::ground_rect(*a, *b, z + PAINT_OFFSET, 2.0));
        }
        let mat = self.material(Pattern::LanePaint { yellow }, true, [1.0; 4]);
        self.add_static(SemanticClass::Lanemarks, mesh, mat, "lanemarks")
    }

    /// A straight kerb: a box from `a` to `b` (ground-plane corners), class curb.
    pub fn kerb(&mut self, min: Vec2, max: Vec2, height: f32) -> Result<()> {
        let mat = self.material(Pattern::Kerb, true, [1.0; 4]);
        let mesh = assets::tiled_box(min.extend(0.0), max.extend(height), [1.0, 0.5]);
        self.add_static(SemanticClass::Curb, mesh, mat, "curb")
    }

    /// A raised sidewalk slab (void).
    pub fn sidewalk(&mut self, min: Vec2, max: Vec2, height: f32) -> Result<()> {
        let variant = self.rng.index(textures::PAVING_VARIANTS as usize) as u32;
        let mat = self.material(Pattern::Paving { variant }, true, [1.0; 4]);
        let mesh = assets::tiled_box(min.extend(0.0), max.extend(height), [2.0, 2.0]);
        self.add_static(SemanticClass::Void, mesh, mat, "sidewalk")
    }

    // ---------------------------------------------------------------- static surroundings

    /// A building with its front (the +x face of its local frame, see `assets::building`) at
    /// `pose`; size = (depth, width, height).
    pub fn building(&mut self, pose: Pose, size: Vec3, storey: f32) -> Result<()> {
        let variant = self.rng.index(textures::FACADE_VARIANTS as usize) as u32;
        let bay = self.rng.range(2.6, 3.6) as f32;
        let mat = self.material(Pattern::Facade { variant }, false, [1.0; 4]);
        let mesh = assets::building(size, bay, storey);
        let name = self.name("building");
        self.add(SemanticClass::Void, mesh, mat, Motion::Static(pose), name)?;
        Ok(())
    }

    pub fn hedge(&mut self, min: Vec2, max: Vec2, height: f32) -> Result<()> {
        let mat = self.material(Pattern::Hedge, false, [1.0; 4]);
        let mesh = assets::tiled_box(min.extend(0.0), max.extend(height), [1.5, 1.5]);
        self.add_static(SemanticClass::Void, mesh, mat, "hedge")
    }

    pub fn tree(&mut self, at: DVec3) -> Result<()> {
        if let Some(p) = self.user_pick(SemanticClass::Void) {
            let yaw = self.rng.range(0.0, std::f64::consts::TAU);
            return self.place_prototype(&p, Motion::Static(yaw_pose(yaw, at)), "roadside");
        }
        let h = self.rng.in_range(self.cfg.actors.tree_height) as f32;
        let lobes = 1 + self.rng.index(3) as u32;
        let lean = Vec2::new(self.rng.range(-0.3, 0.3) as f32, self.rng.range(-0.3, 0.3) as f32);
        let variant = self.rng.index(textures::TREE_VARIANTS as usize) as u32;
        let mat = self.material(Pattern::TreeAtlas { variant }, false, [1.0; 4]);
        let yaw = self.rng.range(0.0, std::f64::consts::TAU);
        let name = self.name("tree");
        self.add(
            SemanticClass::Void,
            assets::tree(h, lobes, lean),
            mat,
            Motion::Static(yaw_pose(yaw, at)),
            name,
        )?;
        Ok(())
    }

    pub fn light_pole(&mut self, at: DVec3, yaw: f64) -> Result<()> {
        let h = self.rng.range(5.5, 7.5) as f32;
        let mat = self.material(Pattern::SignAtlas, false, [1.0; 4]);
        let name = self.name("pole");
        self.add(
            SemanticClass::Void,
            assets::light_pole(h),
            mat,
            Motion::Static(yaw_pose(yaw, at)),
            name,
        )?;
        Ok(())
    }

    /// A traffic sign whose face looks along `yaw` (the plate is traffic_sign, its post void).
    pub fn sign(&mut self, at: DVec3, yaw: f64, kind: SignKind) -> Result<()> {
        if let Some(p) = self.user_pick(SemanticClass::TrafficSign) {
            return self.place_prototype(&p, Motion::Static(yaw_pose(yaw, at)), "sign");
        }
        let h = self.rng.in_range(self.cfg.actors.sign_height) as f32;
        let mat = self.material(Pattern::SignAtlas, false, [1.0; 4]);
        let plate = assets::sign_plate(kind).translated(Vec3::new(0.0, 0.0, h));
        let name = self.name("traffic_sign");
        self.add(
            SemanticClass::TrafficSign,
            plate,
            mat,
            Motion::Static(yaw_pose(yaw, at)),
            name,
        )?;
        let name = self.name("sign_post");
        self.add(
            SemanticClass::Void,
            assets::sign_post(h - 0.1),
            mat,
            Motion::Static(yaw_pose(yaw, at)),
            name,
        )?;
        Ok(())
    }

    // ---------------------------------------------------------------- actors

    fn user_pick(&mut self, class: SemanticClass) -> Option<Prototype> {
        let list = self.user.of_class(class);
        if list.is_empty() {
            return None;
        }
        // Mixed pools: built-in and user assets with equal odds per draw, unless replaced.
        if !self.user.replaces(class) && self.rng.chance(0.5) {
            return None;
        }
        Some(self.rng.pick(list).clone())
    }

    fn place_prototype(&mut self, p: &Prototype, motion: Motion, role: &'static str) -> Result<()> {
        let base = self.name(role);
        for (k, part) in p.parts.iter().enumerate() {
            let name = if p.parts.len() == 1 {
                format!("{base}:{}", p.name)
            } else {
                format!("{base}:{}#{k}", p.name)
            };
            self.add_shared(part.class, part.mesh, part.material, motion.clone(), name)?;
        }
        Ok(())
    }

    /// Draws vehicle dimensions from the config; `max_length` caps the length (bays, slots).
    pub fn vehicle_params(&mut self, max_length: f32) -> VehicleParams {
        let a = &self.cfg.actors;
        let style = VehicleStyle::from_name(self.rng.pick(&a.vehicle_styles).as_str()).unwrap_or(VehicleStyle::Sedan);
        let (lr, wr, hr) = (a.vehicle_length, a.vehicle_width, a.vehicle_height);
        let t = self.rng.uniform();
        // Size classes correlate: long cars are also wider; vans and SUVs taller.
        let mut l = (lr[0] + (lr[1] - lr[0]) * t) as f32;
        let w = (wr[0] + (wr[1] - wr[0]) * (0.6 * t + 0.4 * self.rng.uniform())) as f32;
        let hf = match style {
            VehicleStyle::Suv | VehicleStyle::Van => 0.6 + 0.4 * self.rng.uniform(),
            _ => 0.35 * self.rng.uniform(),
        };
        let h = (hr[0] + (hr[1] - hr[0]) * hf) as f32;
        if style == VehicleStyle::Hatchback {
            l = l.min(4.4);
        }
        VehicleParams::new(l.min(max_length), w, h, style)
    }

    /// A vehicle (class vehicles) with the given motion; returns its length.
    pub fn vehicle(&mut self, motion: Motion, max_length: f32) -> Result<f32> {
        if let Some(p) = self.user_pick(SemanticClass::Vehicles) {
            self.place_prototype(&p, motion, "vehicle")?;
            return Ok(p.size.x);
        }
        let params = self.vehicle_params(max_length);
        let colour = srgb8(*self.rng.pick(&self.cfg.actors.vehicle_colors));
        let shade = self.rng.range(0.9, 1.0) as f32;
        let mat = self.material(
            Pattern::VehicleAtlas { paint: colour },
            false,
            [shade, shade, shade, 1.0],
        );
        let name = self.name("vehicle");
        self.add(SemanticClass::Vehicles, assets::vehicle(&params), mat, motion, name)?;
        Ok(params.length)
    }

    fn person_material(&mut self, helmet: bool) -> usize {
        let a = &self.cfg.actors;
        let skin = srgb8(*self.rng.pick(&a.skin_colors));
        let top = srgb8(*self.rng.pick(&a.clothing_colors));
        let bottom = srgb8(*self.rng.pick(&a.clothing_colors));
        let hair = srgb8(*self.rng.pick(&a.hair_colors));
        let stripes = !helmet && self.rng.chance(0.3);
        self.material(
            Pattern::PersonAtlas {
                skin,
                top,
                bottom,
                hair,
                stripes,
            },
            false,
            [1.0; 4],
        )
    }

    /// A pedestrian (class person): walking pose if `motion` moves.
    pub fn pedestrian(&mut self, motion: Motion) -> Result<()> {
        if let Some(p) = self.user_pick(SemanticClass::Person) {
            return self.place_prototype(&p, motion, "person");
        }
        let h = self.rng.in_range(self.cfg.actors.person_height) as f32;
        let pose = if motion.is_static() {
            PersonPose::Standing
        } else {
            PersonPose::Walking {
                phase: self.rng.range(0.0, std::f64::consts::TAU) as f32,
            }
        };
        let mat = self.person_material(false);
        let name = self.name("person");
        self.add(SemanticClass::Person, assets::person(h, pose, false), mat, motion, name)?;
        Ok(())
    }

    /// A rider (class rider) on a bicycle or motorcycle (class bicycle / motorcycle), both
    /// following `motion`.
    pub fn cyclist(&mut self, motion: Motion, motorcycle: bool) -> Result<()> {
        let class = if motorcycle {
            SemanticClass::Motorcycle
        } else {
            SemanticClass::Bicycle
        };
        let role = if motorcycle { "motorcycle" } else { "bicycle" };
        let mount = if let Some(p) = self.user_pick(class) {
            self.place_prototype(&p, motion.clone(), role)?;
            // Rough mount from the asset's size: saddle behind the middle, grips ahead.
            let s = p.size;
            assets::RiderMount {
                seat: Vec3::new(-0.2 * s.x, 0.0, 0.72 * s.z),
                feet: [
                    Vec3::new(-0.02 * s.x, 0.15, 0.3 * s.z),
                    Vec3::new(-0.02 * s.x, -0.15, 0.3 * s.z),
                ],
                hands: [
                    Vec3::new(0.3 * s.x, 0.25, 0.95 * s.z),
                    Vec3::new(0.3 * s.x, -0.25, 0.95 * s.z),
                ],
            }
        } else {
            let (mesh, mount, mat) = if motorcycle {
                let (m, mount) =
                    assets::motorcycle(self.rng.range(0.29, 0.33) as f32, self.rng.range(1.35, 1.5) as f32);
                let colour = srgb8(*self.rng.pick(&self.cfg.actors.vehicle_colors));
                (
                    m,
                    mount,
                    self.material(Pattern::CycleAtlas { frame: colour }, false, [1.0; 4]),
                )
            } else {
                let (m, mount) = assets::bicycle(self.rng.range(0.33, 0.36) as f32, self.rng.range(1.0, 1.1) as f32);
                let colour = srgb8(*self.rng.pick(&self.cfg.actors.bicycle_colors));
                (
                    m,
                    mount,
                    self.material(Pattern::CycleAtlas { frame: colour }, false, [1.0; 4]),
                )
            };
            let name = self.name(role);
            self.add(class, mesh, mat, motion.clone(), name)?;
            mount
        };
        let h = self.rng.in_range(self.cfg.actors.person_height) as f32;
        let mat = self.person_material(true);
        let name = self.name("rider");
        self.add(
            SemanticClass::Rider,
            assets::person(h, mount.pose(), true),
            mat,
            motion,
            name,
        )?;
        Ok(())
    }

    /// The ego body (void, vehicle frame) following `trajectory`, and the scene's ego.
    pub fn ego(&mut self, trajectory: Trajectory) -> Result<()> {
        let e = &self.cfg.ego;
        let mesh = assets::ego_body(
            e.front as f32,
            e.rear as f32,
            e.width as f32,
            e.height as f32,
            e.wheelbase as f32,
            e.wheel_radius as f32,
        );
        let mat = self.material(Pattern::VehicleAtlas { paint: srgb8(e.paint) }, false, [1.0; 4]);
        let body = self.add(
            SemanticClass::Void,
            mesh,
            mat,
            Motion::Trajectory(trajectory.clone()),
            "ego_body".into(),
        )?;
        self.scene.ego = Ego { trajectory, body };
        Ok(())
    }
}

impl Builder<'_> {
    pub fn rng_index(&mut self, n: usize) -> usize {
        self.rng.index(n)
    }
}
