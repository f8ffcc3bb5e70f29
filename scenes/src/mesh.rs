//! Triangle meshes in an instance's local frame, and the builders that make every built-in asset
//! and the analytic test scenes. Front faces are counter-clockwise seen from outside and normals
//! point outward, so a renderer may shade with them without checking orientation.

use glam::{Affine3A, Mat3, Quat, Vec2, Vec3};

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    /// Triangle list.
    pub indices: Vec<u32>,
}

/// A sub-rectangle of texture space that a builder's [0, 1]² UVs are squeezed into: how one
/// material (one texture atlas) gives one instance several looks (paint, glass, tyre…).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvRect {
    pub min: [f32; 2],
    pub max: [f32; 2],
}

impl UvRect {
    pub const UNIT: UvRect = UvRect {
        min: [0.0, 0.0],
        max: [1.0, 1.0],
    };
    pub fn map(&self, uv: Vec2) -> Vec2 {
        Vec2::new(
            self.min[0] + uv.x * (self.max[0] - self.min[0]),
            self.min[1] + uv.y * (self.max[1] - self.min[1]),
        )
    }
}

/// How a box-like builder assigns UVs to each face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoxUv {
    /// Every face spans [0, 1]² of the given rectangle (one atlas cell per face).
    Cells([UvRect; 6]),
    /// UVs in metres divided by the repeat size, for tiling textures (facades, hedges, kerbs).
    Tiled { metres_per_repeat: [f32; 2] },
}

impl BoxUv {
    pub fn cell(rect: UvRect) -> BoxUv {
        BoxUv::Cells([rect; 6])
    }
}

/// Face order of [`Mesh::hexahedron`] and [`BoxUv::Cells`]: −x, +x, −y, +y, −z, +z.
pub const FACE_NEG_X: usize = 0;
pub const FACE_POS_X: usize = 1;
pub const FACE_NEG_Y: usize = 2;
pub const FACE_POS_Y: usize = 3;
pub const FACE_NEG_Z: usize = 4;
pub const FACE_POS_Z: usize = 5;

impl Mesh {
    pub fn new() -> Mesh {
        Mesh::default()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn push_vertex(&mut self, p: Vec3, n: Vec3, uv: Vec2) -> u32 {
        let i = self.positions.len() as u32;
        self.positions.push(p.into());
        self.normals.push(n.normalize_or_zero().into());
        self.uvs.push(uv.into());
        i
    }

    pub fn push_triangle(&mut self, a: u32, b: u32, c: u32) {
        self.indices.extend_from_slice(&[a, b, c]);
    }

    /// Two triangles per cell of a grid of `rows` × `cols` cells whose (`rows` + 1) × (`cols` + 1)
    /// vertices are the mesh's, row by row; each cell's corners as [`grid_cell`] orders them.
    fn push_grid(&mut self, rows: u32, cols: u32) {
        for r in 0..rows {
            for s in 0..cols {
                let [a, b, c, d] = grid_cell(r, s, cols + 1);
                self.push_triangle(a, b, c);
                self.push_triangle(a, c, d);
            }
        }
    }

    /// A flat quad, corners counter-clockwise seen from the side the normal points to.
    pub fn push_quad(&mut self, p: [Vec3; 4], uv: [Vec2; 4]) {
        let n = newell_normal(&p);
        let base = self.positions.len() as u32;
        for k in 0..4 {
            self.push_vertex(p[k], n, uv[k]);
        }
        self.push_triangle(base, base + 1, base + 2);
        self.push_triangle(base, base + 2, base + 3);
    }

    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    pub fn append_transformed(&mut self, other: &Mesh, m: &Affine3A) {
        let base = self.positions.len() as u32;
        let linear = Mat3::from(m.matrix3);
        let normal_m = linear.inverse().transpose();
        let mirrored = linear.determinant() < 0.0;
        self.positions.extend(
            other
                .positions
                .iter()
                .map(|p| m.transform_point3(Vec3::from(*p)).to_array()),
        );
        self.normals.extend(
            other
                .normals
                .iter()
                .map(|n| (normal_m * Vec3::from(*n)).normalize_or_zero().to_array()),
        );
        self.uvs.extend_from_slice(&other.uvs);
        for t in other.indices.chunks_exact(3) {
            if mirrored {
                self.indices.extend_from_slice(&[t[0] + base, t[2] + base, t[1] + base]);
            } else {
                self.indices.extend_from_slice(&[t[0] + base, t[1] + base, t[2] + base]);
            }
        }
    }

    pub fn transformed(&self, m: &Affine3A) -> Mesh {
        let mut out = Mesh::new();
        out.append_transformed(self, m);
        out
    }

    pub fn translated(&self, v: Vec3) -> Mesh {
        self.transformed(&Affine3A::from_translation(v))
    }

    /// Rotation then translation (a rigid placement inside an asset).
    pub fn placed(&self, rotation: Quat, translation: Vec3) -> Mesh {
        self.transformed(&Affine3A::from_rotation_translation(rotation, translation))
    }

    pub fn scale_uvs(mut self, su: f32, sv: f32) -> Mesh {
        for uv in &mut self.uvs {
            uv[0] *= su;
            uv[1] *= sv;
        }
        self
    }

    /// Squeezes the builder's [0, 1]² UVs into `rect` (an atlas cell).
    pub fn with_uv_rect(mut self, rect: UvRect) -> Mesh {
        for uv in &mut self.uvs {
            let m = rect.map(Vec2::new(uv[0].clamp(0.0, 1.0), uv[1].clamp(0.0, 1.0)));
            *uv = m.into();
        }
        self
    }

    /// Reverses winding and normals: for a surface seen from inside (a sky dome, a room).
    pub fn flipped(mut self) -> Mesh {
        for n in &mut self.normals {
            *n = [-n[0], -n[1], -n[2]];
        }
        for t in self.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        self
    }

    /// Axis-aligned bounds in the local frame; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<[Vec3; 2]> {
        let mut it = self.positions.iter().map(|p| Vec3::from(*p));
        let first = it.next()?;
        Some(it.fold([first, first], |[lo, hi], p| [lo.min(p), hi.max(p)]))
    }

    /// Checks the invariants the renderer relies on; the message says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.normals.len() != n || self.uvs.len() != n {
            return Err(format!(
                "{} positions but {} normals and {} uvs",
                n,
                self.normals.len(),
                self.uvs.len()
            ));
        }
        if !self.indices.len().is_multiple_of(3) {
            return Err(format!("{} indices is not a multiple of 3", self.indices.len()));
        }
        if let Some(i) = self.indices.iter().find(|&&i| i as usize >= n) {
            return Err(format!("index {i} out of range for {n} vertices"));
        }
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !self.positions.iter().all(|p| finite(p))
            || !self.normals.iter().all(|p| finite(p))
            || !self.uvs.iter().all(|p| finite(p))
        {
            return Err("non-finite vertex data".to_string());
        }
        Ok(())
    }

    // ---------------------------------------------------------------- builders

    /// A rectangle in the z = 0 plane centred on the origin, normal +z, UVs [0, 1]² (u along +x,
    /// v along −y so that the texture reads upright seen from above with x to the right).
    pub fn plane(size_x: f32, size_y: f32) -> Mesh {
        Mesh::plane_subdivided(size_x, size_y, 1, 1)
    }

    /// Like [`Mesh::plane`] with nx × ny cells, for renderers that prefer smaller triangles.
    pub fn plane_subdivided(size_x: f32, size_y: f32, nx: u32, ny: u32) -> Mesh {
        let (nx, ny) = (nx.max(1), ny.max(1));
        let mut m = Mesh::new();
        for j in 0..=ny {
            for i in 0..=nx {
                let u = i as f32 / nx as f32;
                let v = j as f32 / ny as f32;
                let p = Vec3::new((u - 0.5) * size_x, (0.5 - v) * size_y, 0.0);
                m.push_vertex(p, Vec3::Z, Vec2::new(u, v));
            }
        }
        // Rows run towards −y and columns towards +x: counter-clockwise seen from +z.
        m.push_grid(ny, nx);
        m
    }

    /// An axis-aligned box centred on the origin, UVs [0, 1]² per face.
    pub fn cuboid(size: Vec3) -> Mesh {
        Mesh::box_between(-size * 0.5, size * 0.5, BoxUv::Cells([UvRect::UNIT; 6]))
    }

    /// An axis-aligned box from `min` to `max`.
    pub fn box_between(min: Vec3, max: Vec3, uv: BoxUv) -> Mesh {
        let mut c = [Vec3::ZERO; 8];
        for (i, corner) in c.iter_mut().enumerate() {
            *corner = Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            );
        }
        Mesh::hexahedron(c, uv)
    }

    /// A convex six-faced solid from 8 corners indexed by bits (x | y << 1 | z << 2, bit set =
    /// the "max" side): boxes, tapered car cabins, wedges. Side faces get v = 0 at the top edge so
    /// that facades read upright.
    pub fn hexahedron(c: [Vec3; 8], uv: BoxUv) -> Mesh {
        // Corner order per face chosen so that (b − a) × (c − a) points outward.
        const FACES: [[usize; 4]; 6] = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let mut m = Mesh::new();
        for (f, idx) in FACES.iter().enumerate() {
            let p = idx.map(|i| c[i]);
            let unit = idx.map(|i| face_uv(f, i));
            let uvs = match uv {
                BoxUv::Cells(rects) => unit.map(|u| rects[f].map(u)),
                BoxUv::Tiled { metres_per_repeat } => {
                    // Face extents along its u and v directions, measured on the face itself.
                    let (w, h) = face_extent(&p, &unit);
                    unit.map(|u| Vec2::new(u.x * w / metres_per_repeat[0], u.y * h / metres_per_repeat[1]))
                }
            };
            m.push_quad(p, uvs);
        }
        m
    }

    /// A sphere centred on the origin. `inward` gives a dome to be seen from inside (normals and
    /// winding reversed).
    pub fn uv_sphere(radius: f32, segments: u32, rings: u32, inward: bool) -> Mesh {
        let m = Mesh::sphere_zone(radius, segments, rings, 0.0, std::f32::consts::PI);
        if inward { m.flipped() } else { m }
    }

    /// Part of a sphere between polar angles `theta0` and `theta1` (0 = +z pole): hair caps,
    /// domes.
    pub fn sphere_zone(radius: f32, segments: u32, rings: u32, theta0: f32, theta1: f32) -> Mesh {
        let segments = segments.max(3);
        let rings = rings.max(1);
        let mut m = Mesh::new();
        for r in 0..=rings {
            let v = r as f32 / rings as f32;
            let theta = theta0 + (theta1 - theta0) * v;
            for s in 0..=segments {
                let u = s as f32 / segments as f32;
                let phi = u * std::f32::consts::TAU;
                let n = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                m.push_vertex(n * radius, n, Vec2::new(u, v));
            }
        }
        let w = segments + 1;
        let pole_top = theta0 <= 1e-6;
        let pole_bottom = theta1 >= std::f32::consts::PI - 1e-6;
        for r in 0..rings {
            for s in 0..segments {
                let [a, b, c, d] = grid_cell(r, s, w);
                if !(pole_bottom && r + 1 == rings) {
                    m.push_triangle(a, b, c);
                }
                if !(pole_top && r == 0) {
                    m.push_triangle(a, c, d);
                }
            }
        }
        m
    }

    /// A cylinder along z centred on the origin.
    pub fn cylinder(radius: f32, height: f32, segments: u32, caps: bool) -> Mesh {
        Mesh::frustum(radius, radius, height, segments, caps)
    }

    /// A truncated cone along z centred on the origin (`r_top` = 0 gives a cone). Side UVs: u
    /// around, v = 0 at the top; cap UVs: the disc inscribed in [0, 1]².
    pub fn frustum(r_bottom: f32, r_top: f32, height: f32, segments: u32, caps: bool) -> Mesh {
        let segments = segments.max(3);
        let mut m = Mesh::new();
        let h2 = height * 0.5;
        for s in 0..=segments {
            let u = s as f32 / segments as f32;
            let phi = u * std::f32::consts::TAU;
            let (sn, cs) = phi.sin_cos();
            let n = Vec3::new(cs * height, sn * height, r_bottom - r_top);
            m.push_vertex(Vec3::new(cs * r_bottom, sn * r_bottom, -h2), n, Vec2::new(u, 1.0));
            m.push_vertex(Vec3::new(cs * r_top, sn * r_top, h2), n, Vec2::new(u, 0.0));
        }
        for s in 0..segments {
            let a = 2 * s;
            let b = 2 * (s + 1);
            let c = b + 1;
            let d = a + 1;
            m.push_triangle(a, b, c);
            if r_top > 0.0 {
                m.push_triangle(a, c, d);
            }
        }
        if caps {
            for (z, r, up) in [(h2, r_top, true), (-h2, r_bottom, false)] {
                if r <= 0.0 {
                    continue;
                }
                let n = if up { Vec3::Z } else { -Vec3::Z };
                let centre = m.push_vertex(Vec3::new(0.0, 0.0, z), n, Vec2::splat(0.5));
                let first = m.positions.len() as u32;
                for s in 0..=segments {
                    let phi = s as f32 / segments as f32 * std::f32::consts::TAU;
                    let (sn, cs) = phi.sin_cos();
                    let uv = Vec2::new(0.5 + 0.5 * cs, 0.5 - 0.5 * sn);
                    m.push_vertex(Vec3::new(cs * r, sn * r, z), n, uv);
                }
                for s in 0..segments {
                    if up {
                        m.push_triangle(centre, first + s, first + s + 1);
                    } else {
                        m.push_triangle(centre, first + s + 1, first + s);
                    }
                }
            }
        }
        m
    }

    /// A torus around the z axis (bicycle tyres).
    pub fn torus(major: f32, minor: f32, seg_major: u32, seg_minor: u32) -> Mesh {
        let (sm, sn) = (seg_major.max(3), seg_minor.max(3));
        let mut m = Mesh::new();
        for i in 0..=sm {
            let u = i as f32 / sm as f32;
            let phi = u * std::f32::consts::TAU;
            for j in 0..=sn {
                let v = j as f32 / sn as f32;
                let psi = v * std::f32::consts::TAU;
                let n = Vec3::new(psi.cos() * phi.cos(), psi.cos() * phi.sin(), psi.sin());
                let p = Vec3::new(
                    (major + minor * psi.cos()) * phi.cos(),
                    (major + minor * psi.cos()) * phi.sin(),
                    minor * psi.sin(),
                );
                m.push_vertex(p, n, Vec2::new(u, v));
            }
        }
        m.push_grid(sm, sn);
        m
    }

    /// A flat disc in the z = 0 plane, normal +z.
    pub fn disc(radius: f32, segments: u32) -> Mesh {
        let segments = segments.max(3);
        let mut m = Mesh::new();
        let centre = m.push_vertex(Vec3::ZERO, Vec3::Z, Vec2::splat(0.5));
        for s in 0..=segments {
            let phi = s as f32 / segments as f32 * std::f32::consts::TAU;
            let (sn, cs) = phi.sin_cos();
            m.push_vertex(
                Vec3::new(cs * radius, sn * radius, 0.0),
                Vec3::Z,
                Vec2::new(0.5 + 0.5 * cs, 0.5 - 0.5 * sn),
            );
        }
        for s in 0..segments {
            m.push_triangle(centre, 1 + s, 2 + s);
        }
        m
    }

    /// A square-section bar from `from` to `to` (limbs, tubes, poles): a cuboid whose long axis
    /// is the segment.
    pub fn beam(from: Vec3, to: Vec3, width: f32, depth: f32, uv: BoxUv) -> Mesh {
        let d = to - from;
        let len = d.length().max(1e-4);
        let rot = Quat::from_rotation_arc(Vec3::Z, d / len);
        let half = Vec3::new(width * 0.5, depth * 0.5, len * 0.5);
        Mesh::box_between(-half, half, uv).placed(rot, (from + to) * 0.5)
    }
}

/// The vertex indices of cell (`row`, `col`) of a grid whose rows hold `w` vertices, in order
/// around the cell: (row, col), (row + 1, col), (row + 1, col + 1), (row, col + 1).
fn grid_cell(row: u32, col: u32, w: u32) -> [u32; 4] {
    let a = row * w + col;
    [a, a + w, a + w + 1, a + 1]
}

fn newell_normal(p: &[Vec3; 4]) -> Vec3 {
    let mut n = Vec3::ZERO;
    for i in 0..4 {
        let a = p[i];
        let b = p[(i + 1) % 4];
        n += Vec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    n.normalize_or_zero()
}

/// Unit UV of hexahedron corner `i` on face `f`: u runs left to right seen from outside, v = 0 at
/// the top for side faces.
fn face_uv(f: usize, i: usize) -> Vec2 {
    let (x, y, z) = ((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32);
    match f {
        FACE_NEG_X => Vec2::new(1.0 - y, 1.0 - z),
        FACE_POS_X => Vec2::new(y, 1.0 - z),
        FACE_NEG_Y => Vec2::new(x, 1.0 - z),
        FACE_POS_Y => Vec2::new(1.0 - x, 1.0 - z),
        FACE_NEG_Z => Vec2::new(x, y),
        _ => Vec2::new(x, 1.0 - y),
    }
}

fn face_extent(p: &[Vec3; 4], uv: &[Vec2; 4]) -> (f32, f32) {
    // Average length of the edges that run along u and along v.
    let (mut w, mut h, mut nw, mut nh) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..4 {
        let (a, b) = (k, (k + 1) % 4);
        let len = (p[a] - p[b]).length();
        if (uv[a].x - uv[b].x).abs() > 0.5 {
            w += len;
            nw += 1.0;
        } else {
            h += len;
            nh += 1.0;
        }
    }
    (w / f32::max(nw, 1.0), h / f32::max(nh, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Winding and stored normals agree and point away from the centre of each convex builder
    /// (towards it for the inward sphere): the renderer shades with them unchecked.
    #[test]
    fn builders_wind_counter_clockwise_with_outward_normals() {
        let cases: Vec<(&str, Mesh, f32)> = vec![
            ("plane", Mesh::plane_subdivided(4.0, 2.0, 3, 2), 0.0),
            ("cuboid", Mesh::cuboid(Vec3::new(1.0, 2.0, 3.0)), 1.0),
            ("sphere", Mesh::uv_sphere(2.0, 16, 8, false), 1.0),
            ("inward sphere", Mesh::uv_sphere(2.0, 16, 8, true), -1.0),
            ("cylinder", Mesh::cylinder(0.5, 2.0, 12, true), 1.0),
            ("cone", Mesh::frustum(1.0, 0.0, 2.0, 12, true), 1.0),
            ("torus", Mesh::torus(2.0, 0.5, 16, 8), 0.0),
            (
                "beam",
                Mesh::beam(
                    Vec3::ZERO,
                    Vec3::new(1.0, 2.0, 3.0),
                    0.2,
                    0.3,
                    BoxUv::cell(UvRect::UNIT),
                )
                .translated(-Vec3::new(0.5, 1.0, 1.5)),
                1.0,
            ),
        ];
        for (name, m, outward) in cases {
            m.validate().unwrap();
            for t in m.indices.chunks_exact(3) {
                let p = [0, 1, 2].map(|k| Vec3::from(m.positions[t[k] as usize]));
                let geo = (p[1] - p[0]).cross(p[2] - p[0]);
                assert!(geo.length() > 0.0, "{name}: degenerate triangle");
                for &i in t {
                    assert!(
                        geo.dot(Vec3::from(m.normals[i as usize])) > 0.0,
                        "{name}: normal against winding"
                    );
                }
                let c = (p[0] + p[1] + p[2]) / 3.0;
                if outward != 0.0 {
                    assert!(geo.dot(c) * outward > 0.0, "{name}: face not outward");
                }
            }
        }
        assert!(Mesh::plane(1.0, 1.0).normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
    }
}
