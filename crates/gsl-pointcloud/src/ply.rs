//! PLY files (ply-rs): read vertices and faces, write a point cloud. The one home of the
//! format's rules for meshes (`Mesh::load`) and point clouds (`load_points`).

use crate::error::GeometryError;
use std::path::Path;

/// What ply-rs does not check before it trusts a header (found by fuzzing): a number too long
/// for a u64 panics its parser, and an element count larger than the file could ever hold
/// would be allocated. Checked here on the header's text.
fn check_ply_header(bytes: &[u8]) -> Result<(), GeometryError> {
    let format = |message: String| GeometryError::Format { message };
    let end = bytes
        .windows(10)
        .position(|w| w == b"end_header")
        .ok_or_else(|| format("no end_header line".into()))?;
    let header = String::from_utf8_lossy(&bytes[..end]);
    for line in header.lines() {
        let mut run = String::new();
        for c in line.chars().chain([' ']) {
            if c.is_ascii_digit() {
                run.push(c);
            } else if !run.is_empty() {
                if run.parse::<u64>().is_err() {
                    return Err(format(format!("header line '{line}': the number {run} is too large")));
                }
                run.clear();
            }
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        if let ["element", _, count] = words.as_slice() {
            if count.parse::<u64>().is_ok_and(|n| n > bytes.len() as u64) {
                return Err(format(format!(
                    "header line '{line}': more elements than a file of {} bytes holds",
                    bytes.len()
                )));
            }
        }
    }
    Ok(())
}

/// What a PLY file holds: its vertices, and its faces (triangulated as fans) if it has any.
pub struct PlyData {
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Option<Vec<[u32; 3]>>,
}

/// Reads a PLY file's vertices and faces.
pub fn read(path: &Path) -> Result<PlyData, GeometryError> {
    use ply_rs::ply::Property;
    let read = |message: String| GeometryError::Read { path: path.to_owned(), message };
    let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
    check_ply_header(&bytes).map_err(|e| read(e.to_string()))?;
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
    let points: Vec<[f32; 3]> = verts
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let c =
                |k: &str| scalar(v.get(k)).ok_or_else(|| read(format!("vertex {i} lacks a numeric '{k}'")));
            Ok([c("x")?, c("y")?, c("z")?])
        })
        .collect::<Result<_, GeometryError>>()?;
    let triangles = match ply.payload.get("face") {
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
            Some(tris)
        }
        _ => None,
    };
    Ok(PlyData { vertices: points, triangles })
}

/// Writes an ASCII PLY of the points, atomically (a kill leaves the old file or the new one).
pub fn write_points(path: &Path, points: &[[f32; 3]]) -> Result<(), GeometryError> {
    let err = |message: String| GeometryError::Write { path: path.to_owned(), message };
    let mut body = format!("ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n", points.len());
    for p in points {
        body.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    gsl_io::write_atomic(path, body.as_bytes()).map_err(|e| err(e.to_string()))
}
