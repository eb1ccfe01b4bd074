//! Mesh parsers: valid documents, round trips, typed errors, and no panic on
//! mangled input.

use geometry::{Error, MeshFormat, NormaliseParams, Origin, SignedAxis, TriMesh};
use glam::DVec3;

const CUBE_OBJ: &str = "\
# a unit cube, quads, with normals and texture indices
mtllib cube.mtl
o cube
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vn 0 0 1
vt 0 0
usemtl paint
f 1/1/1 4/1/1 3/1/1 2/1/1
f 5//1 6//1 7//1 8//1
f 1 2 6 5
f 2 3 7 6
f -5 -1 -2 -6
f 4 1 5 8
";

#[test]
fn obj_cube_parses_with_quads_and_negative_indices() {
    let m = TriMesh::from_obj_str(CUBE_OBJ).unwrap();
    assert_eq!(m.vertices().len(), 8);
    assert_eq!(m.triangles().len(), 12);
    assert!((m.surface_area() - 6.0).abs() < 1e-12);
    // `f -5 -1 -2 -6` is the face 4 8 7 3.
    assert_eq!(m.triangles()[8], [3, 7, 6]);
    assert!((m.surface_centroid() - DVec3::splat(0.5)).length() < 1e-12);
}

#[test]
fn off_with_colours_comments_and_glued_header() {
    let s = "OFF # comment\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2 255 0 0\n3 0 2 3\n";
    let m = TriMesh::from_off_str(s).unwrap();
    assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3]]);
    let glued = "OFF4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
    let m = TriMesh::from_off_str(glued).unwrap();
    assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3]]);
}

#[test]
fn threejs_face_bitmasks() {
    // Face 0: triangle (type 0). Face 1: quad + material (type 3: 4 indices
    // then 1 material). Face 2: triangle + face normal + vertex colours
    // (16 + 128: 1 + 3 extra entries). Face 3: triangle with vertex UVs in
    // two layers (8: 2 × 3 extra).
    let s = r#"{
        "metadata": {"formatVersion": 3},
        "scale": 2.0,
        "vertices": [0,0,0, 2,0,0, 2,2,0, 0,2,0],
        "uvs": [[0,0, 1,1], [0,0], []],
        "faces": [0, 0,1,2,
                  3, 0,1,2,3, 7,
                  144, 0,2,3, 0, 1,1,1,
                  8, 1,2,3, 0,0,0, 1,1,1]
    }"#;
    let m = TriMesh::from_threejs_str(s).unwrap();
    assert_eq!(m.triangles(), &[[0, 1, 2], [0, 1, 2], [0, 2, 3], [0, 2, 3], [1, 2, 3]]);
    assert_eq!(m.vertices()[2], DVec3::new(1.0, 1.0, 0.0));
}

fn sample_mesh() -> TriMesh {
    let v = vec![
        DVec3::new(0.1, -2.0, 3.25),
        DVec3::new(1.0 / 3.0, 4.0, -0.5),
        DVec3::new(-7.0, 1e-7, 2.0),
        DVec3::new(0.0, 0.5, 1e10),
    ];
    TriMesh::new(v, vec![[0, 1, 2], [0, 2, 3], [3, 2, 1]]).unwrap()
}

#[test]
fn obj_and_off_round_trip_exactly() {
    let m = sample_mesh();
    assert_eq!(TriMesh::from_obj_str(&m.to_obj_string()).unwrap(), m);
    assert_eq!(TriMesh::from_off_str(&m.to_off_string()).unwrap(), m);
    let r = TriMesh::read(MeshFormat::Obj, m.to_obj_string().as_bytes()).unwrap();
    assert_eq!(r, m);
}

fn parse_err(format: MeshFormat, s: &str) -> Error {
    TriMesh::parse(format, s).expect_err(s)
}

fn line_of(e: &Error) -> usize {
    match e {
        Error::Parse { line, .. } => *line,
        other => panic!("not a parse error: {other}"),
    }
}

#[test]
fn errors_name_the_line() {
    let e = parse_err(MeshFormat::Obj, "v 0 0 0\nv 1 0 x\nf 1 2 3\n");
    assert_eq!(line_of(&e), 2);
    assert!(e.to_string().contains("`x`"), "{e}");
    let e = parse_err(MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    assert_eq!(line_of(&e), 4);
    let e = parse_err(MeshFormat::Obj, "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_eq!(line_of(&e), 2);
    let e = parse_err(MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nf 1 2\n");
    assert_eq!(line_of(&e), 3);
    let e = parse_err(MeshFormat::Off, "OFF\n3 1 0\n0 0 0\n1 0 0\n");
    assert!(e.to_string().contains("ends early"), "{e}");
    let e = parse_err(MeshFormat::Off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
    assert_eq!(line_of(&e), 6);
    let e = parse_err(MeshFormat::Off, "PLY\n");
    assert_eq!(line_of(&e), 1);
    let e = parse_err(MeshFormat::ThreeJs, "{\"vertices\": [0,0,0,\n 1,0]\n");
    assert_eq!(line_of(&e), 3);
    let e = parse_err(MeshFormat::ThreeJs, r#"{"vertices":[0,0,0,1,0,0,0,1,0],"faces":[0,0,1,9]}"#);
    assert!(matches!(&e, Error::JsonField { field, .. } if field == "faces[3]"), "{e}");
    let e = parse_err(MeshFormat::ThreeJs, r#"{"vertices":[0,0,0,1,0,0,0,1,0],"faces":[2,0,1,2]}"#);
    assert!(e.to_string().contains("ends early"), "{e}");
}

#[test]
fn empty_meshes_are_errors() {
    assert!(matches!(parse_err(MeshFormat::Obj, "# nothing\n"), Error::EmptyMesh { .. }));
    assert!(matches!(parse_err(MeshFormat::Off, "OFF\n0 0 0\n"), Error::EmptyMesh { .. }));
    let e = parse_err(MeshFormat::ThreeJs, r#"{"vertices":[],"faces":[]}"#);
    assert!(matches!(e, Error::EmptyMesh { .. }));
    let e = TriMesh::new(vec![DVec3::ZERO; 3], vec![[0, 1, 3]]).unwrap_err();
    assert!(matches!(e, Error::IndexOutOfRange { index: 3, .. }));
    let e =
        TriMesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::new(f64::NAN, 0.0, 0.0)], vec![[0, 1, 2]]);
    assert!(matches!(e, Err(Error::NotFinite { .. })));
}

#[test]
fn normalisation_of_a_y_down_z_length_mesh() {
    // A box 4 long along −z (front), 2 wide along x, 1 high with y down,
    // like the ApolloCar3D meshes (x width, y down, z length).
    let mut v = Vec::new();
    for &x in &[-1.0, 1.0] {
        for &y in &[0.0, -1.0] {
            for &z in &[-2.0, 2.0] {
                v.push(DVec3::new(x, y + 5.0, z));
            }
        }
    }
    let faces = [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];
    let m = TriMesh::new(v, faces.to_vec()).unwrap();
    let p = NormaliseParams {
        front: SignedAxis::NegZ,
        up: SignedAxis::NegY,
        target_length: Some(4.6),
        origin: Origin::BoxCentre,
    };
    let n = m.normalised(&p).unwrap();
    let (lo, hi) = n.bounding_box();
    let ext = hi - lo;
    assert!((ext.x - 4.6).abs() < 1e-12 && (ext.y - 2.3).abs() < 1e-12);
    assert!((ext.z - 1.15).abs() < 1e-12);
    assert!((lo + hi).length() < 1e-12, "centred");
    // The input's front (z = −2) is now at +x; the input's top (y = 4) at +z.
    let front = n.vertices()[0];
    assert!(front.x > 0.0 && front.z < 0.0, "vertex 0 is at the front bottom: {front}");
    let bad = NormaliseParams { front: SignedAxis::PosX, up: SignedAxis::NegX, ..p };
    assert!(m.normalised(&bad).is_err());
    let bad = NormaliseParams { target_length: Some(f64::NAN), ..p };
    assert!(m.normalised(&bad).is_err());
}

/// A tiny deterministic generator for the mutation test.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        self.0 >> 33
    }
}

#[test]
fn mangled_input_never_panics() {
    let seeds = [
        (MeshFormat::Obj, CUBE_OBJ.to_owned()),
        (MeshFormat::Off, sample_mesh().to_off_string()),
        (
            MeshFormat::ThreeJs,
            r#"{"scale":1,"vertices":[0,0,0,1,0,0,1,1,0,0,1,0],"uvs":[[0,0]],"faces":[1,0,1,2,3,8,0,1,2,0,1,2,3,0,1,2,3,5]}"#
                .to_owned(),
        ),
    ];
    let alphabet = b"0123456789 -+.eE/#\n\tvfOFnai,[]{}\":x";
    let mut rng = Lcg(7);
    for (format, text) in &seeds {
        assert!(TriMesh::parse(*format, text).is_ok(), "{format} seed must parse");
        for _ in 0..3000 {
            let mut b = text.as_bytes().to_vec();
            for _ in 0..1 + rng.next() % 4 {
                let pos = (rng.next() as usize) % (b.len() + 1);
                match rng.next() % 3 {
                    0 if pos < b.len() => {
                        b.remove(pos);
                    }
                    1 => b.insert(pos, alphabet[rng.next() as usize % alphabet.len()]),
                    _ => b.truncate(pos),
                }
            }
            let s = String::from_utf8_lossy(&b);
            // Ok or a typed error; a panic fails the test.
            let _ = TriMesh::parse(*format, &s);
        }
    }
}
