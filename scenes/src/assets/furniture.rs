//! Signs and street furniture (sign plates and posts, light poles), trees, buildings, and the
//! tiled boxes and ground rectangles of the static scenery.

use glam::{Quat, Vec2, Vec3};

use crate::mesh::{BoxUv, Mesh, UvRect};
use crate::textures::{atlas_cell, sign_cell, tree_cell};

use super::{bx, cell};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SignKind {
    SpeedLimit,
    NoEntry,
    Warning,
    Parking,
    Stop,
    Crossing,
}

impl SignKind {
    pub const ALL: [SignKind; 6] = [
        SignKind::SpeedLimit,
        SignKind::NoEntry,
        SignKind::Warning,
        SignKind::Parking,
        SignKind::Stop,
        SignKind::Crossing,
    ];
}

/// A convex plate outline in the y–z plane extruded along x: the front face (+x) shows the atlas
/// cell, back and rim the galvanised back.
fn plate(outline: &[Vec2], thickness: f32, front: UvRect, back: UvRect) -> Mesh {
    let (lo, hi) = outline
        .iter()
        .fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(a, b), p| {
            (a.min(*p), b.max(*p))
        });
    let size = (hi - lo).max(Vec2::splat(1e-4));
    let uv_of = |p: Vec2| Vec2::new((p.x - lo.x) / size.x, (hi.y - p.y) / size.y);
    let mut m = Mesh::new();
    let x1 = thickness * 0.5;
    let x0 = -x1;
    let centre = outline.iter().copied().sum::<Vec2>() / outline.len() as f32;
    let n = outline.len() as u32;
    // Front (+x): seen from +x, +y is to the right, so counter-clockwise in (y, z) is
    // counter-clockwise seen from the front.
    let fc = m.push_vertex(Vec3::new(x1, centre.x, centre.y), Vec3::X, front.map(uv_of(centre)));
    for p in outline {
        m.push_vertex(Vec3::new(x1, p.x, p.y), Vec3::X, front.map(uv_of(*p)));
    }
    for k in 0..n {
        m.push_triangle(fc, fc + 1 + k, fc + 1 + (k + 1) % n);
    }
    let bc = m.push_vertex(Vec3::new(x0, centre.x, centre.y), -Vec3::X, back.map(Vec2::splat(0.5)));
    for p in outline {
        m.push_vertex(Vec3::new(x0, p.x, p.y), -Vec3::X, back.map(uv_of(*p)));
    }
    for k in 0..n {
        m.push_triangle(bc, bc + 1 + (k + 1) % n, bc + 1 + k);
    }
    for k in 0..outline.len() {
        let (a, b) = (outline[k], outline[(k + 1) % outline.len()]);
        m.push_quad(
            [
                Vec3::new(x0, a.x, a.y),
                Vec3::new(x0, b.x, b.y),
                Vec3::new(x1, b.x, b.y),
                Vec3::new(x1, a.x, a.y),
            ],
            [
                back.map(Vec2::new(0.0, 0.0)),
                back.map(Vec2::new(1.0, 0.0)),
                back.map(Vec2::new(1.0, 1.0)),
                back.map(Vec2::new(0.0, 1.0)),
            ],
        );
    }
    m
}

fn polygon(n: usize, radius: f32, phase: f32) -> Vec<Vec2> {
    (0..n)
        .map(|k| {
            let a = phase + k as f32 / n as f32 * std::f32::consts::TAU;
            Vec2::new(a.cos(), a.sin()) * radius
        })
        .collect()
}

/// A sign plate centred at the origin, its face towards +x.
pub fn sign_plate(kind: SignKind) -> Mesh {
    use sign_cell::*;
    let back = atlas_cell(BACK);
    let (outline, c) = match kind {
        SignKind::SpeedLimit => (polygon(24, 0.3, 0.0), SPEED_LIMIT),
        SignKind::NoEntry => (polygon(24, 0.3, 0.0), NO_ENTRY),
        SignKind::Stop => (polygon(8, 0.37, std::f32::consts::PI / 8.0), STOP),
        SignKind::Warning => (
            vec![Vec2::new(-0.45, -0.26), Vec2::new(0.45, -0.26), Vec2::new(0.0, 0.52)],
            WARNING,
        ),
        SignKind::Parking => (square(0.3), PARKING),
        SignKind::Crossing => (square(0.3), CROSSING),
    };
    plate(&outline, 0.02, atlas_cell(c), back)
}

fn square(h: f32) -> Vec<Vec2> {
    vec![Vec2::new(-h, -h), Vec2::new(h, -h), Vec2::new(h, h), Vec2::new(-h, h)]
}

/// A sign post from the ground to `height`, standing behind the plate (at −x).
pub fn sign_post(height: f32) -> Mesh {
    Mesh::cylinder(0.03, height, 10, true)
        .with_uv_rect(atlas_cell(sign_cell::POLE))
        .translated(Vec3::new(-0.04, 0.0, height * 0.5))
}

/// A street light: concrete base, tapered mast, an arm towards +x and a lamp.
pub fn light_pole(height: f32) -> Mesh {
    use sign_cell::*;
    let mut m = Mesh::cylinder(0.18, 0.4, 12, true)
        .with_uv_rect(atlas_cell(CONCRETE))
        .translated(Vec3::new(0.0, 0.0, 0.2));
    m.append(
        &Mesh::frustum(0.085, 0.05, height, 12, true)
            .with_uv_rect(atlas_cell(POLE))
            .translated(Vec3::new(0.0, 0.0, height * 0.5)),
    );
    let top = Vec3::new(0.0, 0.0, height - 0.1);
    let end = Vec3::new(1.4, 0.0, height + 0.15);
    m.append(&Mesh::beam(top, end, 0.07, 0.07, cell(POLE)));
    m.append(&bx(
        end + Vec3::new(-0.35, -0.14, -0.12),
        end + Vec3::new(0.2, 0.14, 0.0),
        POLE,
    ));
    m.append(&bx(
        end + Vec3::new(-0.3, -0.1, -0.14),
        end + Vec3::new(0.15, 0.1, -0.12),
        LAMP,
    ));
    m
}

/// A deciduous tree: trunk and two to three overlapping crown spheres.
pub fn tree(height: f32, crown_lobes: u32, lean: Vec2) -> Mesh {
    use tree_cell::*;
    let trunk_h = height * 0.5;
    let mut m = Mesh::frustum(
        0.05 * height.sqrt() * 0.9,
        0.04 * height.sqrt() * 0.7,
        trunk_h,
        10,
        false,
    )
    .with_uv_rect(atlas_cell(BARK))
    .translated(Vec3::new(0.0, 0.0, trunk_h * 0.5));
    let crown_r = height * 0.27;
    let centre = Vec3::new(lean.x, lean.y, height - crown_r);
    let lobes = crown_lobes.clamp(1, 3);
    for k in 0..lobes {
        let a = k as f32 * 2.1;
        let off = if lobes == 1 {
            Vec3::ZERO
        } else {
            Vec3::new(a.cos(), a.sin(), -0.3 * k as f32) * crown_r * 0.45
        };
        let r = crown_r * (1.0 - 0.15 * k as f32);
        let c = if k % 2 == 0 { FOLIAGE } else { FOLIAGE_LIGHT };
        m.append(
            &Mesh::uv_sphere(r, 12, 8, false)
                .with_uv_rect(atlas_cell(c))
                .transformed(&glam::Affine3A::from_scale_rotation_translation(
                    Vec3::new(1.0, 1.0, 0.85),
                    Quat::IDENTITY,
                    centre + off,
                )),
        );
    }
    m
}

/// A building block: a box whose walls tile the facade texture (one window bay per
/// `bay_width`, one storey per `storey_height`), base on the ground.
pub fn building(size: Vec3, bay_width: f32, storey_height: f32) -> Mesh {
    let mut m = Mesh::box_between(
        Vec3::new(-size.x * 0.5, -size.y * 0.5, 0.0),
        Vec3::new(size.x * 0.5, size.y * 0.5, size.z),
        BoxUv::Tiled {
            metres_per_repeat: [bay_width, storey_height],
        },
    );
    // The roof (last face) takes a window-free patch of wall rather than rows of windows.
    let roof = UvRect {
        min: [0.03, 0.76],
        max: [0.2, 0.9],
    };
    let n = m.uvs.len();
    for (k, uv) in m.uvs[n - 4..].iter_mut().enumerate() {
        let corner = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]][k];
        *uv = roof.map(Vec2::from(corner)).into();
    }
    m
}

/// A hedge or any box tiled with a texture of `repeat` metres.
pub fn tiled_box(min: Vec3, max: Vec3, repeat: [f32; 2]) -> Mesh {
    Mesh::box_between(
        min,
        max,
        BoxUv::Tiled {
            metres_per_repeat: repeat,
        },
    )
}

/// A flat rectangle on the ground (z = `z`) with UVs in metres / `repeat`.
pub fn ground_rect(min: Vec2, max: Vec2, z: f32, repeat: f32) -> Mesh {
    let size = max - min;
    let centre = (min + max) * 0.5;
    // Subdivide very large planes so that no triangle spans more than ~50 m; rasterisers clip
    // huge triangles with less precision.
    let nx = (size.x / 50.0).ceil().max(1.0) as u32;
    let ny = (size.y / 50.0).ceil().max(1.0) as u32;
    let mut m = Mesh::plane_subdivided(size.x, size.y, nx, ny);
    for (p, uv) in m.positions.iter_mut().zip(m.uvs.iter_mut()) {
        p[0] += centre.x;
        p[1] += centre.y;
        p[2] = z;
        *uv = [p[0] / repeat, -p[1] / repeat];
    }
    m
}
