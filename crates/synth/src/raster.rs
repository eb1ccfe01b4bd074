//! A software rasteriser with the paper's camera: near-plane clipping,
//! a z-buffer sampled at pixel centres, deferred shading (Lambert, ambient
//! and a Blinn–Phong highlight; procedural textures in world coordinates;
//! a sky and distance haze) and optional supersampling.
//!
//! Visibility is resolved first (which triangle owns each sample), then
//! each sample is shaded once: its world point is the intersection of the
//! pixel's viewing ray with the owner's plane, which is exactly the
//! perspective-correct interpolation of the triangle.

use geometry::{Camera, Pose};
use glam::{DMat3, DVec2, DVec3};

use crate::error::{Error, Result};

/// An owner id for samples no triangle covers (sky).
pub const NO_OWNER: u32 = u32::MAX;

/// How a surface looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Car paint: the colour, a strong highlight.
    Paint([f32; 3]),
    /// Dark tinted glass reflecting the sky.
    Glass,
    /// Tyre rubber.
    Rubber,
    /// Polished rim.
    Chrome,
    /// A lamp (bright, slightly emissive).
    Lamp([f32; 3]),
    /// Asphalt with lane markings along a road.
    Road(Road),
    /// Grass.
    Grass,
    /// Paving slabs.
    Pavement,
    /// A building wall with a grid of windows.
    Wall([f32; 3]),
    /// Tree bark.
    Bark,
    /// Leaves.
    Foliage([f32; 3]),
    /// A plain surface with a little texture.
    Plain([f32; 3]),
}

/// A straight road on the ground: its centre line through `origin` along
/// `direction`, lanes of `lane_width`, `lanes` lanes in all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Road {
    /// A point of the centre line (ground coordinates x, y).
    pub origin: DVec2,
    /// Unit direction of the road.
    pub direction: DVec2,
    /// Width of one lane, metres.
    pub lane_width: f64,
    /// Number of lanes.
    pub lanes: u32,
    /// Grey level of the asphalt, `[0, 1]`.
    pub grey: f32,
}

/// One triangle of a scene in world (car-frame) coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tri {
    /// Corners.
    pub v: [DVec3; 3],
    /// Index into the scene's materials.
    pub material: u16,
    /// Which object it belongs to (reported in [`Frame::owner`]).
    pub object: u32,
}

/// The light of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// Unit vector towards the sun.
    pub sun: DVec3,
    /// Sun colour and strength.
    pub sun_colour: [f32; 3],
    /// Ambient (sky) light.
    pub ambient: [f32; 3],
    /// Sky colour at the zenith.
    pub sky_top: [f32; 3],
    /// Sky colour at the horizon (also the haze colour).
    pub sky_horizon: [f32; 3],
    /// Distance at which haze reaches 63 %, metres.
    pub haze: f64,
    /// A soft shadow on the ground: centre, half extents (x, y) in metres,
    /// darkness in `[0, 1]`.
    pub ground_shadow: Option<(DVec2, DVec2, f32)>,
    /// Height of the ground plane (where the shadow lies).
    pub ground_z: f64,
}

/// A rendered frame: linear colour in `[0, 1]` and the owner of every
/// pixel centre.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major colours.
    pub colour: Vec<[f32; 3]>,
    /// Row-major object id of the triangle seen at each pixel centre
    /// ([`NO_OWNER`] for sky).
    pub owner: Vec<u32>,
}

/// Everything pass 1 needs of a triangle in camera space.
struct Projected {
    /// Screen positions and inverse depths of the (clipped) corners.
    s: [DVec2; 3],
    w: [f64; 3],
    tri: u32,
}

/// A camera set to a pose, with the pose-only quantities computed once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct View {
    r: DMat3,
    pub(crate) centre: DVec3,
    f: DVec2,
    pp: DVec2,
    width: u32,
    height: u32,
}

impl View {
    pub(crate) fn new(camera: &Camera, pose: &Pose) -> View {
        let shift = DVec2::new(pose.u.tan(), pose.v.tan()) * camera.focal();
        View {
            r: Camera::rotation(pose),
            centre: Camera::centre(pose),
            f: camera.focal(),
            pp: camera.principal_point() + shift,
            width: camera.width(),
            height: camera.height(),
        }
    }

    fn camera_point(&self, p: DVec3) -> DVec3 {
        self.r * (p - self.centre)
    }

    fn screen_point(&self, c: DVec3) -> DVec2 {
        self.pp + self.f * DVec2::new(c.x / c.z, c.y / c.z)
    }

    /// The world direction of the ray through image point `q`.
    fn ray(&self, q: DVec2) -> DVec3 {
        let d = (q - self.pp) / self.f;
        self.r.transpose() * DVec3::new(d.x, d.y, 1.0)
    }
}

/// Depth of the near clipping plane, metres.
const NEAR: f64 = 0.05;

/// Resolves visibility at the centres of a `width × height` grid: for each
/// sample the index of the nearest triangle of `tris` (or `u32::MAX`).
fn visibility(view: &View, tris: &[Tri]) -> Vec<u32> {
    let (w, h) = (view.width as usize, view.height as usize);
    let mut depth = vec![0f64; w * h]; // inverse depth; 0 = infinitely far
    let mut owner = vec![u32::MAX; w * h];
    let mut poly: Vec<DVec3> = Vec::with_capacity(4);
    let mut clipped: Vec<DVec3> = Vec::with_capacity(4);
    for (ti, t) in tris.iter().enumerate() {
        poly.clear();
        poly.extend(t.v.iter().map(|&p| view.camera_point(p)));
        if poly.iter().all(|c| c.z < NEAR) {
            continue;
        }
        clip_near(&poly, &mut clipped);
        if clipped.len() < 3 {
            continue;
        }
        let screen: Vec<(DVec2, f64)> =
            clipped.iter().map(|&c| (view.screen_point(c), 1.0 / c.z)).collect();
        for k in 1..screen.len() - 1 {
            let p = Projected {
                s: [screen[0].0, screen[k].0, screen[k + 1].0],
                w: [screen[0].1, screen[k].1, screen[k + 1].1],
                tri: ti as u32,
            };
            raster_triangle(&p, w, h, &mut depth, &mut owner);
        }
    }
    owner
}

/// Sutherland–Hodgman against `z ≥ NEAR`.
fn clip_near(poly: &[DVec3], out: &mut Vec<DVec3>) {
    out.clear();
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (ina, inb) = (a.z >= NEAR, b.z >= NEAR);
        if ina {
            out.push(a);
        }
        if ina != inb {
            let t = (NEAR - a.z) / (b.z - a.z);
            out.push(a.lerp(b, t));
        }
    }
}

/// Scan-converts one triangle at pixel centres with a depth test on the
/// inverse depth (interpolated linearly in screen space, which is exact).
fn raster_triangle(p: &Projected, w: usize, h: usize, depth: &mut [f64], owner: &mut [u32]) {
    let [a, b, c] = p.s;
    let area = (b - a).perp_dot(c - a);
    if area.is_nan() || area.abs() <= 1e-12 {
        return;
    }
    let (minx, maxx) = (a.x.min(b.x).min(c.x), a.x.max(b.x).max(c.x));
    let (miny, maxy) = (a.y.min(b.y).min(c.y), a.y.max(b.y).max(c.y));
    // Pixel i is sampled at i + 0.5.
    let x0 = (minx - 0.5).ceil().max(0.0);
    let x1 = (maxx - 0.5).floor().min(w as f64 - 1.0);
    let y0 = (miny - 0.5).ceil().max(0.0);
    let y1 = (maxy - 0.5).floor().min(h as f64 - 1.0);
    if x0 > x1 || y0 > y1 {
        return;
    }
    let inv = 1.0 / area;
    // Barycentric weights are affine in (x, y): l_k = ax_k·x + ay_k·y + c_k.
    let edge = |p0: DVec2, p1: DVec2| {
        // Signed area of (p0, p1, q) / area, as an affine function of q.
        let ax = -(p1.y - p0.y) * inv;
        let ay = (p1.x - p0.x) * inv;
        let c0 = (p0.x * p1.y - p1.x * p0.y) * inv;
        (ax, ay, c0)
    };
    let e = [edge(b, c), edge(c, a), edge(a, b)];
    // Inverse depth as an affine function too.
    let (zx, zy, zc) = (
        e[0].0 * p.w[0] + e[1].0 * p.w[1] + e[2].0 * p.w[2],
        e[0].1 * p.w[0] + e[1].1 * p.w[1] + e[2].1 * p.w[2],
        e[0].2 * p.w[0] + e[1].2 * p.w[1] + e[2].2 * p.w[2],
    );
    for yi in y0 as usize..=y1 as usize {
        let y = yi as f64 + 0.5;
        // The covered span of this row from the three edge functions.
        let (mut lo, mut hi) = (x0, x1 + 1.0);
        let mut empty = false;
        for &(ax, ay, c0) in &e {
            let r = ay * y + c0; // l = ax·x + r ≥ 0
            if ax.abs() < 1e-300 {
                if r < 0.0 {
                    empty = true;
                }
                continue;
            }
            let xs = -r / ax - 0.5; // l ≥ 0 ⇔ x ≥ −r/ax (ax > 0); pixel i at i + 0.5
            if ax > 0.0 {
                lo = lo.max(xs.ceil());
            } else {
                hi = hi.min(xs.floor() + 1.0);
            }
        }
        if empty || lo >= hi {
            continue;
        }
        let row = yi * w;
        for xi in lo as usize..hi as usize {
            let x = xi as f64 + 0.5;
            // Guard the span rounding with the exact test.
            if e.iter().any(|&(ax, ay, c0)| ax * x + ay * y + c0 < 0.0) {
                continue;
            }
            let z = zx * x + zy * y + zc;
            let k = row + xi;
            if z > depth[k] {
                depth[k] = z;
                owner[k] = p.tri;
            }
        }
    }
}

/// Renders the triangles: `supersample` samples per pixel side (1 or an
/// odd number, so that the middle sample of each pixel is its centre and
/// [`Frame::owner`] is exact at pixel centres).
///
/// # Errors
/// [`Error::InvalidParameter`] for an even or zero `supersample`, a
/// material index out of range, or a non-finite vertex.
pub fn render(
    camera: &Camera,
    pose: &Pose,
    tris: &[Tri],
    materials: &[Material],
    light: &Lighting,
    supersample: u32,
) -> Result<Frame> {
    if supersample == 0 || supersample % 2 == 0 || supersample > 7 {
        return Err(Error::InvalidParameter {
            what: "supersample",
            message: format!("{supersample} (must be 1, 3, 5 or 7)"),
        });
    }
    if let Some(t) = tris.iter().find(|t| t.material as usize >= materials.len()) {
        return Err(Error::InvalidParameter {
            what: "triangle material",
            message: format!("index {} of {} materials", t.material, materials.len()),
        });
    }
    if tris.iter().any(|t| t.v.iter().any(|v| !v.is_finite())) {
        return Err(Error::InvalidParameter {
            what: "triangle",
            message: "a vertex is not finite".into(),
        });
    }
    let s = supersample;
    let big = camera
        .scaled(f64::from(s))
        .map_err(|e| Error::InvalidParameter { what: "camera", message: e.to_string() })?;
    let view = View::new(&big, pose);
    let vis = visibility(&view, tris);
    let normals: Vec<DVec3> =
        tris.iter().map(|t| (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).normalize_or_zero()).collect();
    let (bw, bh) = (big.width() as usize, big.height() as usize);
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let mut colour = vec![[0f32; 3]; w * h];
    let mut owner = vec![NO_OWNER; w * h];
    let norm = 1.0 / (s * s) as f32;
    let mid = (s / 2) as usize;
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0f32; 3];
            for sy in 0..s as usize {
                for sx in 0..s as usize {
                    let (bx, by) = (x * s as usize + sx, y * s as usize + sy);
                    let t = vis[by * bw + bx];
                    let q = DVec2::new(bx as f64 + 0.5, by as f64 + 0.5);
                    let c = shade(&view, q, t, tris, &normals, materials, light);
                    for k in 0..3 {
                        acc[k] += c[k];
                    }
                    if sx == mid && sy == mid && t != u32::MAX {
                        owner[y * w + x] = tris[t as usize].object;
                    }
                }
            }
            colour[y * w + x] = acc.map(|v| v * norm);
        }
    }
    debug_assert_eq!(bh, h * s as usize);
    Ok(Frame { width: camera.width(), height: camera.height(), colour, owner })
}

/// The pixel-centre mask of the triangles of one object rendered alone
/// (no occluders): the amodal mask.
pub fn silhouette(camera: &Camera, pose: &Pose, tris: &[Tri]) -> Vec<bool> {
    let view = View::new(camera, pose);
    visibility(&view, tris).into_iter().map(|t| t != u32::MAX).collect()
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

fn scale(a: [f32; 3], s: f32) -> [f32; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn sky(light: &Lighting, dir: DVec3) -> [f32; 3] {
    let e = (dir.z / dir.length()) as f32;
    if e >= 0.0 {
        mix(light.sky_horizon, light.sky_top, e.powf(0.6))
    } else {
        // Below the horizon beyond the ground's edge: distant haze.
        scale(light.sky_horizon, 0.85)
    }
}

#[allow(clippy::too_many_arguments)]
fn shade(
    view: &View,
    q: DVec2,
    t: u32,
    tris: &[Tri],
    normals: &[DVec3],
    materials: &[Material],
    light: &Lighting,
) -> [f32; 3] {
    let dir = view.ray(q);
    if t == u32::MAX {
        return sky(light, dir);
    }
    let tri = &tris[t as usize];
    let mut n = normals[t as usize];
    let denom = n.dot(dir);
    let p = if denom.abs() > 1e-12 {
        view.centre + dir * (n.dot(tri.v[0] - view.centre) / denom)
    } else {
        (tri.v[0] + tri.v[1] + tri.v[2]) / 3.0
    };
    if denom > 0.0 {
        n = -n; // two-sided: face the camera
    }
    let to_eye = (view.centre - p).normalize_or_zero();
    let (albedo, specular, shininess, emit) = surface(&materials[tri.material as usize], p, n);
    let diffuse = n.dot(light.sun).max(0.0) as f32;
    let mut shadow = 1.0f32;
    if let Some((c, half, dark)) = light.ground_shadow {
        if (p.z - light.ground_z).abs() < 0.02 {
            let d = (p.truncate() - c) / half;
            let r = d.length_squared() as f32;
            shadow = 1.0 - dark * (-(r * r) * 1.5).exp();
        }
    }
    let hv = (light.sun + to_eye).normalize_or_zero();
    let spec =
        if diffuse > 0.0 { (n.dot(hv).max(0.0) as f32).powf(shininess) * specular } else { 0.0 };
    let mut c = [0f32; 3];
    for k in 0..3 {
        c[k] =
            albedo[k] * (light.ambient[k] + light.sun_colour[k] * diffuse * shadow) * shadow.sqrt()
                + spec * light.sun_colour[k] * shadow
                + emit[k];
    }
    if matches!(materials[tri.material as usize], Material::Glass) {
        // Glass mirrors the sky a little (Fresnel-like at grazing angles).
        let refl = dir - 2.0 * dir.dot(n) * n;
        let f = 0.15 + 0.5 * (1.0 - to_eye.dot(n).abs() as f32).powi(3);
        c = mix(c, sky(light, refl), f.min(0.7));
    }
    let dist = (p - view.centre).length();
    let fog = 1.0 - (-dist / light.haze).exp() as f32;
    mix(c, light.sky_horizon, fog)
}

/// Albedo, specular strength, shininess and emission of a material at a
/// world point with normal `n`.
fn surface(m: &Material, p: DVec3, n: DVec3) -> ([f32; 3], f32, f32, [f32; 3]) {
    const NONE: [f32; 3] = [0.0; 3];
    match *m {
        Material::Paint(c) => (c, 0.6, 40.0, NONE),
        Material::Glass => ([0.04, 0.05, 0.06], 0.9, 80.0, NONE),
        Material::Rubber => ([0.05, 0.05, 0.05], 0.05, 8.0, NONE),
        Material::Chrome => ([0.55, 0.56, 0.58], 0.8, 30.0, NONE),
        Material::Lamp(c) => (c, 0.8, 60.0, scale(c, 0.25)),
        Material::Road(r) => (road(&r, p), 0.02, 4.0, NONE),
        Material::Grass => {
            let v = (0.75 + 0.5 * fbm(p.x * 3.0, p.y * 3.0)) as f32;
            ([0.16 * v, 0.32 * v, 0.1 * v], 0.0, 1.0, NONE)
        }
        Material::Pavement => {
            let (fx, fy) = ((p.x * 2.0).rem_euclid(1.0), (p.y * 2.0).rem_euclid(1.0));
            let joint = if fx < 0.04 || fy < 0.04 { 0.7 } else { 1.0 };
            let v = ((0.85 + 0.3 * fbm(p.x * 5.0, p.y * 5.0)) * joint) as f32;
            ([0.55 * v, 0.53 * v, 0.5 * v], 0.02, 4.0, NONE)
        }
        Material::Wall(c) => {
            let up = DVec3::Z;
            let side = up.cross(n).normalize_or_zero();
            let (u, v) = (p.dot(side), p.z);
            let (fu, fv) = (u.rem_euclid(3.2), (v - 0.4).rem_euclid(3.0));
            let window = n.z.abs() < 0.5 && fu > 0.8 && fu < 2.4 && fv > 1.0 && fv < 2.4 && v > 1.0;
            if window {
                ([0.08, 0.1, 0.13], 0.7, 60.0, NONE)
            } else {
                let t = (0.85 + 0.3 * fbm(u * 2.0, v * 2.0)) as f32;
                (scale(c, t), 0.05, 6.0, NONE)
            }
        }
        Material::Bark => {
            let t = (0.7 + 0.6 * fbm(p.z * 8.0, (p.x + p.y) * 20.0)) as f32;
            ([0.25 * t, 0.18 * t, 0.12 * t], 0.0, 1.0, NONE)
        }
        Material::Foliage(c) => {
            let t = (0.55 + 0.9 * fbm(p.x * 6.0 + p.z * 3.0, p.y * 6.0 - p.z * 2.0)) as f32;
            (scale(c, t), 0.05, 8.0, NONE)
        }
        Material::Plain(c) => {
            let t = (0.9 + 0.2 * fbm(p.x * 4.0 + p.z, p.y * 4.0 - p.z)) as f32;
            (scale(c, t), 0.1, 10.0, NONE)
        }
    }
}

/// Asphalt with lane lines (dashed between lanes, solid at the edges) and
/// pavement beyond the road.
fn road(r: &Road, p: DVec3) -> [f32; 3] {
    let d = p.truncate() - r.origin;
    let along = d.dot(r.direction);
    let across = d.perp_dot(r.direction);
    let half = r.lane_width * r.lanes as f64 / 2.0;
    if across.abs() > half + 0.4 {
        let (fx, fy) = ((along * 1.5).rem_euclid(1.0), (across * 1.5).rem_euclid(1.0));
        let joint = if fx < 0.05 || fy < 0.05 { 0.75 } else { 1.0 };
        let v = ((0.85 + 0.3 * fbm(p.x * 4.0, p.y * 4.0)) * joint) as f32;
        return [0.5 * v, 0.49 * v, 0.46 * v];
    }
    let noise = (0.8 + 0.4 * fbm(p.x * 6.0, p.y * 6.0)) as f32;
    let g = r.grey * noise;
    let asphalt = [g, g, g * 1.03];
    let line = 0.12;
    let edge = (across.abs() - (half - 0.25)).abs() < line / 2.0;
    let k = (across + half) / r.lane_width;
    let between = (k - k.round()).abs() * r.lane_width < line / 2.0
        && k.round() > 0.5
        && (k.round() as u32) < r.lanes;
    let dashed = between && along.rem_euclid(9.0) < 3.0;
    if edge || dashed {
        [0.8, 0.8, 0.76]
    } else {
        asphalt
    }
}

/// Integer lattice hash to `[0, 1)`.
fn hash(x: i64, y: i64) -> f64 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in `[0, 1)`.
fn noise(x: f64, y: f64) -> f64 {
    let (xf, yf) = (x.floor(), y.floor());
    let (xi, yi) = (xf as i64, yf as i64);
    let (tx, ty) = (x - xf, y - yf);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = hash(xi, yi) + (hash(xi + 1, yi) - hash(xi, yi)) * sx;
    let b = hash(xi, yi + 1) + (hash(xi + 1, yi + 1) - hash(xi, yi + 1)) * sx;
    a + (b - a) * sy
}

/// Three octaves of value noise, in `[0, 1)`.
fn fbm(x: f64, y: f64) -> f64 {
    (noise(x, y) * 0.57 + noise(x * 2.03, y * 2.03) * 0.29 + noise(x * 4.1, y * 4.1) * 0.14) / 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light() -> Lighting {
        Lighting {
            sun: DVec3::new(0.3, -0.4, 0.8).normalize(),
            sun_colour: [1.0; 3],
            ambient: [0.3; 3],
            sky_top: [0.3, 0.5, 0.9],
            sky_horizon: [0.8, 0.85, 0.9],
            haze: 500.0,
            ground_shadow: None,
            ground_z: -1.0,
        }
    }

    /// A triangle's pixel-centre coverage equals the exact point-in-triangle
    /// test, and two triangles sharing an edge never overlap or leave a gap.
    #[test]
    fn coverage_is_exact_and_watertight() {
        let cam = Camera::new(64, 48).unwrap();
        let pose = Pose { azimuth: 0.0, elevation: 0.0, tilt: 0.0, depth: 5.0, u: 0.0, v: 0.0 };
        // A square in the plane y = 0 (facing the camera at a = 0), split
        // along a diagonal into two objects.
        let (a, b, c, d) = (
            DVec3::new(-1.0, 0.0, -0.7),
            DVec3::new(1.0, 0.0, -0.7),
            DVec3::new(1.0, 0.0, 0.7),
            DVec3::new(-1.0, 0.0, 0.7),
        );
        let tris = [
            Tri { v: [a, b, c], material: 0, object: 1 },
            Tri { v: [a, c, d], material: 0, object: 2 },
        ];
        let f = render(&cam, &pose, &tris, &[Material::Plain([0.5; 3])], &light(), 1).unwrap();
        let pa = cam.project(a, &pose).unwrap();
        let pc = cam.project(c, &pose).unwrap();
        for y in 0..48 {
            for x in 0..64 {
                let q = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let inside = q.x > pa.x.min(pc.x) + 1e-9
                    && q.x < pa.x.max(pc.x) - 1e-9
                    && q.y > pa.y.min(pc.y) + 1e-9
                    && q.y < pa.y.max(pc.y) - 1e-9;
                let o = f.owner[y * 64 + x];
                if inside {
                    assert!(o == 1 || o == 2, "gap at ({x},{y})");
                }
                if o != NO_OWNER {
                    assert!(q.x >= pa.x.min(pc.x) - 1e-9 && q.x <= pa.x.max(pc.x) + 1e-9);
                }
            }
        }
    }

    #[test]
    fn nearer_triangles_win_and_clipping_keeps_the_visible_part() {
        let cam = Camera::new(40, 30).unwrap();
        let pose = Pose { azimuth: 0.0, elevation: 0.0, tilt: 0.0, depth: 5.0, u: 0.0, v: 0.0 };
        // Camera at (0, −5, 0) looking along +y.
        let quad = |y: f64, s: f64, object| {
            [
                Tri {
                    v: [DVec3::new(-s, y, -s), DVec3::new(s, y, -s), DVec3::new(s, y, s)],
                    material: 0,
                    object,
                },
                Tri {
                    v: [DVec3::new(-s, y, -s), DVec3::new(s, y, s), DVec3::new(-s, y, s)],
                    material: 0,
                    object,
                },
            ]
        };
        let mut tris = quad(2.0, 10.0, 7).to_vec(); // far, big
        tris.extend(quad(0.0, 0.5, 3)); // near, small
        let f = render(&cam, &pose, &tris, &[Material::Plain([0.5; 3])], &light(), 1).unwrap();
        assert_eq!(f.owner[15 * 40 + 20], 3);
        assert_eq!(f.owner[0], 7);
        // A ground plane passing under and behind the camera is clipped,
        // not mirrored: only the lower half of the image sees it.
        let g = -1.0;
        let ground = [
            Tri {
                v: [
                    DVec3::new(-500.0, -50.0, g),
                    DVec3::new(500.0, -50.0, g),
                    DVec3::new(500.0, 500.0, g),
                ],
                material: 0,
                object: 9,
            },
            Tri {
                v: [
                    DVec3::new(-500.0, -50.0, g),
                    DVec3::new(500.0, 500.0, g),
                    DVec3::new(-500.0, 500.0, g),
                ],
                material: 0,
                object: 9,
            },
        ];
        let f = render(&cam, &pose, &ground, &[Material::Plain([0.5; 3])], &light(), 1).unwrap();
        for y in 0..30 {
            let seen = f.owner[y * 40 + 20] == 9;
            assert_eq!(seen, y >= 15, "row {y}");
        }
    }

    #[test]
    fn supersampling_keeps_centre_ownership_and_rejects_even_factors() {
        let cam = Camera::new(32, 24).unwrap();
        let pose = Pose { azimuth: 0.3, elevation: 1.0, tilt: 0.0, depth: 6.0, u: 0.0, v: 0.0 };
        let tris = [Tri {
            v: [DVec3::new(-1.0, 0.0, -0.5), DVec3::new(1.2, 0.2, -0.4), DVec3::new(0.1, 0.0, 0.9)],
            material: 0,
            object: 1,
        }];
        let m = [Material::Paint([0.8, 0.1, 0.1])];
        let a = render(&cam, &pose, &tris, &m, &light(), 1).unwrap();
        let b = render(&cam, &pose, &tris, &m, &light(), 3).unwrap();
        assert_eq!(a.owner, b.owner);
        assert_ne!(a.colour, b.colour, "edges are antialiased");
        assert!(render(&cam, &pose, &tris, &m, &light(), 2).is_err());
        let bad = [Tri { material: 4, ..tris[0] }];
        assert!(render(&cam, &pose, &bad, &m, &light(), 1).is_err());
    }
}
