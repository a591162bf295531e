//! Point clouds: area-weighted surface sampling, unit-sphere normalisation, farthest-point
//! sampling and ball query (as the PointNet++ reference code), and file IO (PLY, NPY, XYZ).

use crate::mesh::{norm, GeometryError, Mesh};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::io::Write;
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
        Some("ply") => read_ply(path)?.0,
        Some("npy") => {
            let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
            let arr = crate::npy::read(&bytes).map_err(read)?;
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

/// Vertices (and faces, if any) of a PLY file.
/// What ply-rs does not check before it trusts a header (found by fuzzing): a number too long
/// for a u64 panics its parser, and an element count larger than the file could ever hold
/// would be allocated. Checked here on the header's text.
fn check_ply_header(bytes: &[u8]) -> Result<(), String> {
    let end = bytes.windows(10).position(|w| w == b"end_header").ok_or("no end_header line")?;
    let header = String::from_utf8_lossy(&bytes[..end]);
    for line in header.lines() {
        let mut run = String::new();
        for c in line.chars().chain([' ']) {
            if c.is_ascii_digit() {
                run.push(c);
            } else if !run.is_empty() {
                if run.parse::<u64>().is_err() {
                    return Err(format!("header line '{line}': the number {run} is too large"));
                }
                run.clear();
            }
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        if let ["element", _, count] = words.as_slice() {
            if count.parse::<u64>().is_ok_and(|n| n > bytes.len() as u64) {
                return Err(format!(
                    "header line '{line}': more elements than a file of {} bytes holds",
                    bytes.len()
                ));
            }
        }
    }
    Ok(())
}

pub(crate) fn read_ply(path: &Path) -> Result<(Vec<Point>, Option<Mesh>), GeometryError> {
    use ply_rs::ply::Property;
    let read = |message: String| GeometryError::Read { path: path.to_owned(), message };
    let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
    check_ply_header(&bytes).map_err(read)?;
    let mut f = std::io::Cursor::new(&bytes);
    let ply = ply_rs::parser::Parser::<ply_rs::ply::DefaultElement>::new()
        .read_ply(&mut f)
        .map_err(|e| read(e.to_string()))?;
    let scalar = |p: Option<&Property>| -> Option<f32> {
        Some(match p? {
            Property::Float(v) => *v,
            Property::Double(v) => *v as f32,
            Property::Int(v) => *v as f32,
            Property::UInt(v) => *v as f32,
            Property::Short(v) => *v as f32,
            Property::UShort(v) => *v as f32,
            Property::Char(v) => *v as f32,
            Property::UChar(v) => *v as f32,
            _ => return None,
        })
    };
    let verts = ply.payload.get("vertex").ok_or_else(|| read("no vertex element".into()))?;
    let points: Vec<Point> = verts
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let c =
                |k: &str| scalar(v.get(k)).ok_or_else(|| read(format!("vertex {i} lacks a numeric '{k}'")));
            Ok([c("x")?, c("y")?, c("z")?])
        })
        .collect::<Result<_, GeometryError>>()?;
    let mesh = match ply.payload.get("face") {
        Some(faces) if !faces.is_empty() => {
            let mut tris = Vec::new();
            for (i, f) in faces.iter().enumerate() {
                let negative = || read(format!("face {i} has a negative vertex index"));
                let idx: Vec<u32> = match f.get("vertex_indices").or_else(|| f.get("vertex_index")) {
                    Some(Property::ListInt(v)) => v
                        .iter()
                        .map(|&x| u32::try_from(x).map_err(|_| negative()))
                        .collect::<Result<_, _>>()?,
                    Some(Property::ListUInt(v)) => v.clone(),
                    Some(Property::ListUChar(v)) => v.iter().map(|&x| u32::from(x)).collect(),
                    Some(Property::ListUShort(v)) => v.iter().map(|&x| u32::from(x)).collect(),
                    Some(Property::ListShort(v)) => v
                        .iter()
                        .map(|&x| u32::try_from(x).map_err(|_| negative()))
                        .collect::<Result<_, _>>()?,
                    _ => return Err(read(format!("face {i} has no vertex_indices list"))),
                };
                for k in 1..idx.len().saturating_sub(1) {
                    tris.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            Some(Mesh { vertices: points.clone(), triangles: tris })
        }
        _ => None,
    };
    Ok((points, mesh))
}

/// Writes [n, 3] little-endian f32 NPY.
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
    std::fs::write(path, buf.into_inner()).map_err(|e| err(e.to_string()))
}

/// Writes an ASCII PLY of the points.
pub fn write_ply(path: &Path, points: &[Point]) -> Result<(), GeometryError> {
    let err = |message: String| GeometryError::Write { path: path.to_owned(), message };
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| err(e.to_string()))?);
    let mut body = format!("ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n", points.len());
    for p in points {
        body.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    f.write_all(body.as_bytes()).map_err(|e| err(e.to_string()))
}
