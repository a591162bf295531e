//! Point clouds: area-weighted surface sampling, unit-sphere normalisation, farthest-point
//! sampling and ball query (as the PointNet++ reference code), and loading points from PLY, NPY
//! or XYZ files.

use crate::error::GeometryError;
use crate::mesh::{norm, Mesh};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

pub type Point = [f32; 3];

/// `n` points uniform over the surface: a triangle is drawn with probability proportional to its
/// area, then a point uniform inside it (square-root barycentric sampling). Seeded.
pub fn sample_surface(mesh: &Mesh, n: usize, seed: u64) -> Result<Vec<Point>, GeometryError> {
    mesh.validate("mesh")?;
    let areas = mesh.triangle_areas();
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut total = 0.0f64;
    for a in &areas {
        total += f64::from(*a);
        cumulative.push(total);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Ok((0..n)
        .map(|_| {
            let r = rng.random::<f64>() * total;
            let t = cumulative.partition_point(|&c| c <= r).min(areas.len() - 1);
            let [a, b, c] = mesh.triangles[t].map(|i| mesh.vertices[i as usize]);
            let (u, v): (f32, f32) = (rng.random(), rng.random());
            let su = u.sqrt();
            let (wa, wb, wc) = (1.0 - su, su * (1.0 - v), su * v);
            [0, 1, 2].map(|k| wa * a[k] + wb * b[k] + wc * c[k])
        })
        .collect())
}

/// Centres on the centroid and scales so the farthest point is at distance 1 (the
/// normalisation PointNet++ was trained with).
pub fn normalize_unit_sphere(points: &mut [Point]) {
    if points.is_empty() {
        return;
    }
    let n = points.len() as f32;
    let c = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).sum::<f32>() / n);
    let mut far = 0.0f32;
    for p in points.iter_mut() {
        *p = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        far = far.max(norm(*p));
    }
    if far > 0.0 {
        points.iter_mut().for_each(|p| *p = p.map(|v| v / far));
    }
}

fn dist2(a: Point, b: Point) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Farthest-point sampling: starts at index 0, then repeatedly the point farthest from those
/// chosen (ties: the lowest index), as the PointNet++ CUDA kernel. Returns `m` indices.
pub fn farthest_point_sample(points: &[Point], m: usize) -> Vec<usize> {
    let mut chosen = Vec::with_capacity(m.min(points.len()));
    if points.is_empty() || m == 0 {
        return chosen;
    }
    let mut best = vec![f32::INFINITY; points.len()];
    let mut last = 0;
    chosen.push(0);
    while chosen.len() < m.min(points.len()) {
        let lp = points[last];
        let mut far = (0, -1.0f32);
        for (i, p) in points.iter().enumerate() {
            let d = dist2(*p, lp);
            if d < best[i] {
                best[i] = d;
            }
            if best[i] > far.1 {
                far = (i, best[i]);
            }
        }
        last = far.0;
        chosen.push(last);
    }
    chosen
}

/// For each centre, the first `nsample` points (in index order) within `radius`, padded with the
/// first one found (the reference `query_ball_point`); a centre always finds itself when it is
/// one of the points.
pub fn ball_query(points: &[Point], centres: &[Point], radius: f32, nsample: usize) -> Vec<Vec<usize>> {
    let r2 = radius * radius;
    centres
        .iter()
        .map(|c| {
            let mut found: Vec<usize> = points
                .iter()
                .enumerate()
                .filter(|(_, p)| dist2(**p, *c) <= r2)
                .map(|(i, _)| i)
                .take(nsample)
                .collect();
            let first = found.first().copied().unwrap_or(0);
            found.resize(nsample, first);
            found
        })
        .collect()
}

/// Reads a point cloud from .ply (vertices), .npy ([n, 3] f32/f64) or .xyz (whitespace text,
/// three numbers a line), checking finiteness.
pub fn load_points(path: &Path) -> Result<Vec<Point>, GeometryError> {
    let read = |message: String| GeometryError::Read { path: path.to_owned(), message };
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let pts: Vec<Point> = match ext.as_deref() {
        Some("ply") => crate::ply::read(path)?.vertices,
        Some("npy") => {
            let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
            let arr = crate::npy::read(&bytes).map_err(|e| read(e.to_string()))?;
            if arr.shape.len() != 2 || arr.shape[1] != 3 {
                return Err(read(format!("shape {:?}: expected [n, 3]", arr.shape)));
            }
            let flat: Vec<f32> = arr.data.iter().map(|&v| v as f32).collect();
            flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
        }
        Some("xyz") | Some("txt") => {
            let text = std::fs::read_to_string(path).map_err(|e| read(e.to_string()))?;
            let mut out = Vec::new();
            for (i, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                let v: Vec<f32> =
                    line.split_whitespace()
                        .take(3)
                        .map(str::parse)
                        .collect::<Result<_, _>>()
                        .map_err(|_| read(format!("line {}: not three numbers: '{line}'", i + 1)))?;
                if v.len() != 3 {
                    return Err(read(format!("line {}: not three numbers: '{line}'", i + 1)));
                }
                out.push([v[0], v[1], v[2]]);
            }
            out
        }
        _ => return Err(GeometryError::Extension { path: path.to_owned() }),
    };
    let what = path.display().to_string();
    if pts.is_empty() {
        return Err(GeometryError::Empty { what });
    }
    if let Some((index, v)) = pts.iter().enumerate().find(|(_, v)| v.iter().any(|c| !c.is_finite())) {
        return Err(GeometryError::NonFinite { what, index, value: *v });
    }
    Ok(pts)
}

/// Writes [n, 3] little-endian f32 NPY, atomically (a kill leaves the old file or the new one).
pub fn write_npy(path: &Path, points: &[Point]) -> Result<(), GeometryError> {
    use npyz::WriterBuilder;
    let err = |message: String| GeometryError::Write { path: path.to_owned(), message };
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut w = npyz::WriteOptions::<f32>::new()
            .default_dtype()
            .writer(&mut buf)
            .shape(&[points.len() as u64, 3])
            .begin_nd()
            .map_err(|e| err(e.to_string()))?;
        w.extend(points.iter().flat_map(|p| p.iter().copied())).map_err(|e| err(e.to_string()))?;
        w.finish().map_err(|e| err(e.to_string()))?;
    }
    gsl_io::write_atomic(path, &buf.into_inner()).map_err(|e| err(e.to_string()))
}
