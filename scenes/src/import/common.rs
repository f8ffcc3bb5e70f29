//! What the glTF and OBJ importers produce and the steps they share: class resolution, texture
//! decoding, axis conversion. Both importers depend on this module only, not on each other.

use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DQuat, DVec3, Vec2, Vec3};
use svdist_camera::Pose;

use crate::class::SemanticClass;
use crate::config::glob_match;
use crate::error::{Result, SceneError};
use crate::material::Texture;
use crate::mesh::Mesh;

/// One primitive of an imported file: a mesh in its node's frame and the node's pose.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedPart {
    /// Node name (glTF) or object name (OBJ), with the primitive index when a node has several.
    pub name: String,
    pub class: SemanticClass,
    /// From glTF extras `instance_id` (svdist's own exports).
    pub instance_id: Option<u16>,
    /// From glTF extras `ego_body` (svdist's own exports).
    pub ego_body: bool,
    pub mesh: Mesh,
    /// Linear RGBA factor.
    pub base_color: [f32; 4],
    /// Index into `ImportedAsset::textures`; `None` when the file gives no texture.
    pub texture: Option<usize>,
    /// Node → asset root, in svdist's axes (z up).
    pub pose: Pose,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ImportedAsset {
    pub source: PathBuf,
    pub parts: Vec<ImportedPart>,
    pub textures: Vec<Texture>,
}

/// How to interpret a file.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// Name patterns giving classes, tried in order against node, mesh, object, group and
    /// material names; a glTF node's extras win over them.
    pub patterns: Vec<(String, SemanticClass)>,
    /// Class for parts that nothing else classifies.
    pub default_class: SemanticClass,
    /// The file's up axis is +y (glTF by its spec; most OBJ exporters). Converted to z up with
    /// glTF's forward (+z) becoming svdist's forward (+x).
    pub y_up: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            patterns: Vec::new(),
            default_class: SemanticClass::Void,
            y_up: true,
        }
    }
}

impl ImportOptions {
    pub(crate) fn class_for(&self, names: &[&str]) -> Option<SemanticClass> {
        for (pattern, class) in &self.patterns {
            if names.iter().any(|n| !n.is_empty() && glob_match(pattern, n)) {
                return Some(*class);
            }
        }
        None
    }
}

/// glTF/OBJ axes (x left, y up, z forward) → svdist axes (x forward, y left, z up).
pub(crate) fn y_up_to_z_up() -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 0.0),
    )
}

/// Splits a node's world matrix into a rigid pose, baking any scale, shear or mirroring into the
/// mesh so that `Pose` (rotation + translation) stays exact for the common rigid case.
pub(crate) fn finish_part(mesh: &mut Mesh, m: DMat4) -> Pose {
    let lin = DMat3::from_mat4(m);
    let t = m.w_axis.truncate();
    let ortho = (lin.transpose() * lin - DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .all(|v| v.abs() < 1e-5);
    if ortho && lin.determinant() > 0.0 {
        return Pose::new(DQuat::from_mat3(&lin), t);
    }
    let l = lin.as_mat3();
    let affine = glam::Affine3A::from_mat3(l);
    *mesh = mesh.transformed(&affine);
    Pose::new(DQuat::IDENTITY, t)
}

/// Flat normals for meshes that come without them, and box-projected UVs (1 m per repeat) for
/// meshes without texture coordinates, so that every imported surface can still be textured.
pub(crate) fn fill_missing(mesh: &mut Mesh, have_normals: bool, have_uvs: bool) {
    if !have_normals {
        let mut acc = vec![Vec3::ZERO; mesh.positions.len()];
        for t in mesh.indices.chunks_exact(3) {
            let p = [0, 1, 2].map(|k| Vec3::from(mesh.positions[t[k] as usize]));
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            for &i in t {
                acc[i as usize] += n;
            }
        }
        mesh.normals = acc
            .into_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Z).into())
            .collect();
    }
    if !have_uvs {
        mesh.uvs = mesh
            .positions
            .iter()
            .zip(&mesh.normals)
            .map(|(p, n)| {
                let (p, n) = (Vec3::from(*p), Vec3::from(*n).abs());
                let uv = if n.x >= n.y && n.x >= n.z {
                    Vec2::new(p.y, -p.z)
                } else if n.y >= n.z {
                    Vec2::new(p.x, -p.z)
                } else {
                    Vec2::new(p.x, -p.y)
                };
                uv.into()
            })
            .collect();
    }
}

pub(crate) fn decode_texture(bytes: &[u8], path: &Path) -> Result<Texture> {
    let img = image::load_from_memory(bytes).map_err(|e| SceneError::texture(path, e.to_string()))?;
    let rgba = img.to_rgba8();
    let (width, height) = rgba.dimensions();
    if width == 0 || height == 0 {
        return Err(SceneError::texture(path, "image has zero size"));
    }
    Ok(Texture {
        width,
        height,
        rgba8: rgba.into_raw(),
    })
}

pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| SceneError::io(path, e))
}
