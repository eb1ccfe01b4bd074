//! Integration tests of synth: exact masks, poses, determinism, flags,
//! loaders and errors.
#![allow(clippy::unwrap_used)]

use geometry::{Camera, NormaliseParams, Pose, SignedAxis};
use glam::{DVec2, DVec3};
use synth::raster::{Tri, NO_OWNER};
use synth::{
    render_scene, render_scene_with, render_scenes, scene_geometry, CarModel, CarParams, Error,
    SceneOverrides, SceneParams, TurntableParams, ViewpointTable, CAR_OBJECT,
};

fn small() -> SceneParams {
    SceneParams { width: 80, height: 60, min_car_pixels: 150, ..SceneParams::default() }
}

/// Möller–Trumbore: the distance along the ray to the triangle, if hit.
fn hit(o: DVec3, d: DVec3, t: &Tri) -> Option<f64> {
    let (e1, e2) = (t.v[1] - t.v[0], t.v[2] - t.v[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = o - t.v[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let dist = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && dist > 0.0).then_some(dist)
}

/// The visible mask equals the pixels whose nearest surface along the
/// pixel centre's ray is a car triangle, by brute-force ray casting over
/// every triangle (independent of the rasteriser); pixels where two
/// surfaces are within 1 mm, or the ray grazes an edge, are left out.
#[test]
fn the_mask_is_the_set_of_pixels_owned_by_the_car() {
    let params = SceneParams { occluder_probability: 1.0, ..small() };
    for seed in [1u64, 2, 5] {
        let geo = scene_geometry(&params, seed, &SceneOverrides::default()).unwrap();
        let frame =
            synth::raster::render(&geo.camera, &geo.pose, &geo.tris, &geo.materials, &geo.light, 1)
                .unwrap();
        let mask: Vec<bool> = frame.owner.iter().map(|&o| o == CAR_OBJECT).collect();
        let (w, h) = (params.width as usize, params.height as usize);
        let centre = Camera::centre(&geo.pose);
        let r = Camera::rotation(&geo.pose).transpose();
        let f = geo.camera.focal();
        let pp = geo.camera.principal_point() + DVec2::new(geo.pose.u.tan(), geo.pose.v.tan()) * f;
        let (mut checked, mut skipped) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                let q = (DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - pp) / f;
                let d = r * DVec3::new(q.x, q.y, 1.0);
                let mut hits: Vec<(f64, u32)> = geo
                    .tris
                    .iter()
                    .filter_map(|t| hit(centre, d, t).map(|s| (s, t.object)))
                    .collect();
                hits.sort_by(|a, b| a.0.total_cmp(&b.0));
                let ambiguous =
                    hits.len() > 1 && hits[1].0 - hits[0].0 < 1e-3 && hits[0].1 != hits[1].1;
                if ambiguous {
                    skipped += 1;
                    continue;
                }
                let owner = hits.first().map_or(NO_OWNER, |h| h.1);
                let want = owner == CAR_OBJECT;
                if mask[y * w + x] != want {
                    // Allow a ray exactly on a triangle edge.
                    let near_edge = geo.tris.iter().filter(|t| t.object == CAR_OBJECT).any(|t| {
                        let eps = 1e-6;
                        [d * (1.0 + eps), d * (1.0 - eps)]
                            .iter()
                            .any(|dd| hit(centre, *dd, t).is_some())
                            != hit(centre, d, t).is_some()
                    });
                    assert!(near_edge, "seed {seed} pixel ({x},{y}): mask {} owner {owner}", !want);
                    skipped += 1;
                    continue;
                }
                checked += 1;
            }
        }
        assert!(skipped * 100 < checked, "seed {seed}: {skipped} skipped of {checked}");
        assert!(mask.iter().any(|&m| m));
    }
    // And a scene's mask is that of its rendered geometry.
    let params = SceneParams { occluder_probability: 0.0, ..small() };
    for seed in [3u64, 4] {
        let geo = scene_geometry(&params, seed, &SceneOverrides::default()).unwrap();
        let frame =
            synth::raster::render(&geo.camera, &geo.pose, &geo.tris, &geo.materials, &geo.light, 1)
                .unwrap();
        let scene = render_scene(&params, seed).unwrap();
        let mask: Vec<bool> = frame.owner.iter().map(|&o| o == CAR_OBJECT).collect();
        assert_eq!(scene.mask, mask);
    }
}

#[test]
fn projected_mesh_vertices_land_in_the_amodal_mask() {
    let params = small();
    for seed in 0..6u64 {
        let geo = scene_geometry(&params, seed, &SceneOverrides::default()).unwrap();
        let scene = render_scene(&params, seed).unwrap();
        let (w, h) = (params.width as i64, params.height as i64);
        let mut inside = 0;
        for &v in geo.model.mesh.vertices() {
            let q = geo.camera.project(v, &geo.pose).unwrap();
            let (px, py) = (q.x.floor() as i64, q.y.floor() as i64);
            if px < 0 || py < 0 || px >= w || py >= h {
                continue;
            }
            // Rasterised at pixel centres: a vertex at the silhouette's
            // corner may sit in a pixel whose centre is outside; one of the
            // 3×3 neighbours then is inside.
            let near = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (x, y) = (px + dx, py + dy);
                    x >= 0 && y >= 0 && x < w && y < h && scene.amodal[(y * w + x) as usize]
                })
            });
            assert!(near, "seed {seed}: vertex {v} at {q} outside the amodal mask");
            inside += 1;
        }
        assert!(inside > 100, "seed {seed}: {inside} vertices in view");
        assert!(scene.mask.iter().zip(&scene.amodal).all(|(&m, &a)| !m || a));
    }
}

#[test]
fn same_seed_same_bytes_in_parallel_or_not() {
    let params = small();
    let seeds: Vec<u64> = (10..18).collect();
    let batch = render_scenes(&params, &seeds).unwrap();
    for (s, scene) in seeds.iter().zip(&batch) {
        let one = render_scene(&params, *s).unwrap();
        assert_eq!(one.image, scene.image, "seed {s}");
        assert_eq!(one.mask, scene.mask);
        assert_eq!(one.pose, scene.pose);
    }
    assert_ne!(batch[0].image, batch[1].image);
    // A one-thread pool gives the same bytes too.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let single = pool.install(|| render_scenes(&params, &seeds)).unwrap();
    assert!(single.iter().zip(&batch).all(|(a, b)| a.image == b.image));
}

#[test]
fn a_car_at_the_border_is_truncated_with_a_clipped_box() {
    let params = small();
    let pose =
        Pose { azimuth: 0.2, elevation: 1.0, tilt: 0.0, depth: 7.0, u: 20f64.to_radians(), v: 0.0 };
    let fixed = SceneOverrides { pose: Some(pose), ..SceneOverrides::default() };
    let s = render_scene_with(&params, 4, &fixed).unwrap();
    assert!(s.truncated);
    let [x0, _, x1, _] = s.bbox.unwrap();
    assert_eq!(x1, params.width - 1, "the box is clipped at the right border");
    assert!(x0 > 0);
    let centred = SceneOverrides {
        pose: Some(Pose { u: 0.0, depth: 12.0, ..pose }),
        ..SceneOverrides::default()
    };
    let s = render_scene_with(&SceneParams { occluder_probability: 0.0, ..params }, 4, &centred)
        .unwrap();
    assert!(!s.truncated);
    assert!(!s.occluded, "visible fraction {}", s.visible_fraction);
}

#[test]
fn flags_and_boxes_over_many_scenes() {
    let params = SceneParams { truncation_probability: 0.5, occluder_probability: 0.5, ..small() };
    let scenes = render_scenes(&params, &(0..40).collect::<Vec<_>>()).unwrap();
    let truncated = scenes.iter().filter(|s| s.truncated).count();
    let occluded = scenes.iter().filter(|s| s.occluded).count();
    assert!((5..35).contains(&truncated), "{truncated} truncated");
    assert!((3..35).contains(&occluded), "{occluded} occluded");
    for s in &scenes {
        let [x0, y0, x1, y1] = s.bbox.unwrap();
        let w = params.width as usize;
        // The box is tight: every side touches the mask.
        let col = |x: u32| (y0..=y1).any(|y| s.mask[y as usize * w + x as usize]);
        let row = |y: u32| (x0..=x1).any(|x| s.mask[y as usize * w + x as usize]);
        assert!(col(x0) && col(x1) && row(y0) && row(y1));
        assert!(s.car_pixels() >= params.min_car_pixels || s.occluded);
        let pose_ok = geometry::PoseSpace::default().root().contains(&s.pose);
        assert!(pose_ok, "{:?}", s.pose);
    }
}

#[test]
fn a_turntable_of_given_models_renders_instance_k_as_model_k_mod_n() {
    let long = synth::CarParams { length: 5.0, ..synth::CarParams::mean_sedan() };
    let models = vec![
        synth::CarModel::from_mesh(synth::CarParams::mean_sedan().build().unwrap().mesh).unwrap(),
        synth::CarModel::from_mesh(long.build().unwrap().mesh).unwrap(),
    ];
    let base = TurntableParams::default();
    let scene = SceneParams {
        width: 64,
        height: 48,
        cars: synth::CarSource::Models(std::sync::Arc::new(models)),
        ..base.scene.clone()
    };
    let t = TurntableParams { scene, ..base };
    let views = t.views();
    let at = |i: usize| views.iter().copied().find(|v| v.instance == i && v.azimuth == 0).unwrap();
    let (a, b, c) = (t.render(at(0)).unwrap(), t.render(at(1)).unwrap(), t.render(at(2)).unwrap());
    assert!(a.car.is_none() && a.car_pixels() > 50, "a given model, not a blueprint");
    // Instances 0 and 2 are model 0 (against other surroundings), 1 the
    // longer car: seen from the side it covers more pixels.
    assert!(b.car_pixels() > a.car_pixels() && b.car_pixels() > c.car_pixels());
}

#[test]
fn the_turntable_has_the_3dobject_shape() {
    let t = TurntableParams {
        scene: SceneParams { width: 64, height: 48, ..TurntableParams::default().scene },
        ..TurntableParams::default()
    };
    assert_eq!(t.len(), 480);
    let views = t.views();
    assert_eq!(views.len(), 480);
    let v = views[8 * 2 * 3 + 2 * 3 + 3 + 1]; // instance 1, azimuth 1, elevation 1, distance 1
    assert_eq!((v.instance, v.azimuth, v.elevation, v.distance), (1, 1, 1, 1));
    assert!((t.pose(v).azimuth.to_degrees() - 45.0).abs() < 1e-9);
    let a = t.render(v).unwrap();
    let b = t.render(views[8 * 2 * 3 + 3]).unwrap(); // same car, another azimuth
    assert_eq!(a.car, b.car, "one car per instance");
    assert_ne!(a.image, b.image);
    assert!(a.car_pixels() > 50);
    let mut bad = v;
    bad.azimuth = 8;
    assert!(t.render(bad).is_err());
}

#[test]
fn viewpoint_tables_parse_and_bad_ones_are_typed_errors() {
    let dir = std::env::temp_dir().join(format!("synth-vp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("vp.csv");
    std::fs::write(
        &good,
        "split,imgPath,azimuth_deg,elevation_deg,theta_deg\na,x,30,10,0\nb,y,0,0,0\nc,z,200,5,1\n",
    )
    .unwrap();
    let t = ViewpointTable::from_csv(&good).unwrap();
    assert_eq!(t.rows, vec![(30.0, 10.0), (200.0, 5.0)]);
    let params = SceneParams { viewpoints: Some(std::sync::Arc::new(t)), ..small() };
    let s = render_scene(&params, 3).unwrap();
    let a = s.pose.azimuth.to_degrees();
    assert!((a - 120.0).abs() < 1e-6 || (a + 70.0).abs() < 1e-6, "azimuth {a}");
    for (text, what) in [
        ("a,b\n1,2\n", "no column"),
        ("azimuth_deg,elevation_deg\n1,x\n", "not a number"),
        ("azimuth_deg,elevation_deg\n1\n", "missing"),
        ("azimuth_deg,elevation_deg\n", "no viewpoint"),
    ] {
        let p = dir.join("bad.csv");
        std::fs::write(&p, text).unwrap();
        let e = ViewpointTable::from_csv(&p).unwrap_err();
        assert!(matches!(e, Error::Table { .. }) && e.to_string().contains(what), "{e}");
    }
    assert!(matches!(ViewpointTable::from_csv(&dir.join("none.csv")), Err(Error::Io { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn meshes_load_normalised_and_render() {
    let dir = std::env::temp_dir().join(format!("synth-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A car in ApolloCar3D's axes (x = width, y down, z = length), unit size.
    let car = CarParams::mean_sedan().build().unwrap();
    let to_apollo = |v: DVec3| DVec3::new(-v.y, -v.z, v.x) / 4.6;
    let verts: Vec<DVec3> = car.mesh.vertices().iter().map(|&v| to_apollo(v)).collect();
    let m = geometry::TriMesh::new(verts, car.mesh.triangles().to_vec()).unwrap();
    let path = dir.join("car.obj");
    std::fs::write(&path, m.to_obj_string()).unwrap();
    let norm = NormaliseParams {
        front: SignedAxis::PosZ,
        up: SignedAxis::NegY,
        target_length: Some(4.6),
        ..NormaliseParams::default()
    };
    let loaded = CarModel::load(&path, &norm).unwrap();
    let (lo, hi) = loaded.mesh.bounding_box();
    assert!((hi.x - lo.x - 4.6).abs() < 1e-9);
    assert!((hi.z - lo.z - 1.45).abs() < 0.02, "up is up");
    // Vertex by vertex the loaded mesh is the original, moved and scaled
    // (so the axes, including left and right, came back).
    let (blo, bhi) = car.mesh.bounding_box();
    let s = (hi.x - lo.x) / (bhi.x - blo.x);
    let shift = loaded.mesh.vertices()[0] - s * car.mesh.vertices()[0];
    for (a, b) in loaded.mesh.vertices().iter().zip(car.mesh.vertices()) {
        assert!((*a - (s * *b + shift)).length() < 1e-9, "{a} vs {b}");
    }
    let params = SceneParams {
        cars: synth::CarSource::Models(std::sync::Arc::new(vec![loaded])),
        ..small()
    };
    let s = render_scene(&params, 1).unwrap();
    assert_eq!(s.model_index, Some(0));
    assert!(s.car_pixels() > 0);
    // Errors name the file.
    let e = CarModel::load(&dir.join("car.stl"), &norm).unwrap_err();
    assert!(e.to_string().contains("car.stl"), "{e}");
    let e = CarModel::load(&dir.join("missing.obj"), &norm).unwrap_err();
    assert!(matches!(e, Error::Io { .. }) && e.to_string().contains("missing.obj"));
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    let e = CarModel::load(&dir.join("bad.obj"), &norm).unwrap_err();
    assert!(matches!(e, Error::Mesh { .. }) && e.to_string().contains("bad.obj"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_parameters_are_typed_errors() {
    let bad = [
        SceneParams { width: 4, ..small() },
        SceneParams { depth: (10.0, 5.0), ..small() },
        SceneParams { noise: (f64::NAN, 1.0), ..small() },
        SceneParams { supersample: 2, ..small() },
        SceneParams { clutter: (5, 2), ..small() },
        SceneParams { cars: synth::CarSource::Models(std::sync::Arc::new(vec![])), ..small() },
        SceneParams { min_car_pixels: 1_000_000, ..small() },
    ];
    for p in &bad {
        assert!(matches!(render_scene(p, 1), Err(Error::InvalidParameter { .. })), "{p:?}");
    }
}

#[test]
fn supersampled_scenes_keep_their_masks() {
    let a = render_scene(&small(), 9).unwrap();
    let b = render_scene(&SceneParams { supersample: 3, ..small() }, 9).unwrap();
    let differ = a.mask.iter().zip(&b.mask).filter(|(x, y)| x != y).count();
    assert!(differ <= 3, "{differ} pixels differ");
    assert_ne!(a.image, b.image);
}

/// The committed `fixtures/synth/` files are what `synth::fixtures` makes
/// today (regenerate with `cargo run --release -p synth --example fixtures
/// -- fixtures/synth`).
#[test]
fn fixtures_are_current() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/synth");
    for (name, bytes) in synth::fixtures::all().unwrap() {
        let path = dir.join(name);
        let committed = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            committed == bytes,
            "{} is stale: regenerate it (see fixtures/README.md)",
            path.display()
        );
    }
}
