//! A parking lot: aisles along +x with a row of bays on each side, a driving lane around the
//! block, kerbs, a sidewalk and a border of buildings or hedges. The ego drives along an aisle
//! and turns right into a free bay, nose first.

use std::f64::consts::{FRAC_PI_2, PI};

use glam::{DVec3, Vec2, Vec3};

use super::Builder;
use crate::assets::SignKind;
use crate::ego::{CurvatureSegment, SpeedKnot, Trajectory};
use crate::error::Result;
use crate::motion::{Motion, PathMode, PathMotion};
use crate::scene::yaw_pose;

struct Plan {
    trajectory: Trajectory,
    aisle: usize,
    bay: usize,
}

/// The ego's drive: straight along aisle `aisle`, a quarter turn to the right into a bay of the
/// row south of the aisle, then braking to a stop with the nose near the bay's back line.
fn plan_ego(b: &mut Builder, aisle: usize) -> Plan {
    let c = &b.cfg.parking_lot;
    let e = &b.cfg.ego;
    let (bw, d, a) = (c.bay_width, c.bay_depth, c.aisle_width);
    let sec = 2.0 * d + a;
    let y_a = aisle as f64 * sec + d + a / 2.0;
    let y_end = aisle as f64 * sec + 0.3 + e.front;
    let r = c.ego_turn_radius.min(y_a - y_end).max(2.5);
    let l_f = (y_a - r - y_end).max(0.0);
    let arc = FRAC_PI_2 * r;
    let (mut va, vt, dec) = (c.ego_speed, c.ego_turn_speed, c.ego_deceleration);
    let mut d2 = (va * va - vt * vt) / (2.0 * dec);
    let rest = arc + l_f;
    let d4 = (vt * vt / (2.0 * dec)).min(rest);
    let d3 = rest - d4;
    let (t3, t4) = (d3 / vt, 2.0 * d4 / vt);
    let mut t2 = if va > vt { 2.0 * d2 / (va + vt) } else { 0.0 };
    let mut t1 = (b.cfg.duration - c.ego_hold - t2 - t3 - t4).max(0.0);
    let mut l_a = va * t1 + d2;
    let start_min = 1.5;
    let bays = c.bays_per_row as usize;
    let centre = |i: usize| (i as f64 + 0.5) * bw;
    let fits: Vec<usize> = (1..bays).filter(|&i| centre(i) - r - l_a >= start_min).collect();
    let bay = if fits.is_empty() {
        let bay = bays - 1;
        // Not enough aisle for the full cruise: start at the aisle entry and shorten it.
        let avail = (centre(bay) - r - start_min).max(0.0);
        if avail < d2 {
            va = vt;
            d2 = 0.0;
            t2 = 0.0;
        }
        t1 = (avail - d2).max(0.0) / va;
        l_a = va * t1 + d2;
        bay
    } else {
        *b.rng.pick(&fits)
    };
    let x_start = centre(bay) - r - l_a;
    let mut knots = vec![
        SpeedKnot { t: 0.0, speed: va },
        SpeedKnot { t: t1, speed: va },
        SpeedKnot { t: t1 + t2, speed: vt },
        SpeedKnot {
            t: t1 + t2 + t3,
            speed: vt,
        },
        SpeedKnot {
            t: t1 + t2 + t3 + t4,
            speed: 0.0,
        },
    ];
    if b.cfg.duration > t1 + t2 + t3 + t4 {
        knots.push(SpeedKnot {
            t: b.cfg.duration,
            speed: 0.0,
        });
    }
    Plan {
        trajectory: Trajectory {
            start: yaw_pose(0.0, DVec3::new(x_start, y_a, 0.0)),
            speed_profile: knots,
            curvature_profile: vec![
                CurvatureSegment {
                    length: l_a,
                    curvature: 0.0,
                },
                CurvatureSegment {
                    length: arc,
                    curvature: -1.0 / r,
                },
                CurvatureSegment {
                    length: l_f,
                    curvature: 0.0,
                },
            ],
        },
        aisle,
        bay,
    }
}

pub(super) fn build(b: &mut Builder) -> Result<()> {
    let c = b.cfg.parking_lot.clone();
    let act = b.cfg.actors.clone();
    let n = c.aisles as usize;
    let bays = c.bays_per_row as usize;
    let (bw, d, a, p) = (c.bay_width, c.bay_depth, c.aisle_width, c.perimeter_width);
    let (kw, kh, sw) = (c.kerb_width, c.kerb_height, c.sidewalk_width);
    let sec = 2.0 * d + a;
    let x_len = bays as f64 * bw;
    let y_len = n as f64 * sec;
    let (px0, px1, py0, py1) = (-p, x_len + p, -p, y_len + p);
    let v2 = |x: f64, y: f64| Vec2::new(x as f32, y as f32);

    b.terrain(v2((px0 + px1) / 2.0, (py0 + py1) / 2.0), 220.0)?;
    b.asphalt(v2(px0, py0), v2(px1, py1))?;

    // The ego first, so that the bays it needs stay free.
    let aisle = b.rng_index(n);
    let plan = plan_ego(b, aisle);
    let target_row = 2 * plan.aisle;
    b.ego(plan.trajectory.clone())?;

    // Rows: row 2k south of aisle k (opening towards +y), row 2k + 1 north of it.
    let row_span = |r: usize| {
        let k = r / 2;
        if r.is_multiple_of(2) {
            (k as f64 * sec, k as f64 * sec + d)
        } else {
            (k as f64 * sec + d + a, (k + 1) as f64 * sec)
        }
    };
    let lw = c.line_width;
    let mut occupied = vec![vec![false; bays]; 2 * n];
    for (r, row) in occupied.iter_mut().enumerate() {
        let (y0, y1) = row_span(r);
        let mut rects = Vec::new();
        for i in 0..=bays {
            let x = i as f64 * bw;
            rects.push((v2(x - lw / 2.0, y0), v2(x + lw / 2.0, y1)));
        }
        // Back line (shared by back-to-back rows: drawn by the south row of each pair and the
        // outermost north row).
        let back = if r % 2 == 0 { y0 } else { y1 };
        if r % 2 == 0 || r == 2 * n - 1 {
            rects.push((v2(0.0, back - lw / 2.0), v2(x_len, back + lw / 2.0)));
        }
        b.markings(&rects, 0.0, false)?;
        for (i, occ) in row.iter_mut().enumerate() {
            let reserved = r == target_row && (i + 1 >= plan.bay && i <= plan.bay + 1);
            if reserved || !b.rng.chance(c.occupancy) {
                continue;
            }
            *occ = true;
            let nose_in = b.rng.chance(0.7);
            // South rows open to +y: nose in = heading −y.
            let heading = if (r % 2 == 0) == nose_in { -FRAC_PI_2 } else { FRAC_PI_2 };
            let yaw = heading + b.rng.range(-0.03, 0.03);
            let x = (i as f64 + 0.5) * bw + b.rng.range(-0.1, 0.1);
            let y = (y0 + y1) / 2.0 + b.rng.range(-0.15, 0.15);
            b.vehicle(Motion::Static(yaw_pose(yaw, DVec3::new(x, y, 0.0))), (d - 0.35) as f32)?;
        }
    }

    // Kerbs around the paved area, sidewalk behind them.
    let k = kh as f32;
    b.kerb(v2(px0 - kw, py0 - kw), v2(px1 + kw, py0), k)?;
    b.kerb(v2(px0 - kw, py1), v2(px1 + kw, py1 + kw), k)?;
    b.kerb(v2(px0 - kw, py0), v2(px0, py1), k)?;
    b.kerb(v2(px1, py0), v2(px1 + kw, py1), k)?;
    let (o0, o1) = (kw, kw + sw);
    b.sidewalk(v2(px0 - o1, py0 - o1), v2(px1 + o1, py0 - o0), k)?;
    b.sidewalk(v2(px0 - o1, py1 + o0), v2(px1 + o1, py1 + o1), k)?;
    b.sidewalk(v2(px0 - o1, py0 - o0), v2(px0 - o0, py1 + o0), k)?;
    b.sidewalk(v2(px1 + o0, py0 - o0), v2(px1 + o1, py1 + o0), k)?;

    // Sidewalk lines: (start, end, inward normal) along the middle of each side, 0 at the kerb.
    let sides = [
        (DVec3::new(px0, py0 - kw, kh), DVec3::new(px1, py0 - kw, kh), DVec3::Y),
        (DVec3::new(px1, py1 + kw, kh), DVec3::new(px0, py1 + kw, kh), -DVec3::Y),
        (DVec3::new(px0 - kw, py1, kh), DVec3::new(px0 - kw, py0, kh), DVec3::X),
        (DVec3::new(px1 + kw, py0, kh), DVec3::new(px1 + kw, py1, kh), -DVec3::X),
    ];
    let along = |s: usize, f: f64, off: f64| {
        let (a0, a1, nrm) = sides[s];
        a0 + (a1 - a0) * f - nrm * off
    };

    // Border: buildings or hedges beyond the sidewalk, per side.
    for &(a0, a1, nrm) in &sides {
        let buildings = match c.border.as_str() {
            "buildings" => true,
            "hedges" => false,
            _ => b.rng.chance(0.5),
        };
        let front = sw + 0.4;
        if buildings {
            let len = (a1 - a0).length() + 2.0 * (kw + sw);
            let dir = (a1 - a0).normalize();
            let mut t = -(kw + sw);
            while t < len - (kw + sw) - 4.0 {
                let w = b.rng.range(8.0, 18.0).min(len - (kw + sw) - t);
                let depth = b.rng.range(8.0, 14.0);
                let storeys =
                    b.rng
                        .index((c.building_storeys[1] - c.building_storeys[0] + 1) as usize) as u32
                        + c.building_storeys[0];
                let storey = b.rng.range(3.0, 3.4);
                let centre = a0 + dir * (t + w / 2.0) - nrm * (front + depth / 2.0);
                // Local frame: x towards the lot (the facade), y along the side.
                let yaw = nrm.y.atan2(nrm.x);
                let size = Vec3::new(depth as f32, w as f32, (storeys as f64 * storey + 0.4) as f32);
                b.building(yaw_pose(yaw, DVec3::new(centre.x, centre.y, 0.0)), size, storey as f32)?;
                t += w + b.rng.range(0.0, 3.0);
            }
        } else {
            let h = b.rng.range(1.2, 1.9) as f32;
            let ext = kw + sw;
            let dir = (a1 - a0).normalize();
            let p0 = a0 - dir * ext - nrm * front;
            let p1 = a1 + dir * ext - nrm * (front + 1.0);
            let (lo, hi) = (p0.min(p1), p0.max(p1));
            b.hedge(v2(lo.x, lo.y), v2(hi.x, hi.y), h)?;
        }
    }

    // Street furniture on the sidewalks: poles and trees near the kerb, signs facing the lot.
    let mut spots: Vec<(usize, f64)> = Vec::new();
    let free_spot = |b: &mut Builder, spots: &mut Vec<(usize, f64)>| -> (usize, f64) {
        for _ in 0..50 {
            let s = b.rng_index(4);
            let f = b.rng.range(0.05, 0.95);
            let len = (sides[s].1 - sides[s].0).length();
            if spots.iter().all(|&(t, g)| t != s || ((g - f) * len).abs() > 4.0) {
                spots.push((s, f));
                return (s, f);
            }
        }
        let s = b.rng_index(4);
        (s, b.rng.uniform())
    };
    for _ in 0..c.light_poles {
        let (s, f) = free_spot(b, &mut spots);
        let nrm = sides[s].2;
        b.light_pole(along(s, f, 0.5), nrm.y.atan2(nrm.x))?;
    }
    for i in 0..c.signs {
        let (s, f) = free_spot(b, &mut spots);
        let nrm = sides[s].2;
        let kind = [
            SignKind::Parking,
            SignKind::SpeedLimit,
            SignKind::Stop,
            SignKind::NoEntry,
            SignKind::Warning,
            SignKind::Crossing,
        ][i as usize % 6];
        b.sign(along(s, f, 0.5), nrm.y.atan2(nrm.x), kind)?;
    }
    for _ in 0..c.trees {
        let (s, f) = free_spot(b, &mut spots);
        b.tree(along(s, f, 1.1))?;
    }

    // Pedestrians: walking between parked cars and along the aisles, along the sidewalks, or
    // standing.
    for i in 0..c.pedestrians {
        let speed = b.rng.in_range(act.walking_speed);
        let kind = if i == 0 { 0 } else { b.rng_index(5) };
        let motion = match kind {
            0 | 1 => {
                // Through a free bay (not on the ego's side of its aisle) and along the aisle.
                let mut free = Vec::new();
                for (r, row) in occupied.iter().enumerate() {
                    if r == target_row {
                        continue;
                    }
                    for (j, &o) in row.iter().enumerate() {
                        if !o {
                            free.push((r, j));
                        }
                    }
                }
                if free.is_empty() {
                    sidewalk_walk(b, &sides, speed, sw)
                } else {
                    let (r, j) = *b.rng.pick(&free);
                    occupied[r][j] = true;
                    let (y0, y1) = row_span(r);
                    let (back, open, into_aisle) = if r % 2 == 0 {
                        (y0 + 0.6, y1, 1.0)
                    } else {
                        (y1 - 0.6, y0, -1.0)
                    };
                    let x = (j as f64 + 0.5) * bw;
                    let edge = open + into_aisle * 0.7;
                    let dx = if b.rng.chance(0.5) { 1.0 } else { -1.0 } * b.rng.range(5.0, 10.0);
                    let x_end = (x + dx).clamp(0.5, x_len - 0.5);
                    let pm = PathMotion {
                        waypoints: vec![
                            DVec3::new(x, back, 0.0),
                            DVec3::new(x, edge, 0.0),
                            DVec3::new(x_end, edge, 0.0),
                        ],
                        speed,
                        start_offset: b.rng.range(0.0, 6.0),
                        mode: PathMode::PingPong,
                    };
                    Motion::Path(pm)
                }
            }
            2 | 3 => sidewalk_walk(b, &sides, speed, sw),
            _ => {
                let s = b.rng_index(4);
                let f = b.rng.range(0.1, 0.9);
                let at = along(s, f, sw * 0.75);
                Motion::Static(yaw_pose(b.rng.range(-PI, PI), at))
            }
        };
        b.pedestrian(motion)?;
    }

    // Riders loop around the block in the perimeter lane: bicycles on the inner half,
    // motorcycles on the outer half, so that they never meet.
    let lap = |o: f64| {
        vec![
            DVec3::new(-o, -o, 0.0),
            DVec3::new(x_len + o, -o, 0.0),
            DVec3::new(x_len + o, y_len + o, 0.0),
            DVec3::new(-o, y_len + o, 0.0),
        ]
    };
    let lap_len = |o: f64| 2.0 * (x_len + y_len + 4.0 * o);
    for (count, motorcycle, offset, speeds) in [
        (c.cyclists, false, 0.3 * p, act.bicycle_speed),
        (c.motorcyclists, true, 0.7 * p, act.motorcycle_speed),
    ] {
        // One speed per lane keeps riders of the same lane from running into each other.
        let speed = b.rng.in_range(speeds);
        for i in 0..count {
            let start = lap_len(offset) * (i as f64 + b.rng.range(0.0, 0.5)) / count as f64;
            let motion = Motion::Path(PathMotion {
                waypoints: lap(offset),
                speed,
                start_offset: start,
                mode: PathMode::Loop,
            });
            b.cyclist(motion, motorcycle)?;
        }
    }

    // Moving vehicles: along the other aisles towards −x, stopping before the perimeter lane;
    // with a single aisle, ahead of the ego and faster.
    // One speed for all of them: vehicles sharing an aisle keep their spacing.
    let speed = b.rng.range(2.0, 3.5);
    for i in 0..c.moving_vehicles {
        let motion = if n > 1 {
            let k = (plan.aisle + 1 + i as usize % (n - 1)) % n;
            let y = k as f64 * sec + d + a / 2.0;
            let lane_count = (i as usize / (n - 1)) as f64;
            Motion::Path(PathMotion {
                waypoints: vec![
                    DVec3::new(x_len - 1.0 - 12.0 * lane_count, y, 0.0),
                    DVec3::new(3.0, y, 0.0),
                ],
                speed,
                start_offset: b.rng.range(0.0, 4.0),
                mode: PathMode::Once,
            })
        } else {
            let x0 = plan.trajectory.start.translation.x + 9.0 + 10.0 * i as f64;
            let y = plan.trajectory.start.translation.y;
            Motion::Path(PathMotion {
                waypoints: vec![DVec3::new(x0, y, 0.0), DVec3::new(x_len - 1.0, y, 0.0)],
                speed: c.ego_speed * 1.3,
                start_offset: 0.0,
                mode: PathMode::Once,
            })
        };
        b.vehicle(motion, 5.2)?;
    }
    Ok(())
}

fn sidewalk_walk(b: &mut Builder, sides: &[(DVec3, DVec3, DVec3); 4], speed: f64, sw: f64) -> Motion {
    let s = b.rng_index(4);
    let (a0, a1, nrm) = sides[s];
    let len = (a1 - a0).length();
    let l = b.rng.range(10.0, 25.0).min(len * 0.8);
    let f0 = b.rng.range(0.0, (len - l).max(0.0)) / len;
    let f1 = f0 + l / len;
    let off = sw * 0.65;
    Motion::Path(PathMotion {
        waypoints: vec![a0 + (a1 - a0) * f0 - nrm * off, a0 + (a1 - a0) * f1 - nrm * off],
        speed,
        start_offset: b.rng.range(0.0, l),
        mode: PathMode::PingPong,
    })
}
