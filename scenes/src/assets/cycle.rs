//! Bicycles and motorcycles with the mount that seats their rider, UVs in
//! [`Pattern::CycleAtlas`](crate::textures::Pattern::CycleAtlas).

use glam::{Quat, Vec3};

use crate::mesh::Mesh;
use crate::textures::{atlas_cell, cycle_cell};

use super::{PersonPose, bx, cell, wheel};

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
