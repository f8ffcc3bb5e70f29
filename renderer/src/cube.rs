//! The cube around the camera centre whose faces hold the visibility buffer.

use svdist_camera::Camera;

use crate::settings::RenderSettings;

/// Beyond this angle of incidence a direction can fall on the back face (−z): at the face's
/// corners, where −z equals |x| = |y|, θ = π − atan(√2) ≈ 125.26°.
pub const BACK_FACE_THETA: f64 = 2.186_276_035_465_284;

/// The faces as rows (right, down, forward) in the camera frame: the order and axes of
/// `FACE_RIGHT`, `FACE_DOWN` and `FACE_FORWARD` in shared.wgsl (a test compares them).
pub const FACE_AXES: [[[f64; 3]; 3]; 6] = [
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
    [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]],
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
    [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
];

/// Whether a sphere (centre in the camera frame, radius) reaches face `f`'s 90° frustum beyond
/// `near`: instances that do not are not drawn into that face. Conservative (a sphere near a
/// frustum corner may pass without touching it); culling only saves raster work, it never
/// changes a texel.
pub fn sphere_reaches_face(f: usize, centre: glam::DVec3, radius: f64, near: f64) -> bool {
    let [right, down, forward] = FACE_AXES[f].map(glam::DVec3::from);
    let (x, y, z) = (right.dot(centre), down.dot(centre), forward.dot(centre));
    // Signed distances to the four side planes |x| = z, |y| = z, positive outside.
    let side = |a: f64| (a - z) * std::f64::consts::FRAC_1_SQRT_2;
    z + radius >= near && [x, -x, y, -y].into_iter().all(|a| side(a) <= radius)
}

/// Faces the lens needs: five when no ray can reach the back face, else six.
pub fn face_count(camera: &Camera) -> u32 {
    if camera.theta_max() < BACK_FACE_THETA { 5 } else { 6 }
}

/// Texels per face side so that the cube's angular pitch at a face centre (2/N rad) is
/// `oversampling` times finer than the lens's finest pitch, 1/max(dρ/dθ) rad per pixel.
pub fn face_size(camera: &Camera, settings: &RenderSettings) -> u32 {
    let model = camera.model();
    let a = camera.affine();
    let scale = a.fx.abs().max(a.fy.abs());
    let t_max = camera.theta_max();
    let steps = 512;
    let h = t_max / steps as f64;
    let density = (0..steps)
        .map(|i| {
            let t = i as f64 * h;
            (model.rho(t + h) - model.rho(t)) / h
        })
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max)
        * scale;
    ((2.0 * density * settings.oversampling).ceil() as u32).clamp(16, settings.max_face_size)
}

/// A rectangle of a face's texels, the first texel and the size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaceWindow {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// Texels of slack around every direction's own window, far more than f32 rounding can move a
/// direction (the shader computes in f32, this in f64).
const WINDOW_MARGIN: f64 = 2.0;

/// A direction counts for every face whose plane it meets within this many texels of the face,
/// not only for its own: one on a border counts for both faces, whichever of them f32 picks, and
/// so do the rays a pixel away from it.
const BORDER_REACH: f64 = 64.0;

/// For each face, the texels that the resolve can read for a lens, or None where it reads none:
/// the 3×3 window (resolve.wgsl, `window`) around every direction it looks up, which is each
/// pixel's ray and each jittered colour ray (`jittered_ray`: the first `jitter.len()` offsets).
/// The visibility pass draws only these, through the scissor: no texel outside them is ever read,
/// and a texel's id does not depend on the scissor, so the output is the same for a part of the
/// work (a side face is about three quarters seen by WoodScape's lenses).
///
/// A jittered ray mixes the four pixel rays around it, so where those four lie on one face it lies
/// within their projections there and adds nothing; only where they straddle faces (or a
/// neighbour has no ray) is it followed itself.
pub fn read_windows(
    rays: &[[f32; 4]],
    width: u32,
    height: u32,
    jitter: &[[f32; 2]],
    face_size: u32,
    face_count: u32,
) -> [Option<FaceWindow>; 6] {
    use rayon::prelude::*;
    type Bounds = [[f64; 4]; 6];
    let empty: Bounds = [[f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY]; 6];
    let n = face_size as f64;
    let add = |b: &mut Bounds, d: [f64; 3]| {
        for (f, bound) in b.iter_mut().enumerate().take(face_count as usize) {
            let [right, down, forward] = FACE_AXES[f];
            let z = dot(forward, d);
            if z <= 0.0 {
                continue;
            }
            let s = (dot(right, d) / z + 1.0) * 0.5 * n;
            let t = (dot(down, d) / z + 1.0) * 0.5 * n;
            let reached = |x: f64| (-BORDER_REACH..=n + BORDER_REACH).contains(&x);
            if reached(s) && reached(t) {
                *bound = [bound[0].min(s), bound[1].min(t), bound[2].max(s), bound[3].max(t)];
            }
        }
    };
    let ray = |u: u32, v: u32| rays[(v * width + u) as usize];
    let as_f64 = |r: [f32; 4]| [r[0] as f64, r[1] as f64, r[2] as f64];
    // Each pixel ray's face; none where the pixel has no ray.
    let faces: Vec<Option<usize>> = rays
        .par_iter()
        .map(|r| (r[3] > 0.0).then(|| face_of(as_f64(*r))))
        .collect();
    let face = |u: u32, v: u32| faces[(v * width + u) as usize];
    let bounds = (0..height)
        .into_par_iter()
        .fold(
            || empty,
            |mut b, v| {
                for u in 0..width {
                    if face(u, v).is_none() {
                        continue;
                    }
                    add(&mut b, as_f64(ray(u, v)));
                    for offset in jitter {
                        let [x0, y0, x1, y1] = jitter_corners(width, height, u, v, *offset);
                        let around = [face(x0, y0), face(x1, y0), face(x0, y1), face(x1, y1)];
                        if around.iter().all(|f| f.is_some() && *f == around[0]) {
                            continue;
                        }
                        if let Some(d) = jittered_ray(&ray, width, height, u, v, *offset) {
                            add(&mut b, d);
                        }
                    }
                }
                b
            },
        )
        .reduce(
            || empty,
            |a, b| {
                std::array::from_fn(|f| {
                    [
                        a[f][0].min(b[f][0]),
                        a[f][1].min(b[f][1]),
                        a[f][2].max(b[f][2]),
                        a[f][3].max(b[f][3]),
                    ]
                })
            },
        );
    bounds.map(|[s0, t0, s1, t1]| {
        if s0 > s1 {
            return None;
        }
        // The texel of each bound, its 3×3 window and the margin, on the face.
        let last = face_size as f64 - 1.0;
        let lo = |x: f64| (x.floor() - 1.0 - WINDOW_MARGIN).clamp(0.0, last) as u32;
        let hi = |x: f64| (x.floor() + 1.0 + WINDOW_MARGIN).clamp(0.0, last) as u32;
        Some(FaceWindow {
            x: lo(s0),
            y: lo(t0),
            width: hi(s1) - lo(s0) + 1,
            height: hi(t1) - lo(t0) + 1,
        })
    })
}

/// The face a direction falls on (shared.wgsl's `face_of`): its largest component's axis.
fn face_of(d: [f64; 3]) -> usize {
    let a = d.map(f64::abs);
    if a[2] >= a[0] && a[2] >= a[1] {
        return if d[2] > 0.0 { 0 } else { 5 };
    }
    if a[0] >= a[1] {
        return if d[0] > 0.0 { 1 } else { 2 };
    }
    if d[1] > 0.0 { 3 } else { 4 }
}

/// The four pixels whose rays a jittered ray mixes: x0, y0, x1, y1.
fn jitter_corners(width: u32, height: u32, u: u32, v: u32, offset: [f32; 2]) -> [u32; 4] {
    let x = (u as f64 + offset[0] as f64).clamp(0.0, (width - 1) as f64);
    let y = (v as f64 + offset[1] as f64).clamp(0.0, (height - 1) as f64);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    [x0, y0, (x0 + 1).min(width - 1), (y0 + 1).min(height - 1)]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The resolve's jittered colour ray (resolve.wgsl, `jittered_ray`) up to its length, in f64:
/// the four pixel-centre rays around the sub-pixel position, mixed bilinearly. None where it
/// falls back to the centre ray (a neighbour has no ray).
fn jittered_ray(
    ray: &impl Fn(u32, u32) -> [f32; 4],
    width: u32,
    height: u32,
    u: u32,
    v: u32,
    offset: [f32; 2],
) -> Option<[f64; 3]> {
    let [x0, y0, x1, y1] = jitter_corners(width, height, u, v, offset);
    let x = (u as f64 + offset[0] as f64).clamp(0.0, (width - 1) as f64);
    let y = (v as f64 + offset[1] as f64).clamp(0.0, (height - 1) as f64);
    let corners = [ray(x0, y0), ray(x1, y0), ray(x0, y1), ray(x1, y1)];
    if corners.iter().any(|r| r[3] == 0.0) {
        return None;
    }
    let (fx, fy) = (x - x.floor(), y - y.floor());
    let c = corners.map(|r| [r[0] as f64, r[1] as f64, r[2] as f64]);
    Some(std::array::from_fn(|k| {
        let top = c[0][k] + (c[1][k] - c[0][k]) * fx;
        let bottom = c[2][k] + (c[3][k] - c[2][k]) * fx;
        top + (bottom - top) * fy
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use svdist_camera::RadialPoly;

    #[test]
    fn face_axes_match_the_shaders() {
        let wgsl = include_str!("shared.wgsl");
        let rows = |name: &str| -> Vec<[f64; 3]> {
            let at = wgsl.find(&format!("const {name}")).expect(name);
            let body = &wgsl[at..at + wgsl[at..].find(");").unwrap()];
            body.split("vec3(")
                .skip(1)
                .map(|v| {
                    let n: Vec<f64> = v
                        .split(')')
                        .next()
                        .unwrap()
                        .split(',')
                        .map(|x| x.trim().parse().unwrap())
                        .collect();
                    [n[0], n[1], n[2]]
                })
                .collect()
        };
        let (r, d, f) = (rows("FACE_RIGHT"), rows("FACE_DOWN"), rows("FACE_FORWARD"));
        for (i, axes) in FACE_AXES.iter().enumerate() {
            assert_eq!(*axes, [r[i], d[i], f[i]], "face {i}");
        }
    }

    #[test]
    fn spheres_reach_the_faces_they_overlap() {
        use glam::DVec3;
        // Straight ahead, 10 m: only the +Z face, however large the face count.
        let ahead = DVec3::new(0.0, 0.0, 10.0);
        let faces: Vec<usize> = (0..6).filter(|&f| sphere_reaches_face(f, ahead, 0.5, 0.01)).collect();
        assert_eq!(faces, [0]);
        // Across the +Z / +X border (x = z): both faces.
        let border = DVec3::new(5.0, 0.0, 5.0);
        let faces: Vec<usize> = (0..6).filter(|&f| sphere_reaches_face(f, border, 0.1, 0.01)).collect();
        assert_eq!(faces, [0, 1]);
        // Around the camera: every face.
        assert!((0..6).all(|f| sphere_reaches_face(f, DVec3::new(0.2, 0.0, 0.0), 1.0, 0.01)));
        // Behind the near plane of the +Z face, and far enough off its side planes.
        assert!(!sphere_reaches_face(0, DVec3::new(0.0, 0.0, -1.0), 0.5, 0.01));
        assert!(!sphere_reaches_face(0, DVec3::new(10.0, 0.0, 5.0), 1.0, 0.01));
        assert!(sphere_reaches_face(0, DVec3::new(10.0, 0.0, 5.0), 3.6, 0.01));
    }

    #[test]
    fn read_windows_cover_each_direction_its_window_and_margin() {
        let (n, z) = (16, [0.0, 0.0, 1.0, 1.0]);
        // Straight ahead: texel (8, 8) of the front face, its 3×3 window and two texels of margin.
        let ahead = read_windows(&[z; 4], 2, 2, &[], n, 5);
        assert_eq!(
            ahead[0],
            Some(FaceWindow {
                x: 5,
                y: 5,
                width: 7,
                height: 7
            })
        );
        assert!(ahead[1..].iter().all(Option::is_none), "{ahead:?}");
        // A pixel without a ray reads nothing.
        assert!(read_windows(&[[0.0; 4]], 1, 1, &[], n, 5).iter().all(Option::is_none));
        // On the border of +Z and +X: both faces, at that border (x = N on +Z, x = 0 on +X).
        let border = read_windows(&[[1.0, 0.0, 1.0, 1.0]], 1, 1, &[], n, 5);
        let (front, side) = (border[0].unwrap(), border[1].unwrap());
        assert_eq!((front.x + front.width, side.x), (n, 0));
        // A jittered ray half way between a ray ahead and one far onto +X, (1, 0, 0.01), which
        // meets the front face's plane 800 texels out, meets the front face at
        // s = (0.5 / 0.505 + 1) / 2 · 16 = 15.9, beyond the first ray's window.
        let rays = [z, [1.0, 0.0, 0.01, 1.0]];
        let plain = read_windows(&rays, 2, 1, &[], n, 5)[0].unwrap();
        let jittered = read_windows(&rays, 2, 1, &[[0.5, 0.0]], n, 5)[0].unwrap();
        assert_eq!((plain.x, plain.x + plain.width), (5, 12));
        assert_eq!((jittered.x, jittered.x + jittered.width), (5, n));
        // Where the four rays around a jittered one share a face, it adds nothing.
        let same = read_windows(&[z, [0.1, 0.0, 1.0, 1.0]], 2, 1, &[[0.5, 0.0]], n, 5);
        assert_eq!(same, read_windows(&[z, [0.1, 0.0, 1.0, 1.0]], 2, 1, &[], n, 5));
    }

    #[test]
    fn woodscape_lens_needs_five_faces_at_its_peak_pitch() {
        let cam = Camera::new(RadialPoly::WOODSCAPE_FRONT).unwrap();
        assert!(cam.theta_max() < BACK_FACE_THETA);
        assert_eq!(face_count(&cam), 5);
        // ρ'(θ) = k1 + 2k2θ + 3k3θ² + 4k4θ³ peaks near θ_max at about 555 px/rad.
        let n = face_size(
            &cam,
            &RenderSettings {
                oversampling: 1.0,
                ..Default::default()
            },
        );
        assert!((1080..1130).contains(&n), "{n}");
        assert!((BACK_FACE_THETA - (std::f64::consts::PI - std::f64::consts::SQRT_2.atan())).abs() < 1e-15);
    }
}
