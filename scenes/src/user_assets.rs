//! The user's own assets: files listed in the config, imported once per scene, normalised (z
//! up, facing +x, metres, standing on the ground, centred on the footprint) and placed by the
//! generators in place of, or next to, the built-in procedural assets of their class.

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

use glam::{Affine3A, Quat, Vec3};

use crate::class::SemanticClass;
use crate::config::{SceneConfig, glob_match};
use crate::error::{Result, SceneError};
use crate::import::{ImportOptions, ImportedAsset, import_asset};
use crate::material::Material;
use crate::scene::Scene;
use crate::textures::{Pattern, bake};

#[derive(Clone, Debug)]
pub struct ProtoPart {
    pub class: SemanticClass,
    pub mesh: usize,
    pub material: usize,
}

/// An asset ready to place: one instance per part, all sharing the placement's motion.
#[derive(Clone, Debug)]
pub struct Prototype {
    pub name: String,
    pub parts: Vec<ProtoPart>,
    /// Extent of the normalised asset (length, width, height).
    pub size: Vec3,
}

struct Loaded {
    class: SemanticClass,
    name: String,
    asset: ImportedAsset,
    size: Vec3,
}

#[derive(Default)]
pub struct UserAssets {
    loaded: Vec<Loaded>,
    protos: HashMap<SemanticClass, Vec<Prototype>>,
    replace: HashSet<SemanticClass>,
}

fn expand(base: &std::path::Path, rel: &std::path::Path, config: &SceneConfig) -> Result<Vec<PathBuf>> {
    let full = base.join(rel);
    let name = full
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if !name.contains('*') && !name.contains('?') {
        return Ok(vec![full]);
    }
    let dir = full.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let entries = std::fs::read_dir(&dir).map_err(|e| SceneError::io(&dir, e))?;
    let mut out: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| glob_match(&name, &n.to_string_lossy())))
        .collect();
    // Directory order differs between file systems; sorting keeps scenes reproducible.
    out.sort();
    if out.is_empty() {
        return Err(SceneError::config(
            config.source.clone().unwrap_or_else(|| "<scene config>".into()),
            format!("assets.files entry `{}` matches no file", full.display()),
        ));
    }
    Ok(out)
}

impl UserAssets {
    pub fn load(config: &SceneConfig) -> Result<UserAssets> {
        let a = &config.assets;
        let mut out = UserAssets::default();
        for c in &a.replace_builtin {
            out.replace.insert(config.class(c, "assets.replace_builtin")?);
        }
        if a.files.is_empty() {
            return Ok(out);
        }
        let base = config.asset_folder().unwrap_or_else(|| {
            config
                .source
                .as_ref()
                .filter(|p| p.is_file())
                .and_then(|p| p.parent().map(|p| p.to_path_buf()))
                .unwrap_or_default()
        });
        let patterns = config.class_patterns()?;
        for f in &a.files {
            let class = config.class(&f.class, "assets.files")?;
            for path in expand(&base, &f.path, config)? {
                let options = ImportOptions {
                    patterns: patterns.clone(),
                    default_class: class,
                    y_up: !f.z_up,
                };
                let mut asset = import_asset(&path, &options)?;
                let size = normalise(&mut asset, f.scale as f32, f.yaw_deg as f32);
                for p in &asset.parts {
                    p.mesh.validate().map_err(|e| SceneError::Asset {
                        path: path.clone(),
                        message: format!(
                            "part `{}`: {e} once scaled by {} and turned by {}° (assets.files entry `{}`)",
                            p.name,
                            f.scale,
                            f.yaw_deg,
                            f.path.display()
                        ),
                    })?;
                }
                let name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                out.loaded.push(Loaded {
                    class,
                    name,
                    asset,
                    size,
                });
            }
        }
        Ok(out)
    }

    /// Adds the imported meshes, materials and textures to the scene once; placements share
    /// them.
    pub fn install(mut self, scene: &mut Scene) -> UserAssets {
        let mut generic = None;
        for l in std::mem::take(&mut self.loaded) {
            let tex_base = scene.textures.len();
            scene.textures.extend(l.asset.textures);
            let mut parts = Vec::new();
            for p in l.asset.parts {
                let texture = match p.texture {
                    Some(t) => tex_base + t,
                    None => {
                        *generic.get_or_insert_with(|| scene.add_texture(bake(Pattern::Generic, 64).as_ref().clone()))
                    }
                };
                let material = scene.add_material(Material {
                    base_color: p.base_color,
                    texture,
                });
                let mesh = scene.add_mesh(p.mesh);
                parts.push(ProtoPart {
                    class: p.class,
                    mesh,
                    material,
                });
            }
            self.protos.entry(l.class).or_default().push(Prototype {
                name: l.name,
                parts,
                size: l.size,
            });
        }
        self
    }

    pub fn of_class(&self, class: SemanticClass) -> &[Prototype] {
        self.protos.get(&class).map_or(&[], |v| v.as_slice())
    }

    pub fn replaces(&self, class: SemanticClass) -> bool {
        self.replace.contains(&class)
    }
}

/// Bakes every part's pose, the scale and the yaw into the vertices and moves the asset so that
/// it stands on z = 0 centred on its footprint. Returns its size.
fn normalise(asset: &mut ImportedAsset, scale: f32, yaw_deg: f32) -> Vec3 {
    let rot = Quat::from_rotation_z(yaw_deg.to_radians());
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    for p in &mut asset.parts {
        let pose = p.pose.to_mat4().as_mat4();
        let m =
            Affine3A::from_scale_rotation_translation(Vec3::splat(scale), rot, Vec3::ZERO) * Affine3A::from_mat4(pose);
        p.mesh = p.mesh.transformed(&m);
        p.pose = svdist_camera::Pose::IDENTITY;
        if let Some([a, b]) = p.mesh.bounds() {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    if lo.x > hi.x {
        return Vec3::ZERO;
    }
    let shift = Vec3::new(-(lo.x + hi.x) * 0.5, -(lo.y + hi.y) * 0.5, -lo.z);
    for p in &mut asset.parts {
        p.mesh = p.mesh.translated(shift);
    }
    hi - lo
}
