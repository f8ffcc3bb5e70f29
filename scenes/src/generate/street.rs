//! An urban street along x: lanes in both directions (right-hand traffic: +x at y < 0), bike
//! lanes, parking lanes, kerbs, sidewalks with trees, poles and signs, buildings with facades,
//! zebra crossings. The ego drives the outer +x lane, accelerating to its cruise speed.
//!
//! Moving road users never pass a zebra crossing during the sequence and never share space with
//! the ego, so that crossing pedestrians are not driven through.

use std::f64::consts::PI;

use glam::{DVec3, Vec2, Vec3};

use super::Builder;
use crate::assets::SignKind;
use crate::config::StreetConfig;
use crate::ego::{SpeedKnot, Trajectory};
use crate::error::{Result, SceneError};
use crate::motion::{Motion, PathMode, PathMotion};
use crate::scene::yaw_pose;

/// A lane for moving road users: centre y, direction (+1 = +x), shared speed, and the x positions
/// (at t = 0) and lengths already taken.
struct Lane {
    y: f64,
    dir: f64,
    speed: f64,
    taken: Vec<(f64, f64)>,
}

struct Street {
    half_len: f64,
    duration: f64,
    crossings: Vec<f64>,
    ego: Trajectory,
    ego_y: f64,
    ego_centre: f64,
    ego_half_len: f64,
}

impl Street {
    /// Whether a road user of `len` at x0 (t = 0) moving at `v` along `dir` stays clear of the
    /// crossings and the ego over the whole sequence (one second of margin at both ends).
    fn clear(&self, y: f64, x0: f64, dir: f64, v: f64, len: f64) -> bool {
        let steps = ((self.duration + 2.0) / 0.25).ceil() as usize;
        for k in 0..=steps {
            let t = -1.0 + k as f64 * 0.25;
            let x = x0 + dir * v * t;
            if self.crossings.iter().any(|c| (x - c).abs() < len / 2.0 + 4.0) {
                return false;
            }
            if (y - self.ego_y).abs() < 2.6 {
                let ex = self.ego.pose_at(t).translation.x + self.ego_centre;
                if (x - ex).abs() < len / 2.0 + self.ego_half_len + 3.0 {
                    return false;
                }
            }
        }
        // On the road while the sequence lasts.
        let x_end = x0 + dir * v * self.duration;
        x0.abs() < self.half_len - len && x_end.abs() < self.half_len + 30.0
    }
}

fn place_in_lane(b: &mut Builder, st: &Street, lane: &mut Lane, len: f64) -> Option<f64> {
    for _ in 0..200 {
        let x0 = b.rng.range(-st.half_len + 5.0, st.half_len - 5.0);
        if !st.clear(lane.y, x0, lane.dir, lane.speed, len) {
            continue;
        }
        // Same speed in a lane: the gap at t = 0 is the gap for ever.
        if lane.taken.iter().any(|&(x, l)| (x - x0).abs() < (l + len) / 2.0 + 8.0) {
            continue;
        }
        lane.taken.push((x0, len));
        return Some(x0);
    }
    None
}

fn lane_motion(lane: &Lane, x0: f64) -> Motion {
    let yaw = if lane.dir > 0.0 { 0.0 } else { PI };
    Motion::ConstantVelocity {
        start: yaw_pose(yaw, DVec3::new(x0, lane.y, 0.0)),
        velocity: DVec3::new(lane.dir * lane.speed, 0.0, 0.0),
        yaw_rate: 0.0,
    }
}

/// Metres along a parking lane per parked vehicle.
const PARKING_SLOT: f64 = 6.0;

/// The street's layout, metres: `n` lanes per direction of width `lw`, then a bike lane `bk` and a
/// parking lane `pw` on each side, kerbs `kw` wide and `kh` high, sidewalks `sw` wide; `hl` is
/// half the length and `w` the distance from the centre line to the kerb.
#[derive(Clone, Copy)]
struct Layout {
    n: usize,
    lw: f64,
    bk: f64,
    pw: f64,
    kw: f64,
    kh: f64,
    sw: f64,
    hl: f64,
    w: f64,
}

impl Layout {
    fn new(s: &StreetConfig) -> Layout {
        let n = s.lanes_per_direction as usize;
        let (lw, bk, pw) = (s.lane_width, s.bike_lane_width, s.parking_lane_width);
        Layout {
            n,
            lw,
            bk,
            pw,
            kw: s.kerb_width,
            kh: s.kerb_height,
            sw: s.sidewalk_width,
            hl: s.length / 2.0,
            w: n as f64 * lw + bk + pw,
        }
    }
}

/// The ego's drive and where it starts.
struct EgoDrive {
    trajectory: Trajectory,
    x0: f64,
    y: f64,
    /// Where the ego's front is one second after the sequence.
    front_end: f64,
}

fn v2(x: f64, y: f64) -> Vec2 {
    Vec2::new(x as f32, y as f32)
}

fn near_crossing(crossings: &[f64], x0: f64, x1: f64) -> bool {
    crossings.iter().any(|c| x1 > c - 2.5 && x0 < c + 2.5)
}

pub(super) fn build(b: &mut Builder) -> Result<()> {
    let l = Layout::new(&b.cfg.street);
    place_ground(b, &l)?;
    let ego = place_ego(b, &l)?;
    let crossings = choose_crossings(b, &l, &ego);
    let e = &b.cfg.ego;
    let st = Street {
        half_len: l.hl,
        duration: b.cfg.duration,
        crossings,
        ego: ego.trajectory,
        ego_y: ego.y,
        ego_centre: (e.front - e.rear) / 2.0,
        ego_half_len: (e.front + e.rear) / 2.0,
    };
    paint_lane_lines(b, &l, &st.crossings)?;
    paint_parking_bays(b, &l, &st.crossings)?;
    paint_zebra_crossings(b, &l, &st.crossings)?;
    place_parked_vehicles(b, &l, &st.crossings)?;
    place_moving_traffic(b, &l, &st)?;
    place_cyclists(b, &l, &st)?;
    let mut used = place_crossing_signs(b, &l, &st.crossings)?;
    place_signs(b, &l, &st.crossings, &mut used)?;
    place_light_poles(b, &l, &st.crossings, &mut used)?;
    place_trees(b, &l, &st.crossings, &mut used)?;
    let remaining = place_crossing_pedestrians(b, &l, &st.crossings)?;
    place_sidewalk_pedestrians(b, &l, remaining)?;
    place_buildings(b, &l)
}

/// Terrain, the carriageway, kerbs and sidewalks.
fn place_ground(b: &mut Builder, l: &Layout) -> Result<()> {
    let Layout { kw, kh, sw, hl, w, .. } = *l;
    b.terrain(Vec2::ZERO, (hl + 120.0) as f32)?;
    b.asphalt(v2(-hl, -w), v2(hl, w))?;
    let k = kh as f32;
    b.kerb(v2(-hl, -w - kw), v2(hl, -w), k)?;
    b.kerb(v2(-hl, w), v2(hl, w + kw), k)?;
    b.sidewalk(v2(-hl, -w - kw - sw), v2(hl, -w - kw), k)?;
    b.sidewalk(v2(-hl, w + kw), v2(hl, w + kw + sw), k)
}

/// The ego: outer +x lane, accelerating from the start speed to the cruise speed.
fn place_ego(b: &mut Builder, l: &Layout) -> Result<EgoDrive> {
    let Layout { n, lw, hl, .. } = *l;
    let cfg = b.cfg;
    let (s, e) = (&cfg.street, &cfg.ego);
    let ego_y = -((n as f64 - 0.5) * lw);
    let ego_x0 = -hl + 25.0;
    let (v0, v1, acc) = (s.ego_start_speed, s.ego_speed, s.ego_acceleration);
    let t_acc = (v1 - v0).abs() / acc;
    let mut knots = vec![SpeedKnot { t: 0.0, speed: v0 }];
    if t_acc < cfg.duration {
        knots.push(SpeedKnot { t: t_acc, speed: v1 });
        knots.push(SpeedKnot {
            t: cfg.duration,
            speed: v1,
        });
    } else {
        let v_end = v0 + (v1 - v0).signum() * acc * cfg.duration;
        knots.push(SpeedKnot {
            t: cfg.duration,
            speed: v_end,
        });
    }
    let ego = Trajectory {
        start: yaw_pose(0.0, DVec3::new(ego_x0, ego_y, 0.0)),
        speed_profile: knots,
        curvature_profile: Vec::new(),
    };
    let ego_front_end = ego.pose_at(cfg.duration + 1.0).translation.x + e.front;
    if ego_front_end > hl - 5.0 {
        let need = (ego_front_end - ego_x0 + 30.0).ceil();
        return Err(SceneError::config(
            cfg.source.clone().unwrap_or_else(|| "<scene config>".into()),
            format!(
                "street.length {} m is too short: the ego drives {:.0} m in {} s from 25 m after the start; use at least {need} m or a shorter duration",
                s.length,
                ego_front_end - ego_x0 - e.front,
                cfg.duration
            ),
        ));
    }
    b.ego(ego.clone())?;
    Ok(EgoDrive {
        trajectory: ego,
        x0: ego_x0,
        y: ego_y,
        front_end: ego_front_end,
    })
}

/// Zebra crossings, their x: the first ahead of where the ego stops seeing the road ahead,
/// further ones behind the ego's start.
fn choose_crossings(b: &mut Builder, l: &Layout, ego: &EgoDrive) -> Vec<f64> {
    let hl = l.hl;
    let (count, rear) = (b.cfg.street.crosswalks, b.cfg.ego.rear);
    let mut crossings = Vec::new();
    for i in 0..count {
        let x = if i == 0 {
            (ego.front_end + b.rng.range(12.0, 25.0)).min(hl - 15.0)
        } else {
            ego.x0 - rear - b.rng.range(12.0, 20.0) - 25.0 * (i - 1) as f64
        };
        if x.abs() < hl - 10.0 {
            crossings.push(x);
        }
    }
    crossings
}

/// Lane lines: the centre line (solid pairs with more than one lane per direction), dashed lines
/// between lanes, solid lines along the bike and parking lanes; all cut at the crossings.
fn paint_lane_lines(b: &mut Builder, l: &Layout, crossings: &[f64]) -> Result<()> {
    let Layout { n, lw, bk, pw, hl, .. } = *l;
    let s = &b.cfg.street;
    let lwd = s.line_width;
    let dashed = |y: f64, rects: &mut Vec<(Vec2, Vec2)>| {
        let mut x = -hl;
        while x < hl {
            let x1 = (x + s.dash_length).min(hl);
            if !near_crossing(crossings, x, x1) {
                rects.push((v2(x, y - lwd / 2.0), v2(x1, y + lwd / 2.0)));
            }
            x += s.dash_length + s.dash_gap;
        }
    };
    let solid = |y: f64, rects: &mut Vec<(Vec2, Vec2)>| {
        let mut cuts: Vec<f64> = crossings.to_vec();
        cuts.sort_by(f64::total_cmp);
        let mut x = -hl;
        for c in cuts {
            if c - 2.5 > x {
                rects.push((v2(x, y - lwd / 2.0), v2(c - 2.5, y + lwd / 2.0)));
            }
            x = c + 2.5;
        }
        if x < hl {
            rects.push((v2(x, y - lwd / 2.0), v2(hl, y + lwd / 2.0)));
        }
    };
    let mut rects = Vec::new();
    if n == 1 {
        dashed(0.0, &mut rects);
    } else {
        solid(-0.12, &mut rects);
        solid(0.12, &mut rects);
        for j in 1..n {
            dashed(j as f64 * lw, &mut rects);
            dashed(-(j as f64) * lw, &mut rects);
        }
    }
    for side in [-1.0, 1.0] {
        if bk > 0.0 || pw > 0.0 {
            solid(side * n as f64 * lw, &mut rects);
        }
        if bk > 0.0 && pw > 0.0 {
            solid(side * (n as f64 * lw + bk), &mut rects);
        }
    }
    b.markings(&rects, 0.0, false)
}

/// Ticks between the parking slots (none without parking lanes).
fn paint_parking_bays(b: &mut Builder, l: &Layout, crossings: &[f64]) -> Result<()> {
    let Layout { pw, hl, w, .. } = *l;
    let lwd = b.cfg.street.line_width;
    let mut ticks = Vec::new();
    if pw > 0.0 {
        let mut x = -hl + 4.0;
        while x < hl - 4.0 {
            if !near_crossing(crossings, x - 1.0, x + 1.0) {
                for side in [-1.0, 1.0] {
                    let (ya, yb) = (side * (w - pw), side * w);
                    ticks.push((v2(x - lwd / 2.0, ya.min(yb)), v2(x + lwd / 2.0, ya.max(yb))));
                }
            }
            x += PARKING_SLOT;
        }
    }
    b.markings(&ticks, 0.0, false)
}

/// The stripes of each zebra crossing, kerb to kerb.
fn paint_zebra_crossings(b: &mut Builder, l: &Layout, crossings: &[f64]) -> Result<()> {
    let w = l.w;
    for &c in crossings {
        let mut zebra = Vec::new();
        let mut y = -w + 0.25;
        while y + 0.5 <= w - 0.25 {
            zebra.push((v2(c - 1.5, y), v2(c + 1.5, y + 0.5)));
            y += 1.0;
        }
        b.markings(&zebra, 0.0, false)?;
    }
    Ok(())
}

/// Parked vehicles in the parking lanes, nose along their side's traffic.
fn place_parked_vehicles(b: &mut Builder, l: &Layout, crossings: &[f64]) -> Result<()> {
    let Layout { pw, hl, w, .. } = *l;
    let density = b.cfg.street.parked_density;
    let slot = PARKING_SLOT;
    if pw > 0.0 {
        for side in [-1.0f64, 1.0] {
            let y = side * (w - pw / 2.0);
            let yaw = if side < 0.0 { 0.0 } else { PI };
            let mut x = -hl + 4.0 + slot / 2.0;
            while x < hl - 4.0 {
                let blocked = crossings.iter().any(|c| (x - c).abs() < 8.0);
                if !blocked && b.rng.chance(density) {
                    let pose = yaw_pose(
                        yaw + b.rng.range(-0.02, 0.02),
                        DVec3::new(x + b.rng.range(-0.3, 0.3), y + b.rng.range(-0.1, 0.1), 0.0),
                    );
                    b.vehicle(Motion::Static(pose), (slot - 0.8) as f32)?;
                }
                x += slot;
            }
        }
    }
    Ok(())
}

/// Moving vehicles and motorcyclists. Lanes: +x lanes at y < 0, −x lanes at y > 0; one speed
/// per lane.
fn place_moving_traffic(b: &mut Builder, l: &Layout, st: &Street) -> Result<()> {
    let Layout { n, lw, .. } = *l;
    let s = &b.cfg.street;
    let (speeds, ego_speed) = (s.vehicle_speed, s.ego_speed);
    let (vehicles, motorcyclists) = (s.moving_vehicles, s.motorcyclists);
    let mut lanes: Vec<Lane> = Vec::new();
    for j in 0..n {
        for dir in [-1.0, 1.0] {
            let mut speed = b.rng.in_range(speeds);
            if dir > 0.0 {
                // Never slower than the ego, which would otherwise catch up.
                speed = speed.max(ego_speed + 0.5);
            }
            lanes.push(Lane {
                y: -dir * (j as f64 + 0.5) * lw,
                dir,
                speed,
                taken: Vec::new(),
            });
        }
    }
    for i in 0..(vehicles + motorcyclists) {
        let motorcycle = i >= vehicles;
        let li = i as usize % lanes.len();
        let len = if motorcycle { 2.2 } else { 5.2 };
        let Some(x0) = place_in_lane(b, st, &mut lanes[li], len) else {
            continue;
        };
        let motion = lane_motion(&lanes[li], x0);
        if motorcycle {
            b.cyclist(motion, true)?;
        } else {
            b.vehicle(motion, 5.2)?;
        }
    }
    Ok(())
}

/// Cyclists: in the bike lanes (or at the outer edge of the outer lanes without them).
fn place_cyclists(b: &mut Builder, l: &Layout, st: &Street) -> Result<()> {
    let Layout { n, lw, bk, .. } = *l;
    let cfg = b.cfg;
    let mut bike_lanes: Vec<Lane> = [-1.0, 1.0]
        .iter()
        .map(|&dir| Lane {
            y: -dir
                * if bk > 0.0 {
                    n as f64 * lw + bk / 2.0
                } else {
                    n as f64 * lw - 0.7
                },
            dir,
            speed: b.rng.in_range(cfg.actors.bicycle_speed),
            taken: Vec::new(),
        })
        .collect();
    for i in 0..cfg.street.cyclists {
        let lane = &mut bike_lanes[i as usize % 2];
        if let Some(x0) = place_in_lane(b, st, lane, 2.0) {
            let motion = lane_motion(lane, x0);
            b.cyclist(motion, false)?;
        }
    }
    Ok(())
}

/// Sidewalk furniture stands this far from the carriageway, near the kerb.
fn furniture_offset(l: &Layout) -> f64 {
    l.kw + 0.6
}

/// A free x for furniture on `side` (−1 or +1), away from the crossings and from the furniture
/// already `used` there; anywhere after 60 tries.
fn furniture_spot(b: &mut Builder, l: &Layout, crossings: &[f64], side: f64, used: &mut Vec<(f64, f64)>) -> f64 {
    let hl = l.hl;
    for _ in 0..60 {
        let x = b.rng.range(-hl + 3.0, hl - 3.0);
        let ok_c = crossings.iter().all(|c| (x - c).abs() > 3.5);
        let ok_u = used.iter().all(|&(ys, xs)| ys != side || (xs - x).abs() > 4.0);
        if ok_c && ok_u {
            used.push((side, x));
            return x;
        }
    }
    b.rng.range(-hl + 3.0, hl - 3.0)
}

/// A crossing sign on each side of each zebra crossing, facing its traffic. Returns the
/// furniture spots they take, (side, x).
fn place_crossing_signs(b: &mut Builder, l: &Layout, crossings: &[f64]) -> Result<Vec<(f64, f64)>> {
    let (w, kh, furn) = (l.w, l.kh, furniture_offset(l));
    let mut used: Vec<(f64, f64)> = Vec::new();
    for &c in crossings {
        used.push((-1.0, c - 3.0));
        used.push((1.0, c + 3.0));
        b.sign(DVec3::new(c - 3.0, -(w + furn), kh), PI, SignKind::Crossing)?;
        b.sign(DVec3::new(c + 3.0, w + furn, kh), 0.0, SignKind::Crossing)?;
    }
    Ok(used)
}

/// Traffic signs, alternating sides, facing their traffic.
fn place_signs(b: &mut Builder, l: &Layout, crossings: &[f64], used: &mut Vec<(f64, f64)>) -> Result<()> {
    let (w, kh, furn) = (l.w, l.kh, furniture_offset(l));
    for i in 0..b.cfg.street.signs {
        let side = if i % 2 == 0 { -1.0 } else { 1.0 };
        let x = furniture_spot(b, l, crossings, side, used);
        let kind = [
            SignKind::SpeedLimit,
            SignKind::Parking,
            SignKind::Warning,
            SignKind::NoEntry,
            SignKind::Stop,
        ][(i / 2) as usize % 5];
        let yaw = if side < 0.0 { PI } else { 0.0 };
        b.sign(DVec3::new(x, side * (w + furn), kh), yaw, kind)?;
    }
    Ok(())
}

/// Light poles, alternating sides, their arms over the road.
fn place_light_poles(b: &mut Builder, l: &Layout, crossings: &[f64], used: &mut Vec<(f64, f64)>) -> Result<()> {
    let (w, kh, furn) = (l.w, l.kh, furniture_offset(l));
    for i in 0..b.cfg.street.light_poles {
        let side = if i % 2 == 0 { -1.0 } else { 1.0 };
        let x = furniture_spot(b, l, crossings, side, used);
        // Arm over the road.
        let yaw = if side < 0.0 { PI / 2.0 } else { -PI / 2.0 };
        b.light_pole(DVec3::new(x, side * (w + furn), kh), yaw)?;
    }
    Ok(())
}

/// Trees, alternating sides, a little behind the furniture line.
fn place_trees(b: &mut Builder, l: &Layout, crossings: &[f64], used: &mut Vec<(f64, f64)>) -> Result<()> {
    let (w, kh, furn) = (l.w, l.kh, furniture_offset(l));
    for i in 0..b.cfg.street.trees {
        let side = if i % 2 == 0 { -1.0 } else { 1.0 };
        let x = furniture_spot(b, l, crossings, side, used);
        b.tree(DVec3::new(x, side * (w + furn + 0.4), kh))?;
    }
    Ok(())
}

/// One pedestrian per crossing walks across, while pedestrians last. Returns how many are left
/// for the sidewalks.
fn place_crossing_pedestrians(b: &mut Builder, l: &Layout, crossings: &[f64]) -> Result<u32> {
    let Layout { kw, kh, w, .. } = *l;
    let cfg = b.cfg;
    let mut remaining = cfg.street.pedestrians;
    for &c in crossings {
        if remaining == 0 {
            break;
        }
        remaining -= 1;
        let x = c + b.rng.range(-0.8, 0.8);
        let (yo, yk) = (w + kw + 1.2, w + kw + 0.1);
        let pm = PathMotion {
            waypoints: vec![
                DVec3::new(x, -yo, kh),
                DVec3::new(x, -yk, kh),
                DVec3::new(x, -(w - 0.1), 0.0),
                DVec3::new(x, w - 0.1, 0.0),
                DVec3::new(x, yk, kh),
                DVec3::new(x, yo, kh),
            ],
            speed: b.rng.in_range(cfg.actors.walking_speed),
            start_offset: b.rng.range(0.0, 2.0 * w),
            mode: PathMode::PingPong,
        };
        b.pedestrian(Motion::Path(pm))?;
    }
    Ok(remaining)
}

/// `count` pedestrians on the sidewalks, away from the furniture strip: every fourth stands,
/// the others walk along the street.
fn place_sidewalk_pedestrians(b: &mut Builder, layout: &Layout, count: u32) -> Result<()> {
    let Layout { kw, kh, sw, hl, w, .. } = *layout;
    let walking_speed = b.cfg.actors.walking_speed;
    for i in 0..count {
        let side = if b.rng.chance(0.5) { -1.0 } else { 1.0 };
        let y = side * (w + kw + sw * b.rng.range(0.6, 0.85));
        let x = b.rng.range(-hl + 10.0, hl - 30.0);
        if i % 4 == 3 {
            let pose = yaw_pose(b.rng.range(-PI, PI), DVec3::new(x, y, kh));
            b.pedestrian(Motion::Static(pose))?;
        } else {
            let l = b.rng.range(10.0, 30.0);
            let pm = PathMotion {
                waypoints: vec![DVec3::new(x, y, kh), DVec3::new(x + l, y, kh)],
                speed: b.rng.in_range(walking_speed),
                start_offset: b.rng.range(0.0, 2.0 * l),
                mode: PathMode::PingPong,
            };
            b.pedestrian(Motion::Path(pm))?;
        }
    }
    Ok(())
}

/// Buildings along both sides, facades towards the street.
fn place_buildings(b: &mut Builder, l: &Layout) -> Result<()> {
    let Layout { kw, sw, hl, w, .. } = *l;
    let s = &b.cfg.street;
    let (storeys_range, gap) = (s.building_storeys, s.building_gap);
    for side in [-1.0f64, 1.0] {
        let front = w + kw + sw;
        let mut x = -hl - 10.0;
        while x < hl + 10.0 {
            let width = b.rng.range(8.0, 22.0);
            let depth = b.rng.range(8.0, 15.0);
            let (s0, s1) = (storeys_range[0], storeys_range[1]);
            let storeys = s0 + b.rng_index((s1 - s0 + 1) as usize) as u32;
            let storey = b.rng.range(3.0, 3.4);
            let centre = DVec3::new(x + width / 2.0, side * (front + depth / 2.0), 0.0);
            // Local +x (the facade) towards the street.
            let yaw = if side < 0.0 { PI / 2.0 } else { -PI / 2.0 };
            b.building(
                yaw_pose(yaw, centre),
                Vec3::new(depth as f32, width as f32, (storeys as f64 * storey + 0.4) as f32),
                storey as f32,
            )?;
            x += width + b.rng.in_range(gap);
        }
    }
    Ok(())
}
