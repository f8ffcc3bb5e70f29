//! Built-in procedural assets. Each builder returns one mesh whose UVs point into the cells of
//! one atlas texture (see `textures`), so that an object is one instance with one material.
//!
//! Local frames follow ISO 8855 like the vehicle frame: x forward, y left, z up, origin on the
//! ground at the centre of the footprint (the ego body is the exception: its origin is below the
//! rear axle, as the vehicle frame demands).

use glam::{Quat, Vec2, Vec3};

use crate::mesh::{BoxUv, Mesh, UvRect};
use crate::textures::{atlas_cell, cycle_cell, person_cell, sign_cell, tree_cell, vehicle_cell};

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

// ------------------------------------------------------------------ vehicles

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

// ------------------------------------------------------------------ people

/// Joint positions of a person, local frame.
struct Skeleton {
    hips: [Vec3; 2],
    knees: [Vec3; 2],
    ankles: [Vec3; 2],
    toes_dir: [Vec3; 2],
    shoulders: [Vec3; 2],
    elbows: [Vec3; 2],
    wrists: [Vec3; 2],
    pelvis: Vec3,
    chest: Vec3,
    head: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PersonPose {
    Standing,
    /// Mid-stride; `phase` in radians sets which leg is forward.
    Walking {
        phase: f32,
    },
    /// Seated on a cycle: hip (saddle) point, feet (pedals or pegs) and hands (grips), local frame
    /// of the cycle.
    Riding {
        seat: Vec3,
        feet: [Vec3; 2],
        hands: [Vec3; 2],
    },
}

/// Two-bone inverse kinematics in the plane spanned by (end − root) and `bend` (the direction
/// the middle joint moves towards).
fn ik(root: Vec3, end: Vec3, l1: f32, l2: f32, bend: Vec3) -> Vec3 {
    let d = end - root;
    let dist = d.length().clamp(1e-3, l1 + l2 - 1e-3);
    let dir = d.normalize_or_zero();
    let a = (l1 * l1 - l2 * l2 + dist * dist) / (2.0 * dist);
    let hgt = (l1 * l1 - a * a).max(0.0).sqrt();
    let perp = (bend - dir * bend.dot(dir)).normalize_or_zero();
    root + dir * a + perp * hgt
}

/// A person about 400 triangles: legs, shoes, pelvis, torso, arms, hands, neck, head and hair (or
/// a helmet for riders). Origin on the ground between the feet, facing +x.
pub fn person(height: f32, pose: PersonPose, helmet: bool) -> Mesh {
    use person_cell::*;
    let h = height;
    let (thigh, shin) = (0.245 * h, 0.245 * h);
    let (upper_arm, fore_arm) = (0.17 * h, 0.16 * h);
    let hip_w = 0.085 * h;
    let sh_w = 0.125 * h;
    let sk = match pose {
        PersonPose::Standing | PersonPose::Walking { .. } => {
            let swing = match pose {
                PersonPose::Walking { phase } => 0.38 * phase.sin(),
                _ => 0.0,
            };
            let hip_z = 0.53 * h;
            let mut s = Skeleton {
                hips: [Vec3::ZERO; 2],
                knees: [Vec3::ZERO; 2],
                ankles: [Vec3::ZERO; 2],
                toes_dir: [Vec3::X; 2],
                shoulders: [Vec3::ZERO; 2],
                elbows: [Vec3::ZERO; 2],
                wrists: [Vec3::ZERO; 2],
                pelvis: Vec3::new(0.0, 0.0, hip_z),
                chest: Vec3::new(0.01 * h, 0.0, 0.70 * h),
                head: Vec3::new(0.015 * h, 0.0, 0.935 * h),
            };
            for (k, side) in [1.0f32, -1.0].into_iter().enumerate() {
                let a = swing * side;
                let hip = Vec3::new(0.0, side * hip_w, hip_z);
                let leg_dir = Vec3::new(a.sin(), 0.0, -a.cos());
                let knee = hip + leg_dir * thigh;
                let bend = if a < 0.0 { 0.25 * -a } else { 0.0 };
                let shin_dir = Vec3::new((a - bend).sin(), 0.0, -(a - bend).cos());
                let ankle = knee + shin_dir * shin;
                s.hips[k] = hip;
                s.knees[k] = knee;
                s.ankles[k] = Vec3::new(ankle.x, ankle.y, ankle.z.max(0.04 * h));
                let sh = Vec3::new(0.01 * h, side * sh_w, 0.815 * h);
                let arm_a = -0.6 * a;
                let elbow = sh + Vec3::new(arm_a.sin(), 0.02 * side, -arm_a.cos()) * upper_arm;
                let wrist = elbow + Vec3::new((arm_a + 0.25).sin(), 0.0, -(arm_a + 0.25).cos()) * fore_arm;
                s.shoulders[k] = sh;
                s.elbows[k] = elbow;
                s.wrists[k] = wrist;
            }
            s
        }
        PersonPose::Riding { seat, feet, hands } => {
            let pelvis = seat + Vec3::new(0.0, 0.0, 0.03 * h);
            let reach = (hands[0] + hands[1]) * 0.5 - pelvis;
            // Lean the torso towards the grips.
            let lean = (reach.x.max(0.05)).atan2(reach.z.max(0.1)).clamp(0.1, 1.0);
            let torso = 0.29 * h;
            let dir = Vec3::new(lean.sin(), 0.0, lean.cos());
            let chest = pelvis + dir * (torso * 0.6);
            let neck = pelvis + dir * torso;
            let mut s = Skeleton {
                hips: [Vec3::ZERO; 2],
                knees: [Vec3::ZERO; 2],
                ankles: [Vec3::ZERO; 2],
                toes_dir: [Vec3::X; 2],
                shoulders: [Vec3::ZERO; 2],
                elbows: [Vec3::ZERO; 2],
                wrists: [Vec3::ZERO; 2],
                pelvis,
                chest,
                head: neck + dir * (0.1 * h),
            };
            for (k, side) in [1.0f32, -1.0].into_iter().enumerate() {
                let hip = pelvis + Vec3::new(0.0, side * hip_w, 0.0);
                let foot = feet[k] + Vec3::new(0.0, 0.0, 0.04 * h);
                let knee = ik(hip, foot, thigh, shin, Vec3::new(1.0, 0.1 * side, 0.4));
                s.hips[k] = hip;
                s.knees[k] = knee;
                s.ankles[k] = foot;
                let sh = neck + Vec3::new(-0.02 * h, side * sh_w, -0.05 * h);
                let elbow = ik(sh, hands[k], upper_arm, fore_arm, Vec3::new(-0.3, 0.5 * side, -1.0));
                s.shoulders[k] = sh;
                s.elbows[k] = elbow;
                s.wrists[k] = hands[k];
            }
            s
        }
    };

    let mut m = Mesh::new();
    let c = |i| cell(i);
    for k in 0..2 {
        m.append(&Mesh::beam(sk.hips[k], sk.knees[k], 0.08 * h, 0.085 * h, c(BOTTOM)));
        m.append(&Mesh::beam(sk.knees[k], sk.ankles[k], 0.06 * h, 0.065 * h, c(BOTTOM)));
        // Shoe: a box from the heel forward.
        let fwd = sk.toes_dir[k];
        let a = sk.ankles[k];
        let heel = Vec3::new(a.x - 0.03 * h * fwd.x, a.y, (a.z - 0.04 * h).max(0.0));
        let toe = heel + fwd * (0.15 * h);
        m.append(&Mesh::beam(
            heel + Vec3::new(0.0, 0.0, 0.02 * h),
            toe + Vec3::new(0.0, 0.0, 0.02 * h),
            0.055 * h,
            0.045 * h,
            c(SHOES),
        ));
        m.append(&Mesh::beam(sk.shoulders[k], sk.elbows[k], 0.05 * h, 0.055 * h, c(TOP)));
        m.append(&Mesh::beam(sk.elbows[k], sk.wrists[k], 0.043 * h, 0.045 * h, c(TOP)));
        let hand_dir = (sk.wrists[k] - sk.elbows[k]).normalize_or_zero();
        m.append(&Mesh::beam(
            sk.wrists[k],
            sk.wrists[k] + hand_dir * 0.08 * h,
            0.04 * h,
            0.025 * h,
            c(SKIN),
        ));
    }
    // Pelvis and torso (tapered, wider at the shoulders).
    let up = (sk.chest - sk.pelvis).normalize_or_zero();
    let pel_top = sk.pelvis + up * 0.05 * h;
    m.append(&Mesh::beam(
        sk.pelvis - up * 0.04 * h,
        pel_top,
        0.2 * h,
        0.12 * h,
        c(BOTTOM),
    ));
    let neck_base = sk.head - (sk.head - sk.chest).normalize_or_zero() * 0.09 * h;
    let torso_dir = (neck_base - pel_top).normalize_or_zero();
    let lat = Vec3::Y;
    let fwd = lat.cross(torso_dir).normalize_or_zero();
    let mk = |centre: Vec3, half_w: f32, half_d: f32| {
        [
            centre - fwd * half_d - lat * half_w,
            centre + fwd * half_d - lat * half_w,
            centre - fwd * half_d + lat * half_w,
            centre + fwd * half_d + lat * half_w,
        ]
    };
    let bot = mk(pel_top, 0.1 * h, 0.06 * h);
    let topq = mk(neck_base, 0.135 * h, 0.065 * h);
    // Hexahedron corner bits: x = forward, y = left, z = up.
    let corners = [bot[0], bot[1], bot[2], bot[3], topq[0], topq[1], topq[2], topq[3]];
    m.append(&Mesh::hexahedron(corners, c(TOP)));
    // Neck and head.
    m.append(&Mesh::beam(neck_base, sk.head, 0.05 * h, 0.05 * h, c(SKIN)));
    let hr = 0.066 * h;
    m.append(
        &Mesh::uv_sphere(hr, 10, 7, false)
            .with_uv_rect(atlas_cell(SKIN))
            .translated(sk.head),
    );
    if helmet {
        m.append(
            &Mesh::sphere_zone(hr * 1.22, 12, 4, 0.0, 1.6)
                .with_uv_rect(atlas_cell(HELMET))
                .translated(sk.head + Vec3::new(-0.005 * h, 0.0, 0.01 * h)),
        );
    } else {
        m.append(
            &Mesh::sphere_zone(hr * 1.07, 10, 4, 0.0, 1.45)
                .with_uv_rect(atlas_cell(HAIR))
                .translated(sk.head + Vec3::new(-0.012 * h, 0.0, 0.006 * h)),
        );
    }
    m
}

// ------------------------------------------------------------------ bicycles and motorcycles

/// Where a rider sits on a cycle, in the cycle's local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiderMount {
    pub seat: Vec3,
    pub feet: [Vec3; 2],
    pub hands: [Vec3; 2],
}

impl RiderMount {
    pub fn pose(&self) -> PersonPose {
        PersonPose::Riding {
            seat: self.seat,
            feet: self.feet,
            hands: self.hands,
        }
    }
}

/// A bicycle: torus tyres with spokes, diamond frame, fork, saddle and handlebar. Origin on the
/// ground midway between the wheels.
pub fn bicycle(wheel_radius: f32, wheelbase: f32) -> (Mesh, RiderMount) {
    use cycle_cell::*;
    let r = wheel_radius;
    let hb = wheelbase * 0.5;
    let (rear, front) = (Vec3::new(-hb, 0.0, r), Vec3::new(hb, 0.0, r));
    let bb = Vec3::new(-0.06, 0.0, 0.29);
    let seat_cluster = Vec3::new(-0.25, 0.0, 0.80);
    let head_top = Vec3::new(hb - 0.15, 0.0, 0.82);
    let head_bot = Vec3::new(hb - 0.11, 0.0, 0.66);
    let saddle = Vec3::new(-0.29, 0.0, 0.92);
    let bar = Vec3::new(hb - 0.19, 0.0, 0.99);
    let mut m = Mesh::new();
    let tube = |a: Vec3, b: Vec3, t: f32, c: usize| Mesh::beam(a, b, t, t, cell(c));
    for (a, b) in [
        (bb, seat_cluster),
        (seat_cluster, head_top),
        (bb, head_bot),
        (head_bot, head_top),
    ] {
        m.append(&tube(a, b, 0.038, FRAME));
    }
    for s in [-1.0f32, 1.0] {
        let o = Vec3::new(0.0, s * 0.05, 0.0);
        m.append(&tube(bb + o * 0.5, rear + o, 0.022, FRAME));
        m.append(&tube(seat_cluster + o * 0.3, rear + o, 0.02, FRAME));
        m.append(&tube(head_bot + o * 0.5, front + o, 0.024, METAL));
        // Cranks and pedals.
        let pedal = bb + Vec3::new(-s * 0.12, s * 0.09, -s * 0.12);
        m.append(&tube(bb, pedal, 0.02, METAL));
        m.append(&bx(
            pedal - Vec3::new(0.05, 0.04, 0.01),
            pedal + Vec3::new(0.05, 0.04, 0.01),
            PLASTIC,
        ));
    }
    m.append(&tube(seat_cluster, saddle, 0.025, METAL));
    m.append(&bx(
        saddle + Vec3::new(-0.12, -0.07, 0.0),
        saddle + Vec3::new(0.12, 0.07, 0.05),
        SEAT,
    ));
    m.append(&tube(head_top, bar, 0.028, METAL));
    m.append(&tube(
        bar + Vec3::new(0.0, -0.28, 0.0),
        bar + Vec3::new(0.0, 0.28, 0.0),
        0.025,
        METAL,
    ));
    for c in [rear, front] {
        let tyre = Mesh::torus(r - 0.018, 0.018, 24, 5)
            .with_uv_rect(atlas_cell(RUBBER))
            .placed(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2), c);
        m.append(&tyre);
        m.append(&tube(
            c - Vec3::new(0.0, 0.05, 0.0),
            c + Vec3::new(0.0, 0.05, 0.0),
            0.04,
            METAL,
        ));
        for k in 0..8 {
            let a = k as f32 / 8.0 * std::f32::consts::TAU;
            let rim = c + Vec3::new(a.cos(), 0.0, a.sin()) * (r - 0.03);
            m.append(&tube(c, rim, 0.006, METAL));
        }
    }
    let mount = RiderMount {
        seat: saddle + Vec3::new(0.0, 0.0, 0.05),
        feet: [bb + Vec3::new(0.1, 0.12, -0.05), bb + Vec3::new(-0.1, -0.12, 0.1)],
        hands: [bar + Vec3::new(0.0, 0.24, 0.0), bar + Vec3::new(0.0, -0.24, 0.0)],
    };
    (m, mount)
}

/// A motorcycle: wheels, engine, tank, seat, fork, handlebar, lights, exhaust. Origin on the
/// ground midway between the wheels.
pub fn motorcycle(wheel_radius: f32, wheelbase: f32) -> (Mesh, RiderMount) {
    use cycle_cell::*;
    let r = wheel_radius;
    let hb = wheelbase * 0.5;
    let mut m = Mesh::new();
    for x in [-hb, hb] {
        m.append(&wheel(r, 0.13, 20, atlas_cell(RUBBER), atlas_cell(WHEEL)).translated(Vec3::new(x, 0.0, r)));
    }
    m.append(&bx(Vec3::new(-0.3, -0.16, 0.25), Vec3::new(0.25, 0.16, 0.6), ENGINE));
    let tank = [
        Vec3::new(-0.1, -0.15, 0.6),
        Vec3::new(0.42, -0.12, 0.62),
        Vec3::new(-0.1, 0.15, 0.6),
        Vec3::new(0.42, 0.12, 0.62),
        Vec3::new(-0.08, -0.12, 0.84),
        Vec3::new(0.36, -0.09, 0.86),
        Vec3::new(-0.08, 0.12, 0.84),
        Vec3::new(0.36, 0.09, 0.86),
    ];
    m.append(&Mesh::hexahedron(tank, cell(FRAME)));
    m.append(&bx(Vec3::new(-0.6, -0.14, 0.66), Vec3::new(-0.08, 0.14, 0.76), SEAT));
    m.append(&bx(Vec3::new(-0.82, -0.1, 0.62), Vec3::new(-0.58, 0.1, 0.74), FRAME));
    m.append(&bx(
        Vec3::new(-0.85, -0.08, 0.64),
        Vec3::new(-0.82, 0.08, 0.7),
        TAILLIGHT,
    ));
    let fork_top = Vec3::new(hb - 0.18, 0.0, 0.95);
    for s in [-1.0f32, 1.0] {
        let o = Vec3::new(0.0, s * 0.09, 0.0);
        m.append(&Mesh::beam(
            fork_top + o,
            Vec3::new(hb, 0.0, r) + o,
            0.045,
            0.045,
            cell(METAL),
        ));
        m.append(&Mesh::beam(
            Vec3::new(0.0, s * 0.12, 0.35),
            Vec3::new(-hb, s * 0.09, r),
            0.05,
            0.06,
            cell(FRAME),
        ));
        // Footpegs.
        m.append(&Mesh::beam(
            Vec3::new(-0.12, s * 0.14, 0.33),
            Vec3::new(-0.12, s * 0.26, 0.33),
            0.03,
            0.03,
            cell(METAL),
        ));
    }
    let bar = fork_top + Vec3::new(-0.05, 0.0, 0.07);
    m.append(&Mesh::beam(
        bar + Vec3::new(0.0, -0.36, 0.0),
        bar + Vec3::new(0.0, 0.36, 0.0),
        0.03,
        0.03,
        cell(METAL),
    ));
    m.append(&bx(
        fork_top + Vec3::new(0.04, -0.1, -0.12),
        fork_top + Vec3::new(0.12, 0.1, 0.04),
        HEADLIGHT,
    ));
    m.append(&bx(
        fork_top + Vec3::new(-0.02, -0.2, -0.18),
        fork_top + Vec3::new(0.1, 0.2, 0.0),
        PLASTIC,
    ));
    m.append(
        &Mesh::cylinder(0.05, 0.75, 10, true)
            .with_uv_rect(atlas_cell(METAL))
            .placed(
                Quat::from_rotation_y(std::f32::consts::FRAC_PI_2 - 0.12),
                Vec3::new(-0.45, -0.2, 0.38),
            ),
    );
    let mount = RiderMount {
        seat: Vec3::new(-0.32, 0.0, 0.78),
        feet: [Vec3::new(-0.12, 0.24, 0.33), Vec3::new(-0.12, -0.24, 0.33)],
        hands: [bar + Vec3::new(0.0, 0.3, 0.0), bar + Vec3::new(0.0, -0.3, 0.0)],
    };
    (m, mount)
}

// ------------------------------------------------------------------ signs and street furniture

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
