//! Wavefront OBJ + MTL import via `tobj`: one part per object/group and material, with the
//! diffuse colour (Kd, dissolve) and diffuse texture (map_Kd).

use std::cell::RefCell;
use std::collections::HashMap;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use glam::DMat4;

use super::common::{
    ImportOptions, ImportedAsset, ImportedPart, decode_texture, fill_missing, finish_part, read_file, y_up_to_z_up,
};
use crate::error::{Result, SceneError, catch_panic, quietly};
use crate::mesh::Mesh;

pub fn import_obj(path: &Path, options: &ImportOptions) -> Result<ImportedAsset> {
    let bytes = read_file(path)?;
    catch_panic(
        path,
        |p, m| SceneError::Obj { path: p, message: m },
        || import_bytes(&bytes, path, options),
    )
}

/// Every number of a material must be finite; the ones svdist uses must be in range: the diffuse
/// colour `Kd` and the dissolve `d` (alpha) in [0, 1]. The error names the .mtl file, the material
/// and the key.
fn check_material(m: &tobj::Material, file: &Path) -> Result<()> {
    let bad = |key: &str, problem: String| {
        Err(SceneError::obj(
            file,
            format!("MTL material `{}`: `{key}` {problem}", m.name),
        ))
    };
    let unit = |key: &str, v: &[f32]| -> Result<()> {
        if v.iter().all(|x| (0.0..=1.0).contains(x)) {
            Ok(())
        } else {
            bad(key, format!("is {v:?}; it must be finite and in [0, 1]"))
        }
    };
    let finite = |key: &str, v: &[f32]| -> Result<()> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            bad(key, format!("is {v:?}; it must be finite"))
        }
    };
    if let Some(v) = m.diffuse {
        unit("Kd", &v)?;
    }
    if let Some(v) = m.dissolve {
        unit("d", &[v])?;
    }
    if let Some(v) = m.ambient {
        finite("Ka", &v)?;
    }
    if let Some(v) = m.specular {
        finite("Ks", &v)?;
    }
    if let Some(v) = m.shininess {
        finite("Ns", &[v])?;
    }
    if let Some(v) = m.optical_density {
        finite("Ni", &[v])?;
    }
    Ok(())
}

fn import_bytes(bytes: &[u8], path: &Path, options: &ImportOptions) -> Result<ImportedAsset> {
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    // tobj reports a failed MTL only as "failed to open"; keep the real error and file name.
    let mtl_error: RefCell<Option<SceneError>> = RefCell::new(None);
    let mtl_dirs: RefCell<Vec<PathBuf>> = RefCell::new(Vec::new());
    let load = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let mut reader = BufReader::new(bytes);
    let (models, materials) = tobj::load_obj_buf(&mut reader, &load, |mtl_path| {
        let file = base.join(mtl_path);
        match std::fs::read(&file) {
            Ok(data) => {
                mtl_dirs
                    .borrow_mut()
                    .push(file.parent().map(Path::to_path_buf).unwrap_or_default());
                // tobj panics on some malformed lines (`Kd 1 1`); name the .mtl, not the .obj.
                let loaded = quietly(|| tobj::load_mtl_buf(&mut BufReader::new(data.as_slice())))
                    .unwrap_or(Err(tobj::LoadError::MaterialParseError));
                let checked = loaded
                    .map_err(|e| SceneError::obj(&file, format!("MTL: {e}")))
                    .and_then(|r| {
                        for m in &r.0 {
                            check_material(m, &file)?;
                        }
                        Ok(r)
                    });
                checked.map_err(|e| {
                    *mtl_error.borrow_mut() = Some(e);
                    tobj::LoadError::MaterialParseError
                })
            }
            Err(e) => {
                *mtl_error.borrow_mut() = Some(SceneError::io(&file, e));
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    })
    .map_err(|e| SceneError::obj(path, e.to_string()))?;
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let materials = materials.map_err(|e| SceneError::obj(path, format!("MTL: {e}")))?;
    let mtl_dir = mtl_dirs.into_inner().into_iter().next().unwrap_or(base.clone());

    let mut textures = Vec::new();
    let mut texture_of: HashMap<PathBuf, usize> = HashMap::new();
    let mut mat_info = Vec::new();
    for m in &materials {
        let d = m.diffuse.unwrap_or([0.8, 0.8, 0.8]);
        let alpha = m.dissolve.unwrap_or(1.0);
        let tex = match m.diffuse_texture.as_deref().filter(|t| !t.trim().is_empty()) {
            Some(t) => {
                // map_Kd may carry options (-s, -o …); the file name is the last token.
                let name = t.split_whitespace().last().unwrap_or(t);
                let file = mtl_dir.join(name.replace('\\', "/"));
                if let Some(&i) = texture_of.get(&file) {
                    Some(i)
                } else {
                    let data = read_file(&file)?;
                    textures.push(decode_texture(&data, &file)?);
                    texture_of.insert(file, textures.len() - 1);
                    Some(textures.len() - 1)
                }
            }
            None => None,
        };
        mat_info.push(([d[0], d[1], d[2], alpha], tex, m.name.clone()));
    }

    let axes = if options.y_up {
        DMat4::from_mat3(y_up_to_z_up())
    } else {
        DMat4::IDENTITY
    };
    let mut parts = Vec::new();
    for model in models {
        let mm = &model.mesh;
        let n = mm.positions.len() / 3;
        if let Some(bad) = mm.indices.iter().find(|&&i| i as usize >= n) {
            return Err(SceneError::obj(
                path,
                format!("object `{}`: index {bad} out of range for {n} vertices", model.name),
            ));
        }
        if mm.indices.is_empty() {
            continue;
        }
        let positions: Vec<[f32; 3]> = mm.positions.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let have_normals = mm.normals.len() == mm.positions.len();
        let have_uvs = mm.texcoords.len() / 2 == n && n > 0;
        let mut mesh = Mesh {
            positions,
            normals: if have_normals {
                mm.normals.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
            } else {
                Vec::new()
            },
            // OBJ's v runs up from the bottom of the image; ours runs down from the top.
            uvs: if have_uvs {
                mm.texcoords.chunks_exact(2).map(|c| [c[0], 1.0 - c[1]]).collect()
            } else {
                Vec::new()
            },
            indices: mm.indices.clone(),
        };
        fill_missing(&mut mesh, have_normals, have_uvs);
        mesh.validate()
            .map_err(|e| SceneError::obj(path, format!("object `{}`: {e}", model.name)))?;
        let (base_color, texture, mat_name) = match mm.material_id.and_then(|i| mat_info.get(i)) {
            Some((c, t, name)) => (*c, *t, name.clone()),
            None => ([0.8, 0.8, 0.8, 1.0], None, String::new()),
        };
        let class = options
            .class_for(&[model.name.as_str(), mat_name.as_str()])
            .unwrap_or(options.default_class);
        let pose = finish_part(&mut mesh, axes);
        parts.push(ImportedPart {
            name: model.name.clone(),
            class,
            instance_id: None,
            ego_body: false,
            mesh,
            base_color,
            texture,
            pose,
        });
    }
    Ok(ImportedAsset {
        source: path.to_path_buf(),
        parts,
        textures,
    })
}
