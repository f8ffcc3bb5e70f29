//! Built-in procedural assets. Each builder returns one mesh whose UVs point into the cells of
//! one atlas texture (see `textures`), so that an object is one instance with one material.
//!
//! Local frames follow ISO 8855 like the vehicle frame: x forward, y left, z up, origin on the
//! ground at the centre of the footprint (the ego body is the exception: its origin is below the
//! rear axle, as the vehicle frame demands).

use glam::{Quat, Vec3};

use crate::mesh::{BoxUv, Mesh, UvRect};
use crate::textures::atlas_cell;

mod cycle;
mod furniture;
mod person;
mod vehicle;

pub use cycle::{RiderMount, bicycle, motorcycle};
pub use furniture::{SignKind, building, ground_rect, light_pole, sign_plate, sign_post, tiled_box, tree};
pub use person::{PersonPose, person};
pub use vehicle::{VehicleParams, VehicleStyle, ego_body, vehicle};

fn cell(i: usize) -> BoxUv {
    BoxUv::cell(atlas_cell(i))
}

fn bx(min: Vec3, max: Vec3, c: usize) -> Mesh {
    Mesh::box_between(min, max, cell(c))
}

/// A wheel with its axis along y, centred on the origin: tread on the rolling surface, a wheel
/// face (tyre ring and rim) on both sides.
fn wheel(radius: f32, width: f32, segments: u32, tread: UvRect, face: UvRect) -> Mesh {
    let mut m = Mesh::frustum(radius, radius, width, segments, false).with_uv_rect(tread);
    let disc = Mesh::disc(radius, segments).with_uv_rect(face);
    m.append(&disc.translated(Vec3::new(0.0, 0.0, width * 0.5)));
    m.append(&disc.clone().flipped().translated(Vec3::new(0.0, 0.0, -width * 0.5)));
    // Cylinder axis z → y.
    m.placed(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2), Vec3::ZERO)
}
