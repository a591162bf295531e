//! Triangle meshes from OBJ (tobj), STL (stl_io) and PLY (ply-rs), validated on load.

pub use crate::error::GeometryError;
use std::path::Path;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
pub(crate) fn norm(a: [f32; 3]) -> f32 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

impl Mesh {
    /// Area of each triangle.
    pub fn triangle_areas(&self) -> Vec<f32> {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                0.5 * norm(cross(sub(b, a), sub(c, a)))
            })
            .collect()
    }

    /// Checks the mesh is non-empty, finite, indexed correctly and has area.
    pub fn validate(&self, what: &str) -> Result<(), GeometryError> {
        let w = || what.to_string();
        if self.triangles.is_empty() || self.vertices.is_empty() {
            return Err(GeometryError::Empty { what: w() });
        }
        if let Some((index, v)) =
            self.vertices.iter().enumerate().find(|(_, v)| v.iter().any(|c| !c.is_finite()))
        {
            return Err(GeometryError::NonFinite { what: w(), index, value: *v });
        }
        for (face, t) in self.triangles.iter().enumerate() {
            if let Some(&index) = t.iter().find(|&&i| i as usize >= self.vertices.len()) {
                return Err(GeometryError::BadIndex { what: w(), face, index, count: self.vertices.len() });
            }
        }
        if self.triangle_areas().iter().sum::<f32>() <= 0.0 {
            return Err(GeometryError::ZeroArea { what: w() });
        }
        Ok(())
    }

    /// Reads .obj, .stl or .ply by extension, then validates.
    pub fn load(path: &Path) -> Result<Mesh, GeometryError> {
        let read = |message: String| GeometryError::Read { path: path.to_owned(), message };
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let mesh = match ext.as_deref() {
            Some("obj") => {
                let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
                let (models, _) = tobj::load_obj(path, &opts).map_err(|e| read(e.to_string()))?;
                let mut m = Mesh::default();
                for model in models {
                    let base = m.vertices.len() as u32;
                    m.vertices.extend(model.mesh.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
                    m.triangles.extend(
                        model.mesh.indices.chunks_exact(3).map(|t| [t[0] + base, t[1] + base, t[2] + base]),
                    );
                }
                m
            }
            Some("stl") => {
                let mut f = std::fs::File::open(path).map_err(|e| read(e.to_string()))?;
                let stl = stl_io::read_stl(&mut f).map_err(|e| read(e.to_string()))?;
                Mesh {
                    vertices: stl.vertices.iter().map(|v| v.0).collect(),
                    triangles: stl.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect(),
                }
            }
            Some("ply") => {
                let ply = crate::ply::read(path)?;
                let triangles =
                    ply.triangles.ok_or_else(|| GeometryError::NoFaces { path: path.to_owned() })?;
                Mesh { vertices: ply.vertices, triangles }
            }
            _ => return Err(GeometryError::Extension { path: path.to_owned() }),
        };
        mesh.validate(&path.display().to_string())?;
        Ok(mesh)
    }
}
