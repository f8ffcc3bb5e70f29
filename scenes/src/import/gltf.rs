//! glTF 2.0 import (.gltf with external or embedded buffers, and .glb): meshes under the node
//! hierarchy, base colour factor and texture, classes from node extras, mesh extras or name
//! patterns.
//!
//! Buffers and images are loaded here rather than through `gltf::import` so that a missing or
//! broken file is reported by its own name.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::DMat4;
use serde_json::Value;

use super::common::{
    ImportOptions, ImportedAsset, ImportedPart, decode_texture, fill_missing, finish_part, read_file, y_up_to_z_up,
};
use crate::class::SemanticClass;
use crate::error::{Result, SceneError, catch_panic};
use crate::material::Texture;
use crate::mesh::Mesh;

pub fn import_gltf(path: &Path, options: &ImportOptions) -> Result<ImportedAsset> {
    let bytes = read_file(path)?;
    check_glb_length(&bytes, path)?;
    catch_panic(
        path,
        |p, m| SceneError::Gltf { path: p, message: m },
        || import_bytes(&bytes, path, options),
    )
}

/// A .glb that was cut short must say so, not fail later with an opaque chunk error.
fn check_glb_length(bytes: &[u8], path: &Path) -> Result<()> {
    if bytes.len() >= 4 && &bytes[0..4] == b"glTF" {
        if bytes.len() < 12 {
            return Err(SceneError::TruncatedGlb {
                path: path.to_path_buf(),
                declared: 12,
                actual: bytes.len() as u64,
            });
        }
        let declared = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as u64;
        if declared > bytes.len() as u64 {
            return Err(SceneError::TruncatedGlb {
                path: path.to_path_buf(),
                declared,
                actual: bytes.len() as u64,
            });
        }
    }
    Ok(())
}

fn base_dir(path: &Path) -> PathBuf {
    path.parent().map(Path::to_path_buf).unwrap_or_default()
}

/// Decodes `%XX` escapes on bytes (an escape that is not two hex digits stays as it is).
fn percent_decode(s: &str) -> Vec<u8> {
    percent_encoding::percent_decode_str(s).collect()
}

/// Decodes a `data:` URI's payload (base64 or percent-encoded).
fn data_uri(uri: &str) -> Option<Vec<u8>> {
    let rest = uri.strip_prefix("data:")?;
    let (meta, payload) = rest.split_once(',')?;
    if meta.ends_with(";base64") {
        base64_decode(payload)
    } else {
        Some(percent_decode(payload))
    }
}

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' | b'\n' | b'\r' | b' ' | b'\t' => continue,
            _ => return None,
        } as u32;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

fn load_uri(uri: &str, base: &Path, what: &str, gltf_path: &Path) -> Result<(Vec<u8>, PathBuf)> {
    if uri.starts_with("data:") {
        let data = data_uri(uri).ok_or_else(|| SceneError::gltf(gltf_path, format!("{what}: malformed data URI")))?;
        return Ok((data, gltf_path.to_path_buf()));
    }
    if uri.contains("://") {
        return Err(SceneError::gltf(
            gltf_path,
            format!("{what}: only relative file URIs and data URIs are supported, got `{uri}`"),
        ));
    }
    let name = String::from_utf8(percent_decode(uri)).map_err(|_| {
        SceneError::gltf(
            gltf_path,
            format!("{what}: URI `{uri}` is not valid UTF-8 once its %-escapes are decoded"),
        )
    })?;
    let file = base.join(name);
    let data = read_file(&file)?;
    Ok((data, file))
}

fn extras_of(x: &gltf::json::Extras) -> Option<Value> {
    x.as_ref().and_then(|raw| serde_json::from_str(raw.get()).ok())
}

struct Ctx<'a> {
    path: &'a Path,
    options: &'a ImportOptions,
    buffers: Vec<Vec<u8>>,
    images: Vec<Option<Texture>>,
    textures: Vec<Texture>,
    /// glTF image index → index in `textures`.
    texture_of_image: HashMap<usize, usize>,
    /// glTF mesh index → how many nodes use it.
    mesh_users: Vec<usize>,
    parts: Vec<ImportedPart>,
}

/// Most elements one accessor may have, and all the accessors that primitives use together: far
/// beyond any asset worth rendering, and a bound on what a hostile file can make us allocate.
pub const MAX_ACCESSOR_COUNT: u64 = 1 << 24;
pub const MAX_TOTAL_ACCESSOR_COUNT: u64 = 1 << 26;

/// Checks what the gltf crate's own validation would index without checking (a POSITION accessor
/// out of range panics there) and bounds the element counts that reading would allocate.
fn check_references(root: &gltf::json::Root, path: &Path) -> Result<()> {
    let n = root.accessors.len();
    for (i, a) in root.accessors.iter().enumerate() {
        if a.count.0 > MAX_ACCESSOR_COUNT {
            return Err(SceneError::gltf(
                path,
                format!(
                    "accessors[{i}].count is {}; at most {MAX_ACCESSOR_COUNT} elements per accessor are supported",
                    a.count.0
                ),
            ));
        }
    }
    let mut total = 0u64;
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (k, prim) in mesh.primitives.iter().enumerate() {
            let mut used: Vec<(String, usize)> = prim
                .attributes
                .iter()
                .map(|(sem, idx)| {
                    let name = match sem {
                        gltf::json::validation::Checked::Valid(s) => s.to_string(),
                        gltf::json::validation::Checked::Invalid => "?".to_string(),
                    };
                    (format!("attributes[\"{name}\"]"), idx.value())
                })
                .collect();
            if let Some(i) = prim.indices {
                used.push(("indices".into(), i.value()));
            }
            for (t, target) in prim.targets.iter().flatten().enumerate() {
                for (name, idx) in [
                    ("POSITION", target.positions),
                    ("NORMAL", target.normals),
                    ("TANGENT", target.tangents),
                ] {
                    if let Some(idx) = idx {
                        used.push((format!("targets[{t}].{name}"), idx.value()));
                    }
                }
            }
            for (what, idx) in used {
                let Some(a) = root.accessors.get(idx) else {
                    return Err(SceneError::gltf(
                        path,
                        format!("meshes[{m}].primitives[{k}].{what}: accessor {idx} does not exist ({n} accessors)"),
                    ));
                };
                total = total.saturating_add(a.count.0);
            }
        }
    }
    if total > MAX_TOTAL_ACCESSOR_COUNT {
        return Err(SceneError::gltf(
            path,
            format!("the primitives use {total} accessor elements; at most {MAX_TOTAL_ACCESSOR_COUNT} are supported"),
        ));
    }
    Ok(())
}

fn import_bytes(bytes: &[u8], path: &Path, options: &ImportOptions) -> Result<ImportedAsset> {
    let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| SceneError::gltf(path, e.to_string()))?;
    check_references(raw.document.as_json(), path)?;
    let gltf = gltf::Gltf {
        document: gltf::Document::from_json(raw.document.into_json())
            .map_err(|e| SceneError::gltf(path, e.to_string()))?,
        blob: raw.blob,
    };
    let base = base_dir(path);
    let mut blob = gltf.blob.clone();
    let mut buffers = Vec::new();
    for b in gltf.document.buffers() {
        let what = format!("buffer {}", b.index());
        let (data, file) = match b.source() {
            gltf::buffer::Source::Bin => (
                blob.take()
                    .ok_or_else(|| SceneError::gltf(path, format!("{what} refers to a missing BIN chunk")))?,
                path.to_path_buf(),
            ),
            gltf::buffer::Source::Uri(uri) => load_uri(uri, &base, &what, path)?,
        };
        if data.len() < b.length() {
            return Err(SceneError::gltf(
                &file,
                format!(
                    "{what} has {} bytes but the glTF declares {} (truncated?)",
                    data.len(),
                    b.length()
                ),
            ));
        }
        buffers.push(data);
    }
    let n_images = gltf.document.images().count();
    let mut ctx = Ctx {
        path,
        options,
        buffers,
        images: vec![None; n_images],
        textures: Vec::new(),
        texture_of_image: HashMap::new(),
        mesh_users: vec![0; gltf.document.meshes().count()],
        parts: Vec::new(),
    };
    for m in gltf.document.nodes().filter_map(|n| n.mesh()) {
        ctx.mesh_users[m.index()] += 1;
    }
    for img in gltf.document.images() {
        let (data, file) = match img.source() {
            gltf::image::Source::View { view, .. } => {
                let buf = ctx.buffers.get(view.buffer().index()).ok_or_else(|| {
                    SceneError::gltf(path, format!("image {} refers to a missing buffer", img.index()))
                })?;
                let slice = buf.get(view.offset()..view.offset() + view.length()).ok_or_else(|| {
                    SceneError::gltf(
                        path,
                        format!("image {}: buffer view lies outside its buffer", img.index()),
                    )
                })?;
                (slice.to_vec(), path.to_path_buf())
            }
            gltf::image::Source::Uri { uri, .. } => load_uri(uri, &base, &format!("image {}", img.index()), path)?,
        };
        let label = if file == path {
            PathBuf::from(format!(
                "{} (image {}{})",
                path.display(),
                img.index(),
                img.name().map(|n| format!(" `{n}`")).unwrap_or_default()
            ))
        } else {
            file.clone()
        };
        ctx.images[img.index()] = Some(decode_texture(&data, &label)?);
    }

    let roots: Vec<gltf::Node> = match gltf.document.default_scene().or_else(|| gltf.document.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            // No scene: every node that is nobody's child is a root.
            let mut is_child = vec![false; gltf.document.nodes().count()];
            for n in gltf.document.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            gltf.document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let axes = if options.y_up {
        DMat4::from_mat3(y_up_to_z_up())
    } else {
        DMat4::IDENTITY
    };
    let mut visited = vec![false; gltf.document.nodes().count()];
    for n in roots {
        walk(&mut ctx, n, axes, None, &mut visited, 0)?;
    }
    Ok(ImportedAsset {
        source: path.to_path_buf(),
        parts: ctx.parts,
        textures: ctx.textures,
    })
}

/// What a node's extras say about it (svdist's export keys).
#[derive(Default, Clone)]
struct NodeInfo {
    class: Option<SemanticClass>,
    instance_id: Option<u16>,
    ego_body: bool,
}

/// What an element's extras say (svdist's export keys); `what` names the element in errors.
fn extras_info(ctx: &Ctx, extras: &gltf::json::Extras, what: &str) -> Result<NodeInfo> {
    let mut info = NodeInfo::default();
    let Some(Value::Object(x)) = extras_of(extras) else {
        return Ok(info);
    };
    if let Some(v) = x.get("class") {
        let name = v.as_str().unwrap_or("");
        info.class = Some(SemanticClass::from_name(name).ok_or_else(|| SceneError::UnknownClass {
            path: ctx.path.to_path_buf(),
            name: v.as_str().map(str::to_string).unwrap_or_else(|| v.to_string()),
            context: format!("extras of {what}"),
        })?);
    } else if let Some(id) = x.get("class_id").and_then(Value::as_u64) {
        info.class =
            Some(
                u8::try_from(id)
                    .ok()
                    .and_then(SemanticClass::from_id)
                    .ok_or_else(|| SceneError::UnknownClass {
                        path: ctx.path.to_path_buf(),
                        name: id.to_string(),
                        context: format!("class_id in extras of {what}"),
                    })?,
            );
    }
    if let Some(id) = x.get("instance_id").and_then(Value::as_u64) {
        info.instance_id = u16::try_from(id).ok().filter(|&i| i > 0);
    }
    info.ego_body = x.get("ego_body").and_then(Value::as_bool).unwrap_or(false);
    Ok(info)
}

fn node_info(ctx: &Ctx, node: &gltf::Node) -> Result<NodeInfo> {
    let node_name = node.name().unwrap_or("");
    extras_info(ctx, node.extras(), &format!("node {} `{node_name}`", node.index()))
}

/// What a node's mesh's extras say, for what the node's own extras leave out (a file whose
/// node extras were dropped, as trimesh drops them when it writes a scene back). The instance
/// id and ego flag count only where the mesh is the node's alone: a mesh instanced by several
/// nodes cannot name one instance.
fn mesh_info(ctx: &Ctx, mesh: &gltf::Mesh) -> Result<NodeInfo> {
    let mesh_name = mesh.name().unwrap_or("");
    let mut info = extras_info(ctx, mesh.extras(), &format!("mesh {} `{mesh_name}`", mesh.index()))?;
    if ctx.mesh_users.get(mesh.index()).copied().unwrap_or(0) > 1 {
        info.instance_id = None;
        info.ego_body = false;
    }
    Ok(info)
}

fn walk(
    ctx: &mut Ctx,
    node: gltf::Node,
    parent: DMat4,
    inherited: Option<SemanticClass>,
    visited: &mut [bool],
    depth: usize,
) -> Result<()> {
    if depth > 128 || visited[node.index()] {
        return Err(SceneError::gltf(
            ctx.path,
            format!("node {} is part of a cycle or nested too deeply", node.index()),
        ));
    }
    visited[node.index()] = true;
    let local = node.transform().matrix();
    let local = DMat4::from_cols_array_2d(&local.map(|c| c.map(f64::from)));
    let world = parent * local;
    if !world.is_finite() || !world.as_mat4().is_finite() {
        return Err(SceneError::gltf(
            ctx.path,
            format!("node {} has a non-finite transform", node.index()),
        ));
    }
    let mut info = node_info(ctx, &node)?;
    let class_here = info.class.or(inherited);
    if let Some(mesh) = node.mesh() {
        let from_mesh = mesh_info(ctx, &mesh)?;
        if info.instance_id.is_none() {
            info.instance_id = from_mesh.instance_id;
        }
        info.ego_body |= from_mesh.ego_body;
        // The node's own class first, then its mesh's, then what the node inherits.
        let class_here = info.class.or(from_mesh.class).or(inherited);
        let node_name = node
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("node{}", node.index()));
        let mesh_name = mesh.name().unwrap_or("").to_string();
        let prims: Vec<_> = mesh.primitives().collect();
        let multi = prims.len() > 1;
        for (k, prim) in prims.into_iter().enumerate() {
            let Some(mut m) = read_primitive(ctx, &prim, mesh.index(), &mesh_name, k)? else {
                continue;
            };
            let material = prim.material();
            let pbr = material.pbr_metallic_roughness();
            let base_color = pbr.base_color_factor();
            let mat_name = material.name().unwrap_or("").to_string();
            if let Some(v) = base_color.iter().find(|v| !(0.0..=1.0).contains(*v)) {
                return Err(SceneError::gltf(
                    ctx.path,
                    format!(
                        "material {} `{mat_name}`: pbrMetallicRoughness.baseColorFactor {base_color:?} has {v}; components must be finite and in [0, 1]",
                        material.index().map_or("(default)".to_string(), |i| i.to_string()),
                    ),
                ));
            }
            let texture = match pbr.base_color_texture() {
                Some(info) => {
                    let img = info.texture().source().index();
                    Some(texture_index(ctx, img)?)
                }
                None => None,
            };
            let class = class_here
                .or_else(|| {
                    ctx.options
                        .class_for(&[node_name.as_str(), mesh_name.as_str(), mat_name.as_str()])
                })
                .unwrap_or(ctx.options.default_class);
            let pose = finish_part(&mut m, world);
            m.validate().map_err(|e| {
                SceneError::gltf(
                    ctx.path,
                    format!(
                        "mesh {} `{mesh_name}` primitive {k} under node {} `{node_name}`: {e} once the node's transform is applied",
                        mesh.index(),
                        node.index()
                    ),
                )
            })?;
            ctx.parts.push(ImportedPart {
                name: if multi {
                    format!("{node_name}#{k}")
                } else {
                    node_name.clone()
                },
                class,
                instance_id: if k == 0 { info.instance_id } else { None },
                ego_body: info.ego_body && k == 0,
                mesh: m,
                base_color,
                texture,
                pose,
            });
        }
    }
    for c in node.children() {
        walk(ctx, c, world, class_here, visited, depth + 1)?;
    }
    Ok(())
}

fn texture_index(ctx: &mut Ctx, image: usize) -> Result<usize> {
    if let Some(&t) = ctx.texture_of_image.get(&image) {
        return Ok(t);
    }
    let tex = ctx
        .images
        .get(image)
        .cloned()
        .flatten()
        .ok_or_else(|| SceneError::gltf(ctx.path, format!("texture refers to missing image {image}")))?;
    ctx.textures.push(tex);
    let i = ctx.textures.len() - 1;
    ctx.texture_of_image.insert(image, i);
    Ok(i)
}

fn read_primitive(
    ctx: &Ctx,
    prim: &gltf::Primitive,
    mesh_index: usize,
    mesh_name: &str,
    k: usize,
) -> Result<Option<Mesh>> {
    use gltf::mesh::Mode;
    let mode = prim.mode();
    if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
        // Points and lines have no surface to render.
        return Ok(None);
    }
    let what = format!("mesh {mesh_index} `{mesh_name}` primitive {k}");
    let buffers = &ctx.buffers;
    let reader = prim.reader(|b| buffers.get(b.index()).map(|v| v.as_slice()));
    let positions: Vec<[f32; 3]> = reader
        .read_positions()
        .ok_or_else(|| {
            SceneError::gltf(
                ctx.path,
                format!("{what}: no POSITION data (or it lies outside its buffer)"),
            )
        })?
        .collect();
    let n = positions.len();
    let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|r| r.collect());
    let uvs: Option<Vec<[f32; 2]>> = reader.read_tex_coords(0).map(|r| r.into_f32().collect());
    let raw: Vec<u32> = match reader.read_indices() {
        Some(r) => r.into_u32().collect(),
        None => {
            if prim.indices().is_some() {
                return Err(SceneError::gltf(
                    ctx.path,
                    format!("{what}: index data lies outside its buffer"),
                ));
            }
            (0..n as u32).collect()
        }
    };
    if let Some(bad) = raw.iter().find(|&&i| i as usize >= n) {
        return Err(SceneError::gltf(
            ctx.path,
            format!("{what}: index {bad} out of range for {n} vertices"),
        ));
    }
    let indices = match mode {
        Mode::Triangles => raw[..raw.len() / 3 * 3].to_vec(),
        Mode::TriangleStrip => {
            let mut out = Vec::new();
            for i in 2..raw.len() {
                if i % 2 == 0 {
                    out.extend_from_slice(&[raw[i - 2], raw[i - 1], raw[i]]);
                } else {
                    out.extend_from_slice(&[raw[i - 1], raw[i - 2], raw[i]]);
                }
            }
            out
        }
        _ => {
            let mut out = Vec::new();
            for i in 2..raw.len() {
                out.extend_from_slice(&[raw[0], raw[i - 1], raw[i]]);
            }
            out
        }
    };
    let have_normals = normals.as_ref().is_some_and(|v| v.len() == n);
    let have_uvs = uvs.as_ref().is_some_and(|v| v.len() == n);
    let mut m = Mesh {
        positions,
        normals: if have_normals {
            normals.unwrap_or_default()
        } else {
            Vec::new()
        },
        uvs: if have_uvs { uvs.unwrap_or_default() } else { Vec::new() },
        indices,
    };
    fill_missing(&mut m, have_normals, have_uvs);
    m.validate()
        .map_err(|e| SceneError::gltf(ctx.path, format!("{what}: {e}")))?;
    Ok(Some(m))
}
