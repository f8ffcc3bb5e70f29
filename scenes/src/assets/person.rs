//! People (pedestrians, and riders in a helmet): a skeleton posed by two-bone inverse kinematics
//! and dressed in the cells of [`Pattern::PersonAtlas`](crate::textures::Pattern::PersonAtlas).

use glam::Vec3;

use crate::mesh::Mesh;
use crate::textures::{atlas_cell, person_cell};

use super::cell;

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

impl Skeleton {
    /// The trunk placed and the toes pointing +x; each pose then sets the limb joints.
    fn trunk(pelvis: Vec3, chest: Vec3, head: Vec3) -> Skeleton {
        Skeleton {
            hips: [Vec3::ZERO; 2],
            knees: [Vec3::ZERO; 2],
            ankles: [Vec3::ZERO; 2],
            toes_dir: [Vec3::X; 2],
            shoulders: [Vec3::ZERO; 2],
            elbows: [Vec3::ZERO; 2],
            wrists: [Vec3::ZERO; 2],
            pelvis,
            chest,
            head,
        }
    }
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
            let mut s = Skeleton::trunk(
                Vec3::new(0.0, 0.0, hip_z),
                Vec3::new(0.01 * h, 0.0, 0.70 * h),
                Vec3::new(0.015 * h, 0.0, 0.935 * h),
            );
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
            let mut s = Skeleton::trunk(pelvis, chest, neck + dir * (0.1 * h));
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
