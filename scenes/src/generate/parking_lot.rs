//! A parking lot: aisles along +x with a row of bays on each side, a driving lane around the
//! block, kerbs, a sidewalk and a border of buildings or hedges. The ego drives along an aisle
//! and turns right into a free bay, nose first.

use std::f64::consts::{FRAC_PI_2, PI};

use glam::{DVec3, Vec2, Vec3};

use super::Builder;
use crate::assets::SignKind;
use crate::config::ParkingLotConfig;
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

/// The lot's layout, metres: `n` aisles of width `a`, each with a row of `bays` bays (`bw` wide,
/// `d` deep) on both sides, `sec` metres per aisle and its two rows; the block of bays spans
/// [0, `x_len`] × [0, `y_len`], the paved area (with the perimeter lane `p` wide) [`px0`, `px1`] ×
/// [`py0`, `py1`]; kerbs `kw` wide and `kh` high, sidewalks `sw` wide.
#[derive(Clone, Copy)]
struct Layout {
    n: usize,
    bays: usize,
    bw: f64,
    d: f64,
    a: f64,
    p: f64,
    kw: f64,
    kh: f64,
    sw: f64,
    sec: f64,
    x_len: f64,
    y_len: f64,
    px0: f64,
    px1: f64,
    py0: f64,
    py1: f64,
}

/// A sidewalk line: start, end and inward normal, along the middle of one side, 0 at the kerb.
type Side = (DVec3, DVec3, DVec3);

impl Layout {
    fn new(c: &ParkingLotConfig) -> Layout {
        let n = c.aisles as usize;
        let bays = c.bays_per_row as usize;
        let (bw, d, a, p) = (c.bay_width, c.bay_depth, c.aisle_width, c.perimeter_width);
        let sec = 2.0 * d + a;
        let x_len = bays as f64 * bw;
        let y_len = n as f64 * sec;
        Layout {
            n,
            bays,
            bw,
            d,
            a,
            p,
            kw: c.kerb_width,
            kh: c.kerb_height,
            sw: c.sidewalk_width,
            sec,
            x_len,
            y_len,
            px0: -p,
            px1: x_len + p,
            py0: -p,
            py1: y_len + p,
        }
    }

    /// The y span of row `r`: row 2k south of aisle k (opening towards +y), row 2k + 1 north of
    /// it.
    fn row_span(&self, r: usize) -> (f64, f64) {
        let (sec, d, a) = (self.sec, self.d, self.a);
        let k = r / 2;
        if r.is_multiple_of(2) {
            (k as f64 * sec, k as f64 * sec + d)
        } else {
            (k as f64 * sec + d + a, (k + 1) as f64 * sec)
        }
    }

    /// The sidewalk lines of the four sides: south, north, west, east.
    fn sides(&self) -> [Side; 4] {
        let Layout {
            kw,
            kh,
            px0,
            px1,
            py0,
            py1,
            ..
        } = *self;
        [
            (DVec3::new(px0, py0 - kw, kh), DVec3::new(px1, py0 - kw, kh), DVec3::Y),
            (DVec3::new(px1, py1 + kw, kh), DVec3::new(px0, py1 + kw, kh), -DVec3::Y),
            (DVec3::new(px0 - kw, py1, kh), DVec3::new(px0 - kw, py0, kh), DVec3::X),
            (DVec3::new(px1 + kw, py0, kh), DVec3::new(px1 + kw, py1, kh), -DVec3::X),
        ]
    }
}

/// The point at fraction `f` along side `s`, `off` metres out from its line.
fn along(sides: &[Side; 4], s: usize, f: f64, off: f64) -> DVec3 {
    let (a0, a1, nrm) = sides[s];
    a0 + (a1 - a0) * f - nrm * off
}

fn v2(x: f64, y: f64) -> Vec2 {
    Vec2::new(x as f32, y as f32)
}

pub(super) fn build(b: &mut Builder) -> Result<()> {
    let l = Layout::new(&b.cfg.parking_lot);
    place_ground(b, &l)?;
    let plan = place_ego(b, &l)?;
    let mut occupied = place_rows(b, &l, &plan)?;
    place_kerbs_and_sidewalks(b, &l)?;
    let sides = l.sides();
    place_border(b, &l, &sides)?;
    place_furniture(b, &sides)?;
    place_pedestrians(b, &l, &sides, &mut occupied, 2 * plan.aisle)?;
    place_riders(b, &l)?;
    place_moving_vehicles(b, &l, &plan)
}

/// Terrain and the paved area.
fn place_ground(b: &mut Builder, l: &Layout) -> Result<()> {
    let Layout { px0, px1, py0, py1, .. } = *l;
    b.terrain(v2((px0 + px1) / 2.0, (py0 + py1) / 2.0), 220.0)?;
    b.asphalt(v2(px0, py0), v2(px1, py1))
}

/// The ego first, so that the bays it needs stay free.
fn place_ego(b: &mut Builder, l: &Layout) -> Result<Plan> {
    let aisle = b.rng_index(l.n);
    let plan = plan_ego(b, aisle);
    b.ego(plan.trajectory.clone())?;
    Ok(plan)
}

/// Each row's lines, then its parked vehicles (the ego's bay and its neighbours stay free).
/// Returns which bays hold a vehicle, per row.
fn place_rows(b: &mut Builder, l: &Layout, plan: &Plan) -> Result<Vec<Vec<bool>>> {
    let mut occupied = vec![vec![false; l.bays]; 2 * l.n];
    for (r, row) in occupied.iter_mut().enumerate() {
        paint_row(b, l, r)?;
        park_row(b, l, plan, r, row)?;
    }
    Ok(occupied)
}

/// The bay lines of row `r`, and its back line (shared by back-to-back rows: drawn by the south
/// row of each pair and the outermost north row).
fn paint_row(b: &mut Builder, l: &Layout, r: usize) -> Result<()> {
    let Layout { n, bays, bw, x_len, .. } = *l;
    let lw = b.cfg.parking_lot.line_width;
    let (y0, y1) = l.row_span(r);
    let mut rects = Vec::new();
    for i in 0..=bays {
        let x = i as f64 * bw;
        rects.push((v2(x - lw / 2.0, y0), v2(x + lw / 2.0, y1)));
    }
    let back = if r.is_multiple_of(2) { y0 } else { y1 };
    if r.is_multiple_of(2) || r == 2 * n - 1 {
        rects.push((v2(0.0, back - lw / 2.0), v2(x_len, back + lw / 2.0)));
    }
    b.markings(&rects, 0.0, false)
}

/// Parked vehicles in row `r`, mostly nose in, marked in `row`.
fn park_row(b: &mut Builder, l: &Layout, plan: &Plan, r: usize, row: &mut [bool]) -> Result<()> {
    let Layout { bw, d, .. } = *l;
    let occupancy = b.cfg.parking_lot.occupancy;
    let target_row = 2 * plan.aisle;
    let (y0, y1) = l.row_span(r);
    for (i, occ) in row.iter_mut().enumerate() {
        let reserved = r == target_row && (i + 1 >= plan.bay && i <= plan.bay + 1);
        if reserved || !b.rng.chance(occupancy) {
            continue;
        }
        *occ = true;
        let nose_in = b.rng.chance(0.7);
        // South rows open to +y: nose in = heading −y.
        let south = r.is_multiple_of(2);
        let heading = if south == nose_in { -FRAC_PI_2 } else { FRAC_PI_2 };
        let yaw = heading + b.rng.range(-0.03, 0.03);
        let x = (i as f64 + 0.5) * bw + b.rng.range(-0.1, 0.1);
        let y = (y0 + y1) / 2.0 + b.rng.range(-0.15, 0.15);
        b.vehicle(Motion::Static(yaw_pose(yaw, DVec3::new(x, y, 0.0))), (d - 0.35) as f32)?;
    }
    Ok(())
}

/// Kerbs around the paved area, sidewalk behind them.
fn place_kerbs_and_sidewalks(b: &mut Builder, l: &Layout) -> Result<()> {
    let Layout {
        kw,
        kh,
        sw,
        px0,
        px1,
        py0,
        py1,
        ..
    } = *l;
    let k = kh as f32;
    b.kerb(v2(px0 - kw, py0 - kw), v2(px1 + kw, py0), k)?;
    b.kerb(v2(px0 - kw, py1), v2(px1 + kw, py1 + kw), k)?;
    b.kerb(v2(px0 - kw, py0), v2(px0, py1), k)?;
    b.kerb(v2(px1, py0), v2(px1 + kw, py1), k)?;
    let (o0, o1) = (kw, kw + sw);
    b.sidewalk(v2(px0 - o1, py0 - o1), v2(px1 + o1, py0 - o0), k)?;
    b.sidewalk(v2(px0 - o1, py1 + o0), v2(px1 + o1, py1 + o1), k)?;
    b.sidewalk(v2(px0 - o1, py0 - o0), v2(px0 - o0, py1 + o0), k)?;
    b.sidewalk(v2(px1 + o0, py0 - o0), v2(px1 + o1, py1 + o0), k)
}

/// Border: buildings or hedges beyond the sidewalk, per side.
fn place_border(b: &mut Builder, l: &Layout, sides: &[Side; 4]) -> Result<()> {
    let cfg = b.cfg;
    let c = &cfg.parking_lot;
    for &(a0, a1, nrm) in sides {
        let buildings = match c.border.as_str() {
            "buildings" => true,
            "hedges" => false,
            _ => b.rng.chance(0.5),
        };
        if buildings {
            place_border_buildings(b, l, (a0, a1, nrm))?;
        } else {
            place_border_hedge(b, l, (a0, a1, nrm))?;
        }
    }
    Ok(())
}

/// A row of buildings beyond the sidewalk of one side, facades towards the lot.
fn place_border_buildings(b: &mut Builder, l: &Layout, (a0, a1, nrm): Side) -> Result<()> {
    let Layout { kw, sw, .. } = *l;
    let storeys_range = b.cfg.parking_lot.building_storeys;
    let front = sw + 0.4;
    let len = (a1 - a0).length() + 2.0 * (kw + sw);
    let dir = (a1 - a0).normalize();
    let mut t = -(kw + sw);
    while t < len - (kw + sw) - 4.0 {
        let w = b.rng.range(8.0, 18.0).min(len - (kw + sw) - t);
        let depth = b.rng.range(8.0, 14.0);
        let storeys = b.rng.index((storeys_range[1] - storeys_range[0] + 1) as usize) as u32 + storeys_range[0];
        let storey = b.rng.range(3.0, 3.4);
        let centre = a0 + dir * (t + w / 2.0) - nrm * (front + depth / 2.0);
        // Local frame: x towards the lot (the facade), y along the side.
        let yaw = nrm.y.atan2(nrm.x);
        let size = Vec3::new(depth as f32, w as f32, (storeys as f64 * storey + 0.4) as f32);
        b.building(yaw_pose(yaw, DVec3::new(centre.x, centre.y, 0.0)), size, storey as f32)?;
        t += w + b.rng.range(0.0, 3.0);
    }
    Ok(())
}

/// A hedge beyond the sidewalk of one side, the whole length of the side.
fn place_border_hedge(b: &mut Builder, l: &Layout, (a0, a1, nrm): Side) -> Result<()> {
    let Layout { kw, sw, .. } = *l;
    let front = sw + 0.4;
    let h = b.rng.range(1.2, 1.9) as f32;
    let ext = kw + sw;
    let dir = (a1 - a0).normalize();
    let p0 = a0 - dir * ext - nrm * front;
    let p1 = a1 + dir * ext - nrm * (front + 1.0);
    let (lo, hi) = (p0.min(p1), p0.max(p1));
    b.hedge(v2(lo.x, lo.y), v2(hi.x, hi.y), h)
}

/// A free spot (side, fraction along it) on the sidewalks, 4 m from the others in `spots`;
/// anywhere after 50 tries.
fn free_spot(b: &mut Builder, sides: &[Side; 4], spots: &mut Vec<(usize, f64)>) -> (usize, f64) {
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
}

/// Street furniture on the sidewalks: poles and trees near the kerb, signs facing the lot.
fn place_furniture(b: &mut Builder, sides: &[Side; 4]) -> Result<()> {
    let cfg = b.cfg;
    let c = &cfg.parking_lot;
    let mut spots: Vec<(usize, f64)> = Vec::new();
    for _ in 0..c.light_poles {
        let (s, f) = free_spot(b, sides, &mut spots);
        let nrm = sides[s].2;
        b.light_pole(along(sides, s, f, 0.5), nrm.y.atan2(nrm.x))?;
    }
    for i in 0..c.signs {
        let (s, f) = free_spot(b, sides, &mut spots);
        let nrm = sides[s].2;
        let kind = [
            SignKind::Parking,
            SignKind::SpeedLimit,
            SignKind::Stop,
            SignKind::NoEntry,
            SignKind::Warning,
            SignKind::Crossing,
        ][i as usize % 6];
        b.sign(along(sides, s, f, 0.5), nrm.y.atan2(nrm.x), kind)?;
    }
    for _ in 0..c.trees {
        let (s, f) = free_spot(b, sides, &mut spots);
        b.tree(along(sides, s, f, 1.1))?;
    }
    Ok(())
}

/// Pedestrians: walking between parked cars and along the aisles, along the sidewalks, or
/// standing. The first walks out of a free bay (never in `target_row`, the ego's).
fn place_pedestrians(
    b: &mut Builder,
    l: &Layout,
    sides: &[Side; 4],
    occupied: &mut [Vec<bool>],
    target_row: usize,
) -> Result<()> {
    let Layout { bw, sw, x_len, .. } = *l;
    let cfg = b.cfg;
    for i in 0..cfg.parking_lot.pedestrians {
        let speed = b.rng.in_range(cfg.actors.walking_speed);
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
                    sidewalk_walk(b, sides, speed, sw)
                } else {
                    let (r, j) = *b.rng.pick(&free);
                    occupied[r][j] = true;
                    let (y0, y1) = l.row_span(r);
                    let (back, open, into_aisle) = if r.is_multiple_of(2) {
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
            2 | 3 => sidewalk_walk(b, sides, speed, sw),
            _ => {
                let s = b.rng_index(4);
                let f = b.rng.range(0.1, 0.9);
                let at = along(sides, s, f, sw * 0.75);
                Motion::Static(yaw_pose(b.rng.range(-PI, PI), at))
            }
        };
        b.pedestrian(motion)?;
    }
    Ok(())
}

/// Riders loop around the block in the perimeter lane: bicycles on the inner half,
/// motorcycles on the outer half, so that they never meet.
fn place_riders(b: &mut Builder, l: &Layout) -> Result<()> {
    let Layout { p, x_len, y_len, .. } = *l;
    let cfg = b.cfg;
    let (c, act) = (&cfg.parking_lot, &cfg.actors);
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
    Ok(())
}

/// Moving vehicles: along the other aisles towards −x, stopping before the perimeter lane;
/// with a single aisle, ahead of the ego and faster.
fn place_moving_vehicles(b: &mut Builder, l: &Layout, plan: &Plan) -> Result<()> {
    let Layout {
        n, d, a, sec, x_len, ..
    } = *l;
    let cfg = b.cfg;
    let c = &cfg.parking_lot;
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

/// A walk back and forth along a stretch of a random side's sidewalk.
fn sidewalk_walk(b: &mut Builder, sides: &[Side; 4], speed: f64, sw: f64) -> Motion {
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
