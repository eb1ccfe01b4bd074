//! Parametric cars from blueprint-like parameters: a side profile (the
//! "side" blueprint) lofted across the width with rounded shoulders and a
//! tumblehome (the "front/back" blueprints), wheels, glass and lights as
//! separate parts.

use std::path::Path;

use geometry::{MeshFormat, NormaliseParams, Origin, TriMesh};
use glam::{DVec2, DVec3};

use crate::error::{check_range, Error, Result};
use crate::rng::Rng;

/// The body types the generator knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyType {
    /// Three boxes: hood, cabin, trunk.
    Sedan,
    /// Short tail, steep rear window reaching the bumper.
    Hatchback,
    /// Long roof down to a near-vertical tailgate.
    Wagon,
    /// Tall wagon with high clearance and big wheels.
    Suv,
}

impl BodyType {
    /// Every body type, in a fixed order.
    pub const ALL: [BodyType; 4] =
        [BodyType::Sedan, BodyType::Hatchback, BodyType::Wagon, BodyType::Suv];

    /// Lower-case name (`sedan`, …).
    pub fn name(self) -> &'static str {
        match self {
            BodyType::Sedan => "sedan",
            BodyType::Hatchback => "hatchback",
            BodyType::Wagon => "wagon",
            BodyType::Suv => "suv",
        }
    }
}

/// What a triangle of a car is made of (for its colour).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Part {
    /// Painted body panels.
    Body,
    /// Windows.
    Window,
    /// Tyre rubber.
    Tyre,
    /// Wheel rim.
    Rim,
    /// Head lamps.
    Headlight,
    /// Tail lamps.
    Taillight,
}

/// The blueprint of one car. Lengths in metres, slopes in radians from the
/// horizontal; heights are measured from the ground.
#[derive(Clone, Debug, PartialEq)]
pub struct CarParams {
    /// Body type (changes how the rear is drawn).
    pub body: BodyType,
    /// Bumper to bumper.
    pub length: f64,
    /// Body width without mirrors.
    pub width: f64,
    /// Roof height.
    pub height: f64,
    /// Height of the body's underside.
    pub clearance: f64,
    /// Height of the window sills (the beltline).
    pub beltline: f64,
    /// From the front bumper to the windshield's base.
    pub hood_length: f64,
    /// From the rear bumper to the rear window's base (the trunk lid).
    pub deck_length: f64,
    /// Windshield slope.
    pub windshield_slope: f64,
    /// Rear window slope.
    pub rear_slope: f64,
    /// Fraction of the half width the roof loses to the tumblehome.
    pub tumblehome: f64,
    /// Wheel radius (tyre included).
    pub wheel_radius: f64,
    /// Distance between the axles.
    pub wheelbase: f64,
    /// Shift of the axles towards the front.
    pub axle_shift: f64,
    /// Roundness of the profile and the shoulders, `[0, 1]`.
    pub roundness: f64,
}

impl CarParams {
    /// The average car of a body type (typical European dimensions).
    pub fn mean(body: BodyType) -> CarParams {
        let deg = f64::to_radians;
        let sedan = CarParams {
            body,
            length: 4.6,
            width: 1.8,
            height: 1.45,
            clearance: 0.16,
            beltline: 0.95,
            hood_length: 1.05,
            deck_length: 0.85,
            windshield_slope: deg(30.0),
            rear_slope: deg(28.0),
            tumblehome: 0.18,
            wheel_radius: 0.32,
            wheelbase: 2.7,
            axle_shift: 0.05,
            roundness: 0.5,
        };
        match body {
            BodyType::Sedan => sedan,
            BodyType::Hatchback => CarParams {
                length: 4.1,
                width: 1.75,
                height: 1.47,
                hood_length: 0.9,
                deck_length: 0.1,
                rear_slope: deg(55.0),
                wheelbase: 2.55,
                ..sedan
            },
            BodyType::Wagon => CarParams {
                length: 4.7,
                hood_length: 1.05,
                deck_length: 0.06,
                rear_slope: deg(72.0),
                height: 1.5,
                ..sedan
            },
            BodyType::Suv => CarParams {
                length: 4.6,
                width: 1.88,
                height: 1.72,
                clearance: 0.24,
                beltline: 1.1,
                hood_length: 1.0,
                deck_length: 0.06,
                windshield_slope: deg(36.0),
                rear_slope: deg(70.0),
                wheel_radius: 0.37,
                wheelbase: 2.75,
                tumblehome: 0.14,
                ..sedan
            },
        }
    }

    /// The "mean sedan" of the default wireframe model.
    pub fn mean_sedan() -> CarParams {
        CarParams::mean(BodyType::Sedan)
    }

    /// A random car of the given type: every dimension drawn around the
    /// type's mean (about ±8 % for sizes, ±6° for slopes), redrawn until
    /// the blueprint is consistent.
    pub fn random(body: BodyType, rng: &mut Rng) -> CarParams {
        let m = CarParams::mean(body);
        loop {
            let mut s = |v: f64, rel: f64| v * (1.0 + rng.range(-rel, rel));
            let length = s(m.length, 0.08);
            let scale = length / m.length;
            let mut p = CarParams {
                body,
                length,
                width: s(m.width, 0.05),
                height: s(m.height, 0.05),
                clearance: s(m.clearance, 0.15),
                beltline: s(m.beltline, 0.06),
                hood_length: s(m.hood_length * scale, 0.12),
                deck_length: s(m.deck_length * scale, 0.15),
                windshield_slope: m.windshield_slope,
                rear_slope: m.rear_slope,
                tumblehome: s(m.tumblehome, 0.3),
                wheel_radius: s(m.wheel_radius, 0.08),
                wheelbase: s(m.wheelbase * scale, 0.04),
                axle_shift: m.axle_shift,
                roundness: 0.0,
            };
            p.windshield_slope += rng.range(-6.0, 6.0).to_radians();
            p.rear_slope += rng.range(-6.0, 6.0).to_radians();
            p.axle_shift += rng.range(-0.08, 0.08);
            p.roundness = rng.range(0.15, 0.95);
            if p.validate().is_ok() {
                return p;
            }
        }
    }

    /// A random car of a random body type.
    pub fn random_any(rng: &mut Rng) -> CarParams {
        let body = BodyType::ALL[rng.below(BodyType::ALL.len())];
        CarParams::random(body, rng)
    }

    /// Checks every range and that the parts fit together.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending value.
    pub fn validate(&self) -> Result<()> {
        check_range("car length", self.length, 2.0, 8.0)?;
        check_range("car width", self.width, 1.0, 3.0)?;
        check_range("car height", self.height, 0.8, 3.0)?;
        check_range("clearance", self.clearance, 0.05, 0.6)?;
        check_range("beltline", self.beltline, self.clearance + 0.2, self.height - 0.2)?;
        check_range("hood length", self.hood_length, 0.2, self.length * 0.45)?;
        check_range("deck length", self.deck_length, 0.02, self.length * 0.4)?;
        let (lo, hi) = (10f64.to_radians(), 85f64.to_radians());
        check_range("windshield slope", self.windshield_slope, lo, hi)?;
        check_range("rear slope", self.rear_slope, lo, hi)?;
        check_range("tumblehome", self.tumblehome, 0.0, 0.5)?;
        check_range("wheel radius", self.wheel_radius, 0.15, self.beltline * 0.6)?;
        check_range("wheel radius", self.wheel_radius, self.clearance + 0.02, 1.0)?;
        check_range("roundness", self.roundness, 0.0, 1.0)?;
        let k = self.key_points();
        if k.roof_front - k.roof_rear < 0.4 {
            return Err(Error::InvalidParameter {
                what: "cabin",
                message: format!(
                    "the roof is {:.2} m long (hood, deck and window slopes leave too little)",
                    k.roof_front - k.roof_rear
                ),
            });
        }
        let (front, rear) = (self.axle(true), self.axle(false));
        if front + self.wheel_radius > self.length / 2.0 - 0.05
            || rear - self.wheel_radius < -self.length / 2.0 + 0.05
        {
            return Err(Error::InvalidParameter {
                what: "wheelbase",
                message: format!(
                    "wheels at x = {rear:.2} and {front:.2} m (radius {:.2}) stick out of a {:.2} m body",
                    self.wheel_radius, self.length
                ),
            });
        }
        Ok(())
    }

    /// x of the front (or rear) axle, before centring.
    fn axle(&self, front: bool) -> f64 {
        self.axle_shift + if front { self.wheelbase / 2.0 } else { -self.wheelbase / 2.0 }
    }

    fn key_points(&self) -> KeyPoints {
        let rise = self.height - self.beltline;
        let ws_base = self.length / 2.0 - self.hood_length;
        let rw_base = -self.length / 2.0 + self.deck_length;
        KeyPoints {
            ws_base,
            roof_front: ws_base - rise / self.windshield_slope.tan(),
            roof_rear: rw_base + rise / self.rear_slope.tan(),
            rw_base,
        }
    }

    /// Builds the mesh (see [`CarModel`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if [`CarParams::validate`] fails.
    pub fn build(&self) -> Result<CarModel> {
        self.validate()?;
        build(self)
    }
}

/// The x positions of the cabin's corners (before centring).
struct KeyPoints {
    ws_base: f64,
    roof_front: f64,
    roof_rear: f64,
    rw_base: f64,
}

/// A car as a triangle mesh with a [`Part`] per triangle.
///
/// The mesh is closed where it matters for rendering (the body is a closed
/// loft, the wheels closed cylinders; glass and lamps are thin panels just
/// outside the body), in metres, with the axes of `docs/conventions.md`
/// (x forward, y left, z up) and the origin at the area-weighted surface
/// centroid. Faces are wound counter-clockwise seen from outside.
#[derive(Clone, Debug)]
pub struct CarModel {
    /// The triangles.
    pub mesh: TriMesh,
    /// The part of every triangle.
    pub parts: Vec<Part>,
    /// Height of the ground (the lowest point of the tyres) in the car's frame.
    pub ground_z: f64,
}

impl CarModel {
    /// A model from any mesh: every triangle is [`Part::Body`].
    ///
    /// # Errors
    /// None today; kept fallible for meshes that need checks.
    pub fn from_mesh(mesh: TriMesh) -> Result<CarModel> {
        let ground_z = mesh.bounding_box().0.z;
        let parts = vec![Part::Body; mesh.triangles().len()];
        Ok(CarModel { mesh, parts, ground_z })
    }

    /// Reads an OBJ / OFF / three.js JSON mesh (by extension), brings it
    /// into the car frame with `normalise` (give a `target_length` for
    /// meshes not in metres) and makes it a [`CarModel`].
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be read, [`Error::Mesh`] if it does
    /// not parse or normalise, [`Error::InvalidParameter`] for an unknown
    /// extension.
    pub fn load(path: &Path, normalise: &NormaliseParams) -> Result<CarModel> {
        let name = path.display().to_string();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let format = MeshFormat::from_extension(ext).ok_or_else(|| Error::InvalidParameter {
            what: "mesh file",
            message: format!("{name}: unknown extension {ext:?} (obj, off or json)"),
        })?;
        let text = std::fs::read_to_string(path)
            .map_err(|source| Error::Io { path: name.clone(), source })?;
        let mesh = TriMesh::parse(format, &text)
            .and_then(|m| m.normalised(normalise))
            .map_err(|source| Error::Mesh { path: name, source })?;
        CarModel::from_mesh(mesh)
    }

    /// The triangles of one part.
    pub fn part_triangles(&self, part: Part) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        (0..self.parts.len()).filter(move |&t| self.parts[t] == part).map(|t| self.mesh.corners(t))
    }
}

/// The lateral positions of the loft's slices (as a fraction of the half
/// width); dense near the sides, where the shoulders round off.
const SLICES: [f64; 11] = [-1.0, -0.97, -0.88, -0.7, -0.4, 0.0, 0.4, 0.7, 0.88, 0.97, 1.0];

/// Glass of the windshield and rear window spans `|η| ≤` this (the rest
/// are the A and C pillars).
const GLASS_ETA: f64 = 0.88;

/// What a profile segment is.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Segment {
    Panel,
    Windshield,
    RearWindow,
    Nose,
    Tail,
}

fn build(p: &CarParams) -> Result<CarModel> {
    let k = p.key_points();
    let (xf, xr) = (p.length / 2.0, -p.length / 2.0);
    let (zb, h, g) = (p.beltline, p.height, p.clearance);
    let z_nose = zb - 0.1;
    let z_bumper = 0.5 * (g + z_nose);
    // The side profile, counter-clockwise in the (x, z) plane seen from the
    // car's right (+x right, +z up): bottom, nose, hood, cabin, deck, tail.
    let mut outline = vec![
        DVec2::new(xr + 0.1, g),
        DVec2::new(xf - 0.1, g),
        DVec2::new(xf, z_bumper),
        DVec2::new(xf - 0.06, z_nose),
        DVec2::new(k.ws_base, zb),
        DVec2::new(k.roof_front, h),
        DVec2::new(k.roof_rear, h),
        DVec2::new(k.rw_base, zb),
    ];
    if p.deck_length > 0.12 {
        outline.push(DVec2::new(xr + 0.04, zb - 0.04));
    }
    outline.push(DVec2::new(xr, z_bumper));
    // Chaikin corner cutting: two rounds, deeper for rounder cars.
    let q = 0.06 + 0.16 * p.roundness;
    for _ in 0..2 {
        outline = chaikin(&outline, q);
    }
    let n = outline.len();
    let kinds: Vec<Segment> = (0..n)
        .map(|i| {
            let (a, b) = (outline[i], outline[(i + 1) % n]);
            let (mid, d) = ((a + b) / 2.0, b - a);
            let steep = d.y.abs() > 0.35 * d.x.abs();
            let glass = a.y.min(b.y) > zb + 0.03 && a.y.max(b.y) < h - 0.02;
            if glass && steep && mid.x > k.roof_front - 0.05 {
                Segment::Windshield
            } else if glass && steep && mid.x < k.roof_rear + 0.05 {
                Segment::RearWindow
            } else if mid.x > xf - 0.12 && mid.y > z_bumper - 0.02 && mid.y < z_nose + 0.02 {
                Segment::Nose
            } else if mid.x < xr + 0.12 && mid.y > z_bumper - 0.02 && mid.y < zb {
                Segment::Tail
            } else {
                Segment::Panel
            }
        })
        .collect();
    // Inward normals of the profile at its vertices (the profile is CCW, so
    // inward is the left of the direction of travel).
    let inward: Vec<DVec2> = (0..n)
        .map(|i| {
            let prev = outline[(i + n - 1) % n];
            let next = outline[(i + 1) % n];
            let d = (next - prev).normalize_or_zero();
            DVec2::new(-d.y, d.x)
        })
        .collect();
    let half = p.width / 2.0;
    let half_width = |z: f64| {
        if z <= zb {
            half
        } else {
            half * (1.0 - p.tumblehome * ((z - zb) / (h - zb)).min(1.0))
        }
    };
    let radius = 0.04 + 0.1 * p.roundness;
    let vertex = |i: usize, eta: f64| {
        let shrink = radius * (1.0 - (1.0 - eta * eta).max(0.0).sqrt());
        let q = outline[i] + shrink * inward[i];
        DVec3::new(q.x, eta * half_width(q.y), q.y)
    };
    let mut b = MeshBuilder::default();
    // The loft: slice j, profile vertex i.
    let base = b.vertices.len() as u32;
    for &eta in &SLICES {
        for i in 0..n {
            b.vertices.push(vertex(i, eta));
        }
    }
    let id = |j: usize, i: usize| base + (j * n + i % n) as u32;
    for j in 0..SLICES.len() - 1 {
        let eta_mid = 0.5 * (SLICES[j] + SLICES[j + 1]);
        for (i, kind) in kinds.iter().enumerate() {
            let part = match kind {
                Segment::Windshield | Segment::RearWindow if eta_mid.abs() <= GLASS_ETA => {
                    Part::Window
                }
                Segment::Nose if (0.4..0.88).contains(&eta_mid.abs()) => Part::Headlight,
                Segment::Tail if (0.4..0.97).contains(&eta_mid.abs()) => Part::Taillight,
                _ => Part::Body,
            };
            // (profile step) × (slice step) points inwards for a CCW
            // profile, so the quad goes the other way round; the winding
            // is fixed by construction, not by a normal test that thin
            // quads could fool.
            b.quad_as_is([id(j, i), id(j + 1, i), id(j + 1, i + 1), id(j, i + 1)], part);
        }
    }
    // Caps: fans from the profile's centroid, which must see the whole
    // outline (the profile is star-shaped from there).
    let centre = outline.iter().copied().sum::<DVec2>() / n as f64;
    let angles: Vec<f64> = outline.iter().map(|q| (q.y - centre.y).atan2(q.x - centre.x)).collect();
    let turning: f64 = (0..n)
        .map(|i| {
            let d = angles[(i + 1) % n] - angles[i];
            (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        })
        .sum();
    let monotone = (0..n).all(|i| {
        let d = angles[(i + 1) % n] - angles[i];
        let d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        d > 0.0
    });
    if !monotone || (turning - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(Error::InvalidParameter {
            what: "car profile",
            message: "the side profile is not star-shaped from its centroid".into(),
        });
    }
    for (j, side) in [(0usize, -1.0f64), (SLICES.len() - 1, 1.0)] {
        let c = b.vertices.len() as u32;
        b.vertices.push(DVec3::new(centre.x, side * half_width(centre.y), centre.y));
        for i in 0..n {
            // (c, Pᵢ, Pᵢ₊₁) of a CCW profile faces −y.
            let t =
                if side < 0.0 { [c, id(j, i), id(j, i + 1)] } else { [c, id(j, i + 1), id(j, i)] };
            b.tri_as_is(t, Part::Body);
        }
    }
    // Side windows: two panels per side just outside the cap, inset from
    // the cabin's outline by the pillars.
    let pillar = 0.07 + radius;
    let b_pillar = 0.5 * (k.roof_front + k.roof_rear).max(k.rw_base + 0.3).min(k.ws_base - 0.3);
    let (z0, z1) = (zb + 0.05, h - pillar);
    let run = |slope: f64| (z1 - z0) / slope.tan();
    let front_lo = k.ws_base - pillar * 1.3;
    let rear_lo = k.rw_base + pillar * 1.3;
    let windows = [
        [
            DVec2::new(b_pillar + 0.04, z0),
            DVec2::new(front_lo, z0),
            DVec2::new((front_lo - run(p.windshield_slope)).max(b_pillar + 0.08), z1),
            DVec2::new(b_pillar + 0.04, z1),
        ],
        [
            DVec2::new(rear_lo, z0),
            DVec2::new(b_pillar - 0.04, z0),
            DVec2::new(b_pillar - 0.04, z1),
            DVec2::new((rear_lo + run(p.rear_slope)).min(b_pillar - 0.08), z1),
        ],
    ];
    for side in [-1.0f64, 1.0] {
        for w in &windows {
            if w[1].x - w[0].x < 0.15 {
                continue;
            }
            let ids: Vec<u32> = w
                .iter()
                .map(|q| {
                    b.vertices.push(DVec3::new(q.x, side * (half_width(q.y) + 0.008), q.y));
                    b.vertices.len() as u32 - 1
                })
                .collect();
            b.quad([ids[0], ids[1], ids[2], ids[3]], DVec3::new(0.0, side, 0.0), Part::Window);
        }
    }
    // Wheels: closed cylinders along y, the tread reaching the ground.
    let tyre = 0.2 + 0.05 * (p.wheel_radius / 0.32);
    for x in [p.axle(true), p.axle(false)] {
        for side in [-1.0f64, 1.0] {
            b.wheel(DVec2::new(x, p.wheel_radius), p.wheel_radius, side, half + 0.012, tyre);
        }
    }
    let mesh = TriMesh::new(b.vertices, b.triangles)
        .and_then(|m| {
            m.normalised(&NormaliseParams { origin: Origin::SurfaceCentroid, ..Default::default() })
        })
        .map_err(|e| Error::InvalidParameter { what: "car mesh", message: e.to_string() })?;
    let ground_z = mesh.bounding_box().0.z;
    Ok(CarModel { mesh, parts: b.parts, ground_z })
}

/// One round of Chaikin's corner cutting of a closed polygon: every edge
/// keeps its middle, corners are cut at fraction `q` from each end.
fn chaikin(poly: &[DVec2], q: f64) -> Vec<DVec2> {
    let n = poly.len();
    let mut out = Vec::with_capacity(2 * n);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        out.push(a.lerp(b, q));
        out.push(a.lerp(b, 1.0 - q));
    }
    out
}

#[derive(Default)]
struct MeshBuilder {
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    parts: Vec<Part>,
}

impl MeshBuilder {
    /// A triangle wound so that its normal points along `out`.
    fn tri(&mut self, t: [u32; 3], out: DVec3, part: Part) {
        let [a, b, c] = t.map(|i| self.vertices[i as usize]);
        let n = (b - a).cross(c - a);
        if n.length_squared() < 1e-18 {
            return;
        }
        self.triangles.push(if n.dot(out) >= 0.0 { t } else { [t[0], t[2], t[1]] });
        self.parts.push(part);
    }

    /// A triangle as given (its winding is known to be outward).
    fn tri_as_is(&mut self, t: [u32; 3], part: Part) {
        self.triangles.push(t);
        self.parts.push(part);
    }

    fn quad_as_is(&mut self, q: [u32; 4], part: Part) {
        self.tri_as_is([q[0], q[1], q[2]], part);
        self.tri_as_is([q[0], q[2], q[3]], part);
    }

    fn quad(&mut self, q: [u32; 4], out: DVec3, part: Part) {
        self.tri([q[0], q[1], q[2]], out, part);
        self.tri([q[0], q[2], q[3]], out, part);
    }

    /// A wheel centred at `(x, z) = c`, its outer face at `side·y_out`.
    fn wheel(&mut self, c: DVec2, r: f64, side: f64, y_out: f64, width: f64) {
        const SEGMENTS: usize = 18;
        let rim = 0.62 * r;
        let ring = |b: &mut MeshBuilder, radius: f64, y: f64| -> u32 {
            let first = b.vertices.len() as u32;
            for s in 0..SEGMENTS {
                let t = std::f64::consts::TAU * s as f64 / SEGMENTS as f64;
                b.vertices.push(DVec3::new(c.x + radius * t.cos(), y, c.y + radius * t.sin()));
            }
            first
        };
        let (yo, yi) = (side * y_out, side * (y_out - width));
        let outer = ring(self, r, yo);
        let inner = ring(self, r, yi);
        let rim_ring = ring(self, rim, yo + side * 0.001);
        let hub = self.vertices.len() as u32;
        self.vertices.push(DVec3::new(c.x, yo + side * 0.02, c.y));
        let back = self.vertices.len() as u32;
        self.vertices.push(DVec3::new(c.x, yi, c.y));
        let at = |first: u32, s: usize| first + (s % SEGMENTS) as u32;
        for s in 0..SEGMENTS {
            let t = std::f64::consts::TAU * (s as f64 + 0.5) / SEGMENTS as f64;
            let radial = DVec3::new(t.cos(), 0.0, t.sin());
            let axial = DVec3::new(0.0, side, 0.0);
            self.quad(
                [at(outer, s), at(outer, s + 1), at(inner, s + 1), at(inner, s)],
                radial,
                Part::Tyre,
            );
            self.quad(
                [at(outer, s), at(outer, s + 1), at(rim_ring, s + 1), at(rim_ring, s)],
                axial,
                Part::Tyre,
            );
            self.tri([hub, at(rim_ring, s), at(rim_ring, s + 1)], axial, Part::Rim);
            self.tri([back, at(inner, s), at(inner, s + 1)], -axial, Part::Tyre);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mean_body_builds_with_its_parts() {
        for body in BodyType::ALL {
            let p = CarParams::mean(body);
            let car = p.build().unwrap_or_else(|e| panic!("{body:?}: {e}"));
            assert_eq!(car.parts.len(), car.mesh.triangles().len());
            for part in
                [Part::Body, Part::Window, Part::Tyre, Part::Rim, Part::Headlight, Part::Taillight]
            {
                assert!(car.parts.contains(&part), "{body:?} has no {part:?}");
            }
            let (lo, hi) = car.mesh.bounding_box();
            let ext = hi - lo;
            // Rounding the profile's corners only ever cuts a little off.
            assert!(ext.x <= p.length && ext.x > p.length - 0.06, "{body:?} length {}", ext.x);
            // The hubs stand 32 mm out of each side.
            assert!((ext.y - p.width - 0.064).abs() < 1e-9, "{body:?} width {}", ext.y);
            assert!(ext.z <= p.height && ext.z > p.height - 0.06, "{body:?} height {}", ext.z);
            assert!((car.ground_z - lo.z).abs() < 1e-12);
        }
    }

    #[test]
    fn random_cars_are_valid_and_vary() {
        let mut r = Rng::new(11);
        let mut lengths = Vec::new();
        for _ in 0..200 {
            let p = CarParams::random_any(&mut r);
            p.validate().unwrap();
            p.build().unwrap();
            lengths.push(p.length);
        }
        let (lo, hi) = lengths.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(hi - lo > 0.8, "{lo}..{hi}");
    }

    #[test]
    fn inconsistent_blueprints_are_rejected() {
        let mut p = CarParams::mean_sedan();
        p.hood_length = 2.0;
        p.deck_length = 1.8;
        assert!(matches!(p.build(), Err(Error::InvalidParameter { .. })));
        let mut p = CarParams::mean_sedan();
        p.width = f64::NAN;
        assert!(p.validate().is_err());
        let mut p = CarParams::mean_sedan();
        p.wheelbase = 4.4;
        assert!(p.validate().is_err());
    }

    /// The loft and caps close up: every edge of the body part is shared by
    /// exactly two body triangles, in opposite directions (consistent
    /// outward winding).
    #[test]
    fn the_body_is_closed_and_consistently_wound() {
        let car = CarParams::mean_sedan().build().unwrap();
        let mut edges = std::collections::HashMap::new();
        let tris = car.mesh.triangles();
        for (t, part) in tris.iter().zip(&car.parts) {
            if matches!(part, Part::Body | Part::Window | Part::Headlight | Part::Taillight)
                && !is_panel(&car, t)
            {
                for k in 0..3 {
                    *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
                }
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1, "edge {a}-{b} used {c} times in one direction");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
        }
        // Outward: the signed volume is positive.
        let vol: f64 = tris
            .iter()
            .zip(&car.parts)
            .filter(|(t, p)| {
                matches!(p, Part::Body | Part::Window | Part::Headlight | Part::Taillight)
                    && !is_panel(&car, t)
            })
            .map(|(t, _)| {
                let [a, b, c] = t.map(|i| car.mesh.vertices()[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        assert!(vol > 3.0 && vol < 15.0, "volume {vol}");
    }

    /// Side-window panels are separate quads: their four vertices belong
    /// to at most two triangles each, unlike every loft or cap vertex.
    fn is_panel(car: &CarModel, t: &[u32; 3]) -> bool {
        let tris = car.mesh.triangles();
        t.iter().all(|&i| tris.iter().filter(|u| u.contains(&i)).count() <= 2)
    }
}
