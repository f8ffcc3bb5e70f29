//! Passenger vehicles (sedan, hatchback, SUV, van) and the ego vehicle's body, their UVs in the
//! cells of [`Pattern::VehicleAtlas`](crate::textures::Pattern::VehicleAtlas).

use glam::{Vec2, Vec3};

use crate::mesh::{BoxUv, Mesh};
use crate::textures::{atlas_cell, vehicle_cell};

use super::{bx, wheel};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VehicleStyle {
    Sedan,
    Hatchback,
    Suv,
    Van,
}

impl VehicleStyle {
    pub fn from_name(s: &str) -> Option<VehicleStyle> {
        Some(match s {
            "sedan" => VehicleStyle::Sedan,
            "hatchback" => VehicleStyle::Hatchback,
            "suv" => VehicleStyle::Suv,
            "van" => VehicleStyle::Van,
            _ => return None,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleParams {
    pub length: f32,
    pub width: f32,
    pub height: f32,
    pub style: VehicleStyle,
    /// Axle positions along x relative to the footprint centre; `None` for the style's default
    /// overhangs.
    pub axles: Option<(f32, f32)>,
    pub wheel_radius: Option<f32>,
    /// Mirrors, plates: off for the ego body, whose cameras sit where mirrors would be.
    pub details: bool,
}

impl VehicleParams {
    pub fn new(length: f32, width: f32, height: f32, style: VehicleStyle) -> Self {
        VehicleParams {
            length,
            width,
            height,
            style,
            axles: None,
            wheel_radius: None,
            details: true,
        }
    }
}

/// A car or van: lower body with wheel arches, a tapered glass cabin, four wheels, lights,
/// bumpers, plates and mirrors; about 600 triangles.
pub fn vehicle(p: &VehicleParams) -> Mesh {
    use vehicle_cell::*;
    let (l, w, h) = (p.length, p.width, p.height);
    let (hl, hw) = (l * 0.5, w * 0.5);
    // (clearance, belt fraction, cabin bottom x0..x1, cabin top x0..x1) as fractions of length.
    let (clear, belt_f, cb, ct, r_default): (f32, f32, (f32, f32), (f32, f32), f32) = match p.style {
        VehicleStyle::Sedan => (0.15, 0.60, (-0.33, 0.17), (-0.22, 0.02), 0.31),
        VehicleStyle::Hatchback => (0.15, 0.60, (-0.46, 0.13), (-0.42, -0.04), 0.30),
        VehicleStyle::Suv => (0.21, 0.58, (-0.45, 0.16), (-0.43, -0.02), 0.36),
        VehicleStyle::Van => (0.17, 0.46, (-0.49, 0.30), (-0.49, 0.20), 0.33),
    };
    let r = p.wheel_radius.unwrap_or(r_default * (0.85 + 0.15 * h / 1.5));
    let belt = (h * belt_f).max(2.0 * r + 0.15).min(h - 0.3);
    let (xr, xf) = p
        .axles
        .unwrap_or((-hl + 0.8 + 0.1 * l / 4.5, hl - 0.85 - 0.05 * l / 4.5));
    let ra = r + 0.05;
    let nose_drop = match p.style {
        VehicleStyle::Van => 0.05,
        _ => 0.12,
    };
    let x_c1 = ct.1.max(cb.1) * l;

    // Lower body: a profile along x (bottom follows the wheel arches, top slopes down over the
    // bonnet) extruded across the width.
    let mut xs: Vec<f32> = vec![-hl, hl, x_c1];
    for xa in [xr, xf] {
        for k in 0..=8 {
            xs.push(xa - ra + 2.0 * ra * k as f32 / 8.0);
        }
    }
    xs.retain(|x| *x >= -hl && *x <= hl);
    xs.sort_by(f32::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() < 1e-4);
    let bottom = |x: f32| {
        let mut z: f32 = clear;
        for xa in [xr, xf] {
            let d = x - xa;
            if d.abs() < ra {
                z = z.max(r + (ra * ra - d * d).max(0.0).sqrt() * 0.9);
            }
        }
        z.min(belt - 0.05)
    };
    let top = |x: f32| {
        if x > x_c1 {
            belt - nose_drop * (x - x_c1) / (hl - x_c1).max(1e-3)
        } else {
            belt
        }
    };
    let side = atlas_cell(PAINT_SIDE);
    let paint = atlas_cell(PAINT);
    let under = atlas_cell(UNDERBODY);
    let mut m = Mesh::new();
    let v_of = |z: f32| ((belt - z) / (belt - clear)).clamp(0.0, 1.0);
    for win in xs.windows(2) {
        let (x0, x1) = (win[0], win[1]);
        let (b0, b1, t0, t1) = (bottom(x0), bottom(x1), top(x0), top(x1));
        let (u0, u1) = ((x0 + hl) / l, (x1 + hl) / l);
        // Right side (−y).
        m.push_quad(
            [
                Vec3::new(x0, -hw, b0),
                Vec3::new(x1, -hw, b1),
                Vec3::new(x1, -hw, t1),
                Vec3::new(x0, -hw, t0),
            ],
            [
                side.map(Vec2::new(u0, v_of(b0))),
                side.map(Vec2::new(u1, v_of(b1))),
                side.map(Vec2::new(u1, v_of(t1))),
                side.map(Vec2::new(u0, v_of(t0))),
            ],
        );
        // Left side (+y).
        m.push_quad(
            [
                Vec3::new(x0, hw, b0),
                Vec3::new(x0, hw, t0),
                Vec3::new(x1, hw, t1),
                Vec3::new(x1, hw, b1),
            ],
            [
                side.map(Vec2::new(1.0 - u0, v_of(b0))),
                side.map(Vec2::new(1.0 - u0, v_of(t0))),
                side.map(Vec2::new(1.0 - u1, v_of(t1))),
                side.map(Vec2::new(1.0 - u1, v_of(b1))),
            ],
        );
        // Top.
        m.push_quad(
            [
                Vec3::new(x0, -hw, t0),
                Vec3::new(x1, -hw, t1),
                Vec3::new(x1, hw, t1),
                Vec3::new(x0, hw, t0),
            ],
            [
                paint.map(Vec2::new(u0, 1.0)),
                paint.map(Vec2::new(u1, 1.0)),
                paint.map(Vec2::new(u1, 0.0)),
                paint.map(Vec2::new(u0, 0.0)),
            ],
        );
        // Bottom (and the inside of the arches).
        m.push_quad(
            [
                Vec3::new(x0, -hw, b0),
                Vec3::new(x0, hw, b0),
                Vec3::new(x1, hw, b1),
                Vec3::new(x1, -hw, b1),
            ],
            [
                under.map(Vec2::new(u0, 0.0)),
                under.map(Vec2::new(u0, 1.0)),
                under.map(Vec2::new(u1, 1.0)),
                under.map(Vec2::new(u1, 0.0)),
            ],
        );
    }
    for (x, sign) in [(-hl, -1.0f32), (hl, 1.0)] {
        let (b, t) = (bottom(x), top(x));
        let mut q = [
            Vec3::new(x, -hw, b),
            Vec3::new(x, -hw, t),
            Vec3::new(x, hw, t),
            Vec3::new(x, hw, b),
        ];
        let mut uv = [
            Vec2::new(0.0, 1.0),
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
        ];
        if sign > 0.0 {
            q.reverse();
            uv.reverse();
        }
        m.push_quad(q, uv.map(|u| paint.map(u)));
    }

    // Cabin: glass all round, painted roof.
    let (wb, wt) = (hw - 0.04, hw - 0.16 - 0.02 * h);
    let (xb0, xb1, xt0, xt1) = (cb.0 * l, cb.1 * l, ct.0 * l, ct.1 * l);
    let corners = [
        Vec3::new(xb0, -wb, belt),
        Vec3::new(xb1, -wb, belt),
        Vec3::new(xb0, wb, belt),
        Vec3::new(xb1, wb, belt),
        Vec3::new(xt0, -wt, h),
        Vec3::new(xt1, -wt, h),
        Vec3::new(xt0, wt, h),
        Vec3::new(xt1, wt, h),
    ];
    let g = atlas_cell(GLASS);
    m.append(&Mesh::hexahedron(corners, BoxUv::Cells([g, g, g, g, paint, paint])));

    // Wheels.
    let ww = 0.21;
    for xa in [xr, xf] {
        for side in [-1.0f32, 1.0] {
            let wm = wheel(r, ww, 20, atlas_cell(TREAD), atlas_cell(WHEEL));
            m.append(&wm.translated(Vec3::new(xa, side * (hw - 0.035 - ww * 0.5), r)));
        }
    }

    // Bumpers, lights, grille, plates, mirrors.
    let zb = clear + 0.04;
    m.append(&bx(
        Vec3::new(hl - 0.08, -hw + 0.03, zb),
        Vec3::new(hl + 0.03, hw - 0.03, zb + 0.26),
        TRIM,
    ));
    m.append(&bx(
        Vec3::new(-hl - 0.03, -hw + 0.03, zb),
        Vec3::new(-hl + 0.08, hw - 0.03, zb + 0.26),
        TRIM,
    ));
    let zn = top(hl);
    let (lz0, lz1) = (zn - 0.17, zn - 0.04);
    for s in [-1.0f32, 1.0] {
        let (y0, y1) = (s * (hw - 0.42), s * (hw - 0.08));
        m.append(&bx(
            Vec3::new(hl - 0.02, y0.min(y1), lz0),
            Vec3::new(hl + 0.015, y0.max(y1), lz1),
            HEADLIGHT,
        ));
        let (y0, y1) = (s * (hw - 0.34), s * (hw - 0.05));
        m.append(&bx(
            Vec3::new(-hl - 0.015, y0.min(y1), belt - 0.2),
            Vec3::new(-hl + 0.02, y0.max(y1), belt - 0.05),
            TAILLIGHT,
        ));
    }
    m.append(&bx(
        Vec3::new(hl - 0.02, -(hw - 0.44), lz0),
        Vec3::new(hl + 0.012, hw - 0.44, lz1),
        GRILLE,
    ));
    if p.details {
        let pz = zb + 0.08;
        m.append(&bx(
            Vec3::new(hl + 0.03, -0.26, pz),
            Vec3::new(hl + 0.04, 0.26, pz + 0.11),
            PLATE,
        ));
        m.append(&bx(
            Vec3::new(-hl - 0.04, -0.26, pz),
            Vec3::new(-hl - 0.03, 0.26, pz + 0.11),
            PLATE,
        ));
        for s in [-1.0f32, 1.0] {
            let x = xb1 - 0.12;
            let (y0, y1) = (s * (hw - 0.02), s * (hw + 0.14));
            m.append(&bx(
                Vec3::new(x - 0.06, y0.min(y1), belt + 0.02),
                Vec3::new(x + 0.06, y0.max(y1), belt + 0.16),
                PAINT,
            ));
        }
    }
    m
}

/// The ego car in the vehicle frame (origin below the rear axle): a hatchback/estate body sized
/// so that WoodScape's nominal camera positions lie just outside it.
pub fn ego_body(front: f32, rear: f32, width: f32, height: f32, wheelbase: f32, r: f32) -> Mesh {
    let length = front + rear;
    let centre = (front - rear) * 0.5;
    let p = VehicleParams {
        length,
        width,
        height,
        style: VehicleStyle::Hatchback,
        axles: Some((-centre, wheelbase - centre)),
        wheel_radius: Some(r),
        details: false,
    };
    vehicle(&p).translated(Vec3::new(centre, 0.0, 0.0))
}
