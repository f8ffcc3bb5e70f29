//! glTF 2.0 and OBJ import: what the importers produce (`common`), one module per format
//! ([`gltf`], [`obj`]), and the entry points that pick the importer by extension and turn an
//! imported file into a scene.

mod common;
pub mod gltf;
pub mod obj;

use std::path::Path;

pub(crate) use common::y_up_to_z_up;
pub use common::{ImportOptions, ImportedAsset, ImportedPart};

use crate::ego::{Ego, Trajectory};
use crate::error::{Result, SceneError};
use crate::material::Material;
use crate::motion::Motion;
use crate::scene::Scene;
use crate::textures::{Pattern, bake};

/// Imports a .gltf, .glb or .obj file by its extension.
pub fn import_asset(path: &Path, options: &ImportOptions) -> Result<ImportedAsset> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "gltf" | "glb" => gltf::import_gltf(path, options),
        "obj" => obj::import_obj(path, options),
        _ => Err(SceneError::gltf(
            path,
            "unsupported file type (expected .gltf, .glb or .obj)",
        )),
    }
}

/// Imports a file as a static scene: one instance per primitive at its node's pose, classes and
/// instance ids from svdist's extras where present (so an exported scene comes back with the
/// same ids), else from the options and fresh ids. Surfaces without a texture get a neutral
/// procedural grain texture.
pub fn import_scene(path: &Path, options: &ImportOptions) -> Result<Scene> {
    let asset = import_asset(path, options)?;
    asset_to_scene(asset)
}

pub(crate) fn asset_to_scene(asset: ImportedAsset) -> Result<Scene> {
    let mut scene = Scene::empty();
    scene.textures = asset.textures;
    let mut generic = None;
    let mut used = std::collections::HashSet::new();
    for p in &asset.parts {
        if let Some(id) = p.instance_id
            && (id == 0 || !used.insert(id))
        {
            return Err(SceneError::gltf(
                &asset.source,
                format!("instance id {id} of `{}` is 0 or used twice", p.name),
            ));
        }
    }
    for p in &asset.parts {
        p.mesh
            .validate()
            .map_err(|e| SceneError::asset(&asset.source, format!("part `{}`: {e}", p.name)))?;
        if !p.pose.rotation.is_finite() || !p.pose.translation.is_finite() || !p.pose.translation.as_vec3().is_finite()
        {
            return Err(SceneError::asset(
                &asset.source,
                format!("part `{}`: its node's pose is not finite", p.name),
            ));
        }
        if let Some(v) = p.base_color.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            return Err(SceneError::asset(
                &asset.source,
                format!("part `{}`: base colour component {v} is not in [0, 1]", p.name),
            ));
        }
    }
    let source = asset.source.clone();
    let mut next = used.iter().copied().max().unwrap_or(0) as u32 + 1;
    for p in asset.parts {
        let texture = match p.texture {
            Some(t) => t,
            None => *generic.get_or_insert_with(|| {
                scene.textures.push(bake(Pattern::Generic, 64).as_ref().clone());
                scene.textures.len() - 1
            }),
        };
        let material = scene.add_material(Material {
            base_color: p.base_color,
            texture,
        });
        let mesh = scene.add_mesh(p.mesh);
        let id = match p.instance_id {
            Some(id) => id,
            None => {
                let id =
                    u16::try_from(next).map_err(|_| SceneError::gltf(&asset.source, "more than 65535 primitives"))?;
                next += 1;
                id
            }
        };
        scene.instances.push(crate::scene::Instance {
            id,
            class: p.class,
            mesh,
            material,
            motion: Motion::Static(p.pose),
            name: p.name,
        });
        if p.ego_body {
            scene.ego = Ego {
                trajectory: Trajectory::stationary(p.pose),
                body: scene.instances.len() - 1,
            };
        }
    }
    scene
        .validate()
        .map_err(|e| SceneError::asset(&source, e.to_string()))?;
    Ok(scene)
}
