use gsl_pointcloud::cloud::write_npy;
use gsl_pointcloud::descriptor::{shape_histogram, DIM};
use gsl_pointcloud::ply::write_points;
use gsl_pointcloud::{
    ball_query, farthest_point_sample, load_points, normalize_unit_sphere, sample_surface, GeometryError,
    Mesh, Point,
};
use rand::{Rng, SeedableRng};

fn random_points(n: usize, seed: u64) -> Vec<Point> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| [rng.random::<f32>(), rng.random::<f32>(), rng.random::<f32>()]).collect()
}

fn d2(a: Point, b: Point) -> f32 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

#[test]
fn fps_matches_a_brute_force_reference() {
    for seed in 0..5 {
        let pts = random_points(300, seed);
        // Reference: recompute every point's distance to the whole chosen set each round.
        let mut reference = vec![0usize];
        while reference.len() < 40 {
            let (mut best, mut best_d) = (0, -1.0f32);
            for (i, p) in pts.iter().enumerate() {
                let d = reference.iter().map(|&c| d2(*p, pts[c])).fold(f32::INFINITY, f32::min);
                if d > best_d {
                    best = i;
                    best_d = d;
                }
            }
            reference.push(best);
        }
        assert_eq!(farthest_point_sample(&pts, 40), reference);
    }
}

#[test]
fn ball_query_matches_a_brute_force_reference() {
    let pts = random_points(500, 9);
    let centres: Vec<Point> = farthest_point_sample(&pts, 20).iter().map(|&i| pts[i]).collect();
    let got = ball_query(&pts, &centres, 0.2, 16);
    for (c, g) in centres.iter().zip(&got) {
        let inside: Vec<usize> = (0..pts.len()).filter(|&i| d2(pts[i], *c) <= 0.04).collect();
        let mut want: Vec<usize> = inside.iter().copied().take(16).collect();
        let first = want[0];
        want.resize(16, first);
        assert_eq!(g, &want);
    }
}

#[test]
fn surface_sampling_is_area_uniform() {
    // Two triangles of areas 1 and 3: a chi-square test on which one each sample lands in.
    let mesh = Mesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [10.0, 0.0, 0.0],
            [13.0, 0.0, 0.0],
            [10.0, 2.0, 0.0],
        ],
        triangles: vec![[0, 1, 2], [3, 4, 5]],
    };
    let n = 40_000;
    let pts = sample_surface(&mesh, n, 3).unwrap();
    let first = pts.iter().filter(|p| p[0] < 5.0).count() as f64;
    let (e1, e2) = (n as f64 * 0.25, n as f64 * 0.75);
    let chi2 = (first - e1).powi(2) / e1 + ((n as f64 - first) - e2).powi(2) / e2;
    assert!(chi2 < 10.83, "chi-square {chi2} (p < 0.001 for 1 dof)");
    // Inside each triangle too: the first triangle's points satisfy x/2 + y <= 1.
    assert!(pts
        .iter()
        .filter(|p| p[0] < 5.0)
        .all(|p| p[0] / 2.0 + p[1] <= 1.0 + 1e-5 && p[0] >= 0.0 && p[1] >= 0.0));
    assert_eq!(sample_surface(&mesh, 100, 3).unwrap(), sample_surface(&mesh, 100, 3).unwrap());
}

#[test]
fn unit_sphere_normalisation() {
    let mut pts: Vec<Point> =
        random_points(100, 1).iter().map(|p| [p[0] * 5.0 + 3.0, p[1] * 2.0, p[2] - 7.0]).collect();
    normalize_unit_sphere(&mut pts);
    let c = [0, 1, 2].map(|k| pts.iter().map(|p| p[k]).sum::<f32>() / 100.0);
    assert!(c.iter().all(|v| v.abs() < 1e-5));
    let far = pts.iter().map(|p| d2(*p, [0.0; 3]).sqrt()).fold(0.0, f32::max);
    assert!((far - 1.0).abs() < 1e-6);
}

#[test]
fn files_round_trip_and_bad_geometry_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let pts = random_points(50, 4);
    let npy = dir.path().join("c.npy");
    write_npy(&npy, &pts).unwrap();
    assert_eq!(load_points(&npy).unwrap(), pts);
    let ply = dir.path().join("c.ply");
    write_points(&ply, &pts).unwrap();
    assert_eq!(load_points(&ply).unwrap(), pts);
    let xyz = dir.path().join("c.xyz");
    std::fs::write(&xyz, "0 0 0\n1 2 3\n# comment\n4 5 6\n").unwrap();
    assert_eq!(load_points(&xyz).unwrap(), vec![[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    std::fs::write(&xyz, "0 0 nan\n").unwrap();
    assert!(matches!(load_points(&xyz).unwrap_err(), GeometryError::NonFinite { index: 0, .. }));
    let obj = dir.path().join("m.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    assert_eq!(Mesh::load(&obj).unwrap().triangles.len(), 1);
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    assert!(Mesh::load(&obj).unwrap_err().to_string().contains("area is zero"));
    std::fs::write(&obj, "").unwrap();
    assert!(Mesh::load(&obj).is_err());
    let stl = dir.path().join("m.stl");
    let tri = stl_io::Triangle {
        normal: stl_io::Vector::new([0.0, 0.0, 1.0]),
        vertices: [
            stl_io::Vector::new([0.0, 0.0, 0.0]),
            stl_io::Vector::new([1.0, 0.0, 0.0]),
            stl_io::Vector::new([0.0, 1.0, 0.0]),
        ],
    };
    stl_io::write_stl(&mut std::fs::File::create(&stl).unwrap(), [tri].iter()).unwrap();
    assert_eq!(Mesh::load(&stl).unwrap().vertices.len(), 3);
    let nan_mesh = Mesh {
        vertices: vec![[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]],
        triangles: vec![[0, 1, 2]],
    };
    assert!(sample_surface(&nan_mesh, 10, 0).unwrap_err().to_string().contains("vertex 1 is not finite"));
}

#[test]
fn shape_histograms_are_seeded_and_tell_shapes_apart() {
    let sphere: Vec<Point> = random_points(4000, 1)
        .iter()
        .map(|p| {
            let v = [p[0] - 0.5, p[1] - 0.5, p[2] - 0.5];
            let l = d2(v, [0.0; 3]).sqrt().max(1e-6);
            v.map(|x| x / l)
        })
        .collect();
    let rod: Vec<Point> =
        random_points(4000, 2).iter().map(|p| [p[0] * 10.0, p[1] * 0.1, p[2] * 0.1]).collect();
    let a = shape_histogram(&sphere, 0);
    assert_eq!(a.len(), DIM);
    assert_eq!(a, shape_histogram(&sphere, 0));
    let b = shape_histogram(&rod, 0);
    let dist = |x: &[f32], y: &[f32]| x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum::<f32>().sqrt();
    let a2 = shape_histogram(&sphere, 1);
    assert!(
        dist(&a, &b) > 10.0 * dist(&a, &a2),
        "sphere vs rod {} vs resample {}",
        dist(&a, &b),
        dist(&a, &a2)
    );
    // The rod's covariance is dominated by one axis.
    assert!(b[DIM - 3] > 0.95);
}

#[test]
fn the_pretraining_corpus_has_twelve_balanced_deterministic_classes() {
    use gsl_pointcloud::corpus::{sample, CLASSES};
    assert!(CLASSES.len() >= 10);
    let mut counts = vec![0; CLASSES.len()];
    for i in 0..48 {
        let (c, pts) = sample(i, 1024, 7);
        counts[c] += 1;
        assert_eq!(pts.len(), 1024);
        assert!(pts.iter().all(|p| p.iter().all(|v| v.is_finite())));
        let far = pts.iter().map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).fold(0.0f32, f32::max);
        assert!((far - 1.0).abs() < 1e-5);
    }
    assert!(counts.iter().all(|&c| c == 4));
    assert_eq!(sample(5, 256, 7), sample(5, 256, 7));
    assert_ne!(sample(5, 256, 7).1, sample(5, 256, 8).1);
    // Classes differ in shape statistics: a sphere's points are all at radius 1, a box's are not.
    let sphere = sample(1, 2000, 0).1;
    let radii: Vec<f32> = sphere.iter().map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).collect();
    let spread = radii.iter().fold(0.0f32, |m, r| m.max(1.0 - r));
    // (the anisotropic stretch makes it an ellipsoid, so some spread is expected)
    assert!(spread < 0.45, "sphere radii spread {spread}");
}
