//! The scene at time t as one binary glTF: one node per instance under a root node that turns
//! svdist's z-up world into glTF's y-up, extras with the semantic class and instance id on both
//! the node and its mesh (each instance has a mesh of its own; instances of the same geometry
//! share its accessors), and textures embedded as PNG, so that Blender, trimesh or any glTF
//! viewer opens it.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;
use serde_json::json as js;

use crate::error::{Result, SceneError};
use crate::import::y_up_to_z_up;
use crate::material::Texture;
use crate::scene::Scene;

fn raw(v: serde_json::Value) -> json::Extras {
    serde_json::value::to_raw_value(&v).ok()
}

fn encode_png(t: &Texture) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let enc = image::codecs::png::PngEncoder::new(&mut out);
    image::ImageEncoder::write_image(enc, &t.rgba8, t.width, t.height, image::ExtendedColorType::Rgba8)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

struct Bin {
    data: Vec<u8>,
}

impl Bin {
    /// Appends bytes (4-byte aligned) and returns a buffer view over them.
    fn view(
        &mut self,
        root: &mut json::Root,
        bytes: &[u8],
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let offset = self.data.len();
        self.data.extend_from_slice(bytes);
        root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: None,
            extras: None,
            name: None,
            target: target.map(Valid),
        })
    }

    /// A vertex attribute: `count` f32 vectors of `type_` from `bytes`, in a view and an accessor.
    fn vertex_attribute(
        &mut self,
        root: &mut json::Root,
        bytes: &[u8],
        count: usize,
        type_: json::accessor::Type,
        bounds: Option<([f32; 3], [f32; 3])>,
    ) -> json::Index<json::Accessor> {
        let view = self.view(root, bytes, Some(json::buffer::Target::ArrayBuffer));
        accessor(root, view, count, json::accessor::ComponentType::F32, type_, bounds)
    }
}

fn accessor(
    root: &mut json::Root,
    view: json::Index<json::buffer::View>,
    count: usize,
    component: json::accessor::ComponentType,
    type_: json::accessor::Type,
    bounds: Option<([f32; 3], [f32; 3])>,
) -> json::Index<json::Accessor> {
    root.push(json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: None,
        type_: Valid(type_),
        min: bounds.map(|b| js!(b.0.to_vec())),
        max: bounds.map(|b| js!(b.1.to_vec())),
        name: None,
        normalized: false,
        sparse: None,
    })
}

fn f32_bytes(v: &[[f32; 3]]) -> Vec<u8> {
    v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect()
}

/// The largest |t| (seconds) a scene is exported at: about 11.6 days, far beyond any sequence,
/// and small enough that every motion's pose stays finite (and meaningful) in f32.
pub const MAX_EXPORT_TIME: f64 = 1.0e6;

fn finite32(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite() && (*x as f32).is_finite())
}

/// Every number the exporter is about to write, checked before anything is built: glTF has no
/// NaN or infinity (they would be written as `null`, which no reader accepts).
fn check_numbers(scene: &Scene, t: f64) -> std::result::Result<(), String> {
    if !t.is_finite() || t.abs() > MAX_EXPORT_TIME {
        return Err(format!("time {t} s is not a finite number within ±{MAX_EXPORT_TIME} s"));
    }
    for (i, m) in scene.materials.iter().enumerate() {
        if !m.base_color.iter().all(|c| c.is_finite()) {
            return Err(format!("material {i}: base colour {:?} is not finite", m.base_color));
        }
    }
    for inst in &scene.instances {
        let pose = inst.motion.pose_at(t);
        let q = pose.rotation;
        let tr = pose.translation;
        if !finite32(&[q.x, q.y, q.z, q.w]) || !finite32(&tr.to_array()) {
            return Err(format!(
                "instance {} `{}`: its pose at t = {t} s is not finite (rotation {:?}, translation {:?})",
                inst.id,
                inst.name,
                [q.x, q.y, q.z, q.w],
                tr.to_array()
            ));
        }
    }
    let l = &scene.lighting;
    let sun = l.sun_direction;
    if !finite32(&sun.to_array())
        || ![l.sun_color, l.sky_color, l.ambient]
            .iter()
            .flatten()
            .all(|c| c.is_finite())
    {
        return Err("the lighting (sun direction or colours) is not finite".into());
    }
    Ok(())
}

/// The first `null` in the glTF JSON, by its path: the serialiser's stand-in for NaN and
/// infinity, which must never reach a file.
fn find_null(v: &serde_json::Value, at: &mut String) -> bool {
    match v {
        serde_json::Value::Null => true,
        serde_json::Value::Array(items) => items.iter().enumerate().any(|(i, x)| {
            let len = at.len();
            at.push_str(&format!("[{i}]"));
            let found = find_null(x, at);
            if !found {
                at.truncate(len);
            }
            found
        }),
        serde_json::Value::Object(map) => map.iter().any(|(k, x)| {
            let len = at.len();
            if !at.is_empty() {
                at.push('.');
            }
            at.push_str(k);
            let found = find_null(x, at);
            if !found {
                at.truncate(len);
            }
            found
        }),
        _ => false,
    }
}

/// What every instance's node and mesh carry in `extras`: its semantic class (by name and
/// WoodScape id), its instance id (the value of its pixels in the instance maps), whether it
/// moves, and `ego_body` on the ego car's own body.
fn instance_extras(scene: &Scene, inst: &crate::scene::Instance) -> serde_json::Value {
    let mut extras = js!({
        "class": inst.class.name(),
        "class_id": inst.class.id(),
        "instance_id": inst.id,
        "moving": !inst.motion.is_static(),
    });
    if scene.ego.body < scene.instances.len() && std::ptr::eq(&scene.instances[scene.ego.body], inst) {
        extras["ego_body"] = js!(true);
    }
    extras
}

/// Builds the .glb bytes of the scene at time t. Refuses (naming what) a time beyond
/// ±[`MAX_EXPORT_TIME`] and any number that would not be finite in the file.
pub fn export_glb_bytes(scene: &Scene, t: f64) -> std::result::Result<Vec<u8>, String> {
    scene.validate().map_err(|e| e.to_string())?;
    check_numbers(scene, t)?;
    let mut root = json::Root::default();
    root.asset.generator = Some(format!("svdist-scenes {}", env!("CARGO_PKG_VERSION")));
    let mut bin = Bin { data: Vec::new() };

    let sampler = root.push(json::texture::Sampler {
        mag_filter: Some(Valid(json::texture::MagFilter::Linear)),
        min_filter: Some(Valid(json::texture::MinFilter::LinearMipmapLinear)),
        wrap_s: Valid(json::texture::WrappingMode::Repeat),
        wrap_t: Valid(json::texture::WrappingMode::Repeat),
        ..Default::default()
    });
    // Only textures that a used material refers to are embedded.
    let mut used_tex: BTreeMap<usize, json::Index<json::Texture>> = BTreeMap::new();
    let mut used_mat: HashMap<usize, json::Index<json::Material>> = HashMap::new();
    let mut mats: Vec<usize> = scene.instances.iter().map(|i| i.material).collect();
    mats.sort_unstable();
    mats.dedup();
    for m in mats {
        let material = &scene.materials[m];
        let tex = match used_tex.get(&material.texture) {
            Some(t) => *t,
            None => {
                let png = encode_png(&scene.textures[material.texture])?;
                let view = bin.view(&mut root, &png, None);
                let image = root.push(json::Image {
                    buffer_view: Some(view),
                    mime_type: Some(json::image::MimeType("image/png".into())),
                    name: Some(format!("texture{}", material.texture)),
                    uri: None,
                    extensions: None,
                    extras: None,
                });
                let t = root.push(json::Texture {
                    name: None,
                    sampler: Some(sampler),
                    source: image,
                    extensions: None,
                    extras: None,
                });
                used_tex.insert(material.texture, t);
                t
            }
        };
        let idx = root.push(json::Material {
            name: Some(format!("material{m}")),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor(material.base_color),
                base_color_texture: Some(json::texture::Info {
                    index: tex,
                    tex_coord: 0,
                    extensions: None,
                    extras: None,
                }),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.9),
                ..Default::default()
            },
            // The renderer does not cull; viewers should not either.
            double_sided: true,
            ..Default::default()
        });
        used_mat.insert(m, idx);
    }

    // The geometry of each (mesh, material) pair that instances use is written once; every
    // instance gets a glTF mesh of its own over those accessors, so that the mesh, too, can carry
    // the instance's extras (trimesh keeps mesh extras as `geometry[name].metadata` but not node
    // extras; Blender keeps both).
    let mut geometry: HashMap<(usize, usize), json::mesh::Primitive> = HashMap::new();
    let mut nodes = Vec::new();
    for inst in &scene.instances {
        let key = (inst.mesh, inst.material);
        let primitive = match geometry.get(&key) {
            Some(p) => p.clone(),
            None => {
                let mesh = &scene.meshes[inst.mesh];
                let [lo, hi] = mesh.bounds().unwrap_or([glam::Vec3::ZERO; 2]);
                let mut attributes = BTreeMap::new();
                let n = mesh.positions.len();
                let pa = bin.vertex_attribute(
                    &mut root,
                    &f32_bytes(&mesh.positions),
                    n,
                    json::accessor::Type::Vec3,
                    Some((lo.into(), hi.into())),
                );
                attributes.insert(Valid(json::mesh::Semantic::Positions), pa);
                let na = bin.vertex_attribute(
                    &mut root,
                    &f32_bytes(&mesh.normals),
                    n,
                    json::accessor::Type::Vec3,
                    None,
                );
                attributes.insert(Valid(json::mesh::Semantic::Normals), na);
                let uv_bytes: Vec<u8> = mesh.uvs.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
                let uva = bin.vertex_attribute(&mut root, &uv_bytes, n, json::accessor::Type::Vec2, None);
                attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), uva);
                let idx_bytes: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
                let iv = bin.view(&mut root, &idx_bytes, Some(json::buffer::Target::ElementArrayBuffer));
                let ia = accessor(
                    &mut root,
                    iv,
                    mesh.indices.len(),
                    json::accessor::ComponentType::U32,
                    json::accessor::Type::Scalar,
                    None,
                );
                let p = json::mesh::Primitive {
                    attributes,
                    extensions: None,
                    extras: None,
                    indices: Some(ia),
                    material: Some(used_mat[&inst.material]),
                    mode: Valid(json::mesh::Mode::Triangles),
                    targets: None,
                };
                geometry.insert(key, p.clone());
                p
            }
        };
        let extras = instance_extras(scene, inst);
        let mesh_index = root.push(json::Mesh {
            extensions: None,
            extras: raw(extras.clone()),
            // Named after the instance, as its node is: trimesh keys `Scene.geometry` by it.
            name: Some(inst.name.clone()),
            primitives: vec![primitive],
            weights: None,
        });
        let pose = inst.motion.pose_at(t);
        let q = pose.rotation;
        let tr = pose.translation;
        nodes.push(root.push(json::Node {
            name: Some(inst.name.clone()),
            mesh: Some(mesh_index),
            rotation: Some(json::scene::UnitQuaternion([
                q.x as f32, q.y as f32, q.z as f32, q.w as f32,
            ])),
            translation: Some([tr.x as f32, tr.y as f32, tr.z as f32]),
            extras: raw(extras),
            ..Default::default()
        }));
    }

    // svdist z-up → glTF y-up: the inverse of the importer's conversion.
    let to_y_up = glam::DQuat::from_mat3(&y_up_to_z_up().transpose());
    let sun = scene.lighting.sun_direction;
    let world = root.push(json::Node {
        name: Some("svdist_world".into()),
        children: Some(nodes),
        rotation: Some(json::scene::UnitQuaternion([
            to_y_up.x as f32,
            to_y_up.y as f32,
            to_y_up.z as f32,
            to_y_up.w as f32,
        ])),
        extras: raw(js!({
            "time": t,
            "up_axis": "z",
            "sun_direction": [sun.x, sun.y, sun.z],
            "sun_color": scene.lighting.sun_color,
            "sky_color": scene.lighting.sky_color,
            "ambient": scene.lighting.ambient,
        })),
        ..Default::default()
    });
    let sc = root.push(json::Scene {
        extensions: None,
        extras: None,
        name: Some("svdist".into()),
        nodes: vec![world],
    });
    root.scene = Some(sc);
    while !bin.data.len().is_multiple_of(4) {
        bin.data.push(0);
    }
    root.push(json::Buffer {
        byte_length: USize64::from(bin.data.len()),
        extensions: None,
        extras: None,
        name: None,
        uri: None,
    });
    let json_text = json::serialize::to_string(&root).map_err(|e| e.to_string())?;
    let value: serde_json::Value = serde_json::from_str(&json_text).map_err(|e| e.to_string())?;
    let mut at = String::new();
    if find_null(&value, &mut at) {
        return Err(format!("`{at}` would not be a finite number"));
    }
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0,
        },
        json: Cow::Owned(json_text.into_bytes()),
        bin: Some(Cow::Owned(bin.data)),
    };
    let mut out = Vec::new();
    glb.to_writer(&mut out).map_err(|e| e.to_string())?;
    Ok(out)
}

/// Writes the scene at time t to `path` as .glb. The file appears complete or not at all
/// ([`svdist_camera::write_atomic`]: a synced temporary file in the same folder, then renamed).
pub fn export_glb(scene: &Scene, t: f64, path: &Path) -> Result<()> {
    let bytes = export_glb_bytes(scene, t).map_err(|message| SceneError::Export {
        path: path.to_path_buf(),
        message,
    })?;
    svdist_camera::write_atomic(path, &bytes).map_err(|source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    })
}
