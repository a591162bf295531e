//! Geometry below the task and the robot: triangle meshes (primitives, OBJ text, bounds),
//! used by the faucets (`faucet`), the Panda's collision model (`panda`) and the renderer.

use rapier3d::math::Vector;
use std::f32::consts::TAU;
use std::fmt::Write;

use crate::Error;

/// An OBJ line that cannot be read (`line` is 1-based).
fn obj_line(line: usize, message: String) -> Error {
    Error::ObjLine { line, message }
}

/// A triangle mesh in a link's frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Axis-aligned bounds of the vertices (infinite, inverted, when there are none).
    pub fn bounds(&self) -> (Vector, Vector) {
        let mut lo = Vector::splat(f32::INFINITY);
        let mut hi = Vector::splat(f32::NEG_INFINITY);
        for &p in &self.vertices {
            lo = lo.min(Vector::from(p));
            hi = hi.max(Vector::from(p));
        }
        (lo, hi)
    }
}

/// Segments around a cylinder: fine enough for point clouds to look round.
const CYLINDER_SEGMENTS: u32 = 24;

impl TriMesh {
    /// Appends `other` transformed by `f` (a point map).
    pub fn append(&mut self, other: &TriMesh, f: impl Fn(Vector) -> Vector) {
        let base = self.vertices.len() as u32;
        self.vertices.extend(other.vertices.iter().map(|&v| f(Vector::from(v)).to_array()));
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    }

    pub fn cuboid(size: [f32; 3]) -> TriMesh {
        let h = [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0];
        let vertices = (0..8)
            .map(|i| {
                [
                    if i & 1 == 0 { -h[0] } else { h[0] },
                    if i & 2 == 0 { -h[1] } else { h[1] },
                    if i & 4 == 0 { -h[2] } else { h[2] },
                ]
            })
            .collect();
        // Two outward-facing triangles per face.
        let faces = [
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
        ];
        let triangles = faces.iter().flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]]).collect();
        TriMesh { vertices, triangles }
    }

    /// A closed cylinder along z, centred at the origin.
    pub fn cylinder(radius: f32, length: f32) -> TriMesh {
        let n = CYLINDER_SEGMENTS;
        let h = length / 2.0;
        let mut vertices = vec![[0.0, 0.0, -h], [0.0, 0.0, h]];
        for i in 0..n {
            let a = TAU * i as f32 / n as f32;
            let (s, c) = a.sin_cos();
            vertices.push([radius * c, radius * s, -h]);
            vertices.push([radius * c, radius * s, h]);
        }
        let mut triangles = Vec::new();
        for i in 0..n {
            let (b0, t0) = (2 + 2 * i, 3 + 2 * i);
            let (b1, t1) = (2 + 2 * ((i + 1) % n), 3 + 2 * ((i + 1) % n));
            triangles.push([0, b1, b0]);
            triangles.push([1, t0, t1]);
            triangles.push([b0, b1, t1]);
            triangles.push([b0, t1, t0]);
        }
        TriMesh { vertices, triangles }
    }

    /// A UV sphere.
    pub fn sphere(radius: f32) -> TriMesh {
        let (rings, segs) = (8u32, 16u32);
        let mut vertices = vec![[0.0, 0.0, radius], [0.0, 0.0, -radius]];
        for r in 1..rings {
            let phi = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..segs {
                let th = TAU * s as f32 / segs as f32;
                vertices.push([
                    radius * phi.sin() * th.cos(),
                    radius * phi.sin() * th.sin(),
                    radius * phi.cos(),
                ]);
            }
        }
        let idx = |r: u32, s: u32| 2 + (r - 1) * segs + (s % segs);
        let mut triangles = Vec::new();
        for s in 0..segs {
            triangles.push([0, idx(1, s), idx(1, s + 1)]);
            triangles.push([1, idx(rings - 1, s + 1), idx(rings - 1, s)]);
            for r in 1..rings - 1 {
                triangles.push([idx(r, s), idx(r + 1, s), idx(r + 1, s + 1)]);
                triangles.push([idx(r, s), idx(r + 1, s + 1), idx(r, s + 1)]);
            }
        }
        TriMesh { vertices, triangles }
    }

    /// Total surface area.
    pub fn area(&self) -> f32 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| Vector::from(self.vertices[i as usize]));
                (b - a).cross(c - a).length() / 2.0
            })
            .sum()
    }

    pub fn to_obj(&self, comment: &str) -> String {
        let mut s = format!("# {comment}\n");
        for v in &self.vertices {
            let _ = writeln!(s, "v {} {} {}", v[0], v[1], v[2]);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    /// Hand-written rather than tobj so that an error names the line and the vertex at fault.
    /// Parses OBJ text (vertices and faces; polygons are fanned into triangles; normals,
    /// texture coordinates and materials ignored). Checks indices and finiteness.
    pub fn from_obj(text: &str) -> Result<TriMesh, Error> {
        let (mesh, _) = parse_obj(text)?;
        Ok(mesh)
    }

    /// The OBJ's parts (`o` and `g` sections with faces), each with just the vertices its faces
    /// use: how convex-decomposed files (PartNet-Mobility's `mobility_cvx.urdf` meshes) keep one
    /// convex piece per part.
    pub fn obj_parts(text: &str) -> Result<Vec<TriMesh>, Error> {
        let (mesh, starts) = parse_obj(text)?;
        let mut parts = Vec::new();
        for (k, &start) in starts.iter().enumerate() {
            let end = starts.get(k + 1).copied().unwrap_or(mesh.triangles.len());
            if start == end {
                continue;
            }
            let mut index = std::collections::BTreeMap::new();
            let mut part = TriMesh::default();
            for t in &mesh.triangles[start..end] {
                let tri = t.map(|v| {
                    *index.entry(v).or_insert_with(|| {
                        part.vertices.push(mesh.vertices[v as usize]);
                        (part.vertices.len() - 1) as u32
                    })
                });
                part.triangles.push(tri);
            }
            parts.push(part);
        }
        Ok(parts)
    }
}

/// The whole mesh, and the first triangle of each `o`/`g` section (the first section starts
/// at 0). Face indices are resolved as OBJ defines them: 1-based, negative ones counting back
/// from the last vertex read so far.
fn parse_obj(text: &str) -> Result<(TriMesh, Vec<usize>), Error> {
    let mut mesh = TriMesh::default();
    let mut starts = vec![0];
    for (lineno, line) in text.lines().enumerate() {
        let lineno = lineno + 1;
        let mut parts = line.split_whitespace();
        match parts.next() {
            Some("v") => {
                let xyz: Vec<f32> =
                    parts.take(3).map(|p| p.parse::<f32>()).collect::<Result<_, _>>().map_err(|_| {
                        obj_line(lineno, format!("vertex coordinates are not numbers: '{line}'"))
                    })?;
                if xyz.len() != 3 {
                    return Err(obj_line(lineno, format!("vertex needs 3 coordinates: '{line}'")));
                }
                if xyz.iter().any(|v| !v.is_finite()) {
                    let vertex = mesh.vertices.len() + 1;
                    return Err(obj_line(lineno, format!("vertex {vertex} is not finite: '{line}'")));
                }
                mesh.vertices.push([xyz[0], xyz[1], xyz[2]]);
            }
            Some("f") => {
                let n = mesh.vertices.len() as i64;
                let resolved: Vec<u32> = parts
                    .map(|p| {
                        let i = p.split('/').next().unwrap_or("").parse::<i64>().map_err(|_| {
                            obj_line(lineno, format!("face indices are not integers: '{line}'"))
                        })?;
                        let r = if i < 0 { n + i } else { i - 1 };
                        if i == 0 || r < 0 || r >= n {
                            Err(obj_line(
                                lineno,
                                format!("face index {i} out of range ({n} vertices read so far)"),
                            ))
                        } else {
                            Ok(r as u32)
                        }
                    })
                    .collect::<Result<_, _>>()?;
                if resolved.len() < 3 {
                    return Err(obj_line(lineno, "a face needs at least 3 vertices".into()));
                }
                for k in 1..resolved.len() - 1 {
                    mesh.triangles.push([resolved[0], resolved[k], resolved[k + 1]]);
                }
            }
            Some("o" | "g") if *starts.last().expect("never empty") != mesh.triangles.len() => {
                starts.push(mesh.triangles.len());
            }
            _ => {}
        }
    }
    if mesh.triangles.is_empty() {
        return Err(Error::ObjNoFaces);
    }
    Ok((mesh, starts))
}
