//! Articulated objects as files, in the PartNet-Mobility layout:
//! `DIR/<id>/mobility.urdf`, meshes under `DIR/<id>/textured_objs/`, and `semantics.txt`
//! naming the switch links (`<link> hinge switch`). Collision comes from URDF primitives where
//! given, from the convex decomposition of mesh collisions otherwise.
//!
//! The writer is ours (plain text, byte-for-byte deterministic); the reader is urdf-rs.

use super::spec::{ArticulatedObject, Geometry, Joint, JointKind, Link, Origin, Shape, TriMesh};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

pub const URDF_FILE: &str = "mobility.urdf";
pub const SEMANTICS_FILE: &str = "semantics.txt";
pub const MESH_DIR: &str = "textured_objs";

#[derive(Debug, Error)]
pub enum LoadError {
    #[error("{path}: cannot read: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: not a valid URDF: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: link '{link}': mesh '{mesh}' not found ({error})")]
    MissingMesh { path: PathBuf, link: String, mesh: String, error: String },
    #[error("{path}: link '{link}': mesh '{mesh}': {message}")]
    BadMesh { path: PathBuf, link: String, mesh: String, message: String },
    #[error("{path}: joint '{joint}' has no limits (continuous or missing <limit>); a switch needs a range to turn through")]
    NoLimits { path: PathBuf, joint: String },
    #[error("{path}: joint '{joint}': limits [{lower}, {upper}] are not a finite range with lower < upper")]
    BadLimits { path: PathBuf, joint: String, lower: f64, upper: f64 },
    #[error("{path}: joint '{joint}': axis {axis:?} is not a finite non-zero vector")]
    BadAxis { path: PathBuf, joint: String, axis: [f64; 3] },
    #[error("{path}: joint '{joint}' is of type {kind}; only revolute and fixed joints are supported")]
    UnsupportedJoint { path: PathBuf, joint: String, kind: String },
    #[error("{path}: joint '{joint}' refers to unknown link '{link}'")]
    UnknownLink { path: PathBuf, joint: String, link: String },
    #[error("{path}: {message}")]
    Structure { path: PathBuf, message: String },
    #[error("{path}: link '{link}': {message}")]
    BadShape { path: PathBuf, link: String, message: String },
}

fn fmt3(v: [f32; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn origin_xml(o: &Origin) -> String {
    format!("<origin xyz=\"{}\" rpy=\"{}\"/>", fmt3(o.xyz), fmt3(o.rpy))
}

fn geometry_xml(g: &Geometry) -> String {
    match g {
        Geometry::Box { size } => format!("<box size=\"{}\"/>", fmt3(*size)),
        Geometry::Cylinder { radius, length } => {
            format!("<cylinder radius=\"{radius}\" length=\"{length}\"/>")
        }
        Geometry::Sphere { radius } => format!("<sphere radius=\"{radius}\"/>"),
        Geometry::Mesh { filename, scale } => {
            format!("<mesh filename=\"{filename}\" scale=\"{}\"/>", fmt3(*scale))
        }
    }
}

/// The files of one object: `(relative path, contents)`, URDF first. Visual geometry is written
/// as one OBJ mesh per link (what point clouds are sampled from); collision as primitives.
pub fn export_files(obj: &ArticulatedObject) -> Vec<(String, String)> {
    let mut files = Vec::new();
    let mut urdf = format!("<?xml version=\"1.0\"?>\n<robot name=\"{}\">\n", obj.name);
    for link in &obj.links {
        let _ = writeln!(urdf, "  <link name=\"{}\">", link.name);
        let mut mesh = TriMesh::default();
        for shape in &link.visual {
            match super::mesh::primitive_mesh(shape) {
                Some(m) => mesh.append(&m, |p| p),
                None => {
                    let _ = writeln!(
                        urdf,
                        "    <visual>{}<geometry>{}</geometry></visual>",
                        origin_xml(&shape.origin),
                        geometry_xml(&shape.geometry)
                    );
                }
            }
        }
        if !mesh.triangles.is_empty() {
            let file = format!("{MESH_DIR}/{}.obj", link.name);
            let _ = writeln!(
                urdf,
                "    <visual>{}<geometry>{}</geometry></visual>",
                origin_xml(&Origin::default()),
                geometry_xml(&Geometry::Mesh { filename: file.clone(), scale: [1.0; 3] })
            );
            let text = mesh.to_obj(&format!("{} / {file}", obj.name));
            files.push((file, text));
        }
        for shape in &link.collision {
            let _ = writeln!(
                urdf,
                "    <collision>{}<geometry>{}</geometry></collision>",
                origin_xml(&shape.origin),
                geometry_xml(&shape.geometry)
            );
        }
        let _ = writeln!(urdf, "  </link>");
    }
    for j in &obj.joints {
        let kind = match j.kind {
            JointKind::Fixed => "fixed",
            JointKind::Revolute { .. } => "revolute",
        };
        let _ = writeln!(urdf, "  <joint name=\"{}\" type=\"{kind}\">", j.name);
        let _ = writeln!(urdf, "    {}", origin_xml(&j.origin));
        let _ = writeln!(urdf, "    <parent link=\"{}\"/>\n    <child link=\"{}\"/>", j.parent, j.child);
        let _ = writeln!(urdf, "    <axis xyz=\"{}\"/>", fmt3(j.axis));
        if let JointKind::Revolute { lower, upper } = j.kind {
            let _ = writeln!(
                urdf,
                "    <limit lower=\"{lower}\" upper=\"{upper}\" effort=\"10\" velocity=\"10\"/>"
            );
        }
        let _ = writeln!(urdf, "    <dynamics damping=\"{}\" friction=\"{}\"/>", j.damping, j.friction);
        let _ = writeln!(urdf, "  </joint>");
    }
    urdf.push_str("</robot>\n");
    // Mesh files the object already had (a loaded object's visuals and mesh collisions).
    for (name, mesh) in &obj.meshes {
        if !files.iter().any(|(f, _)| f == name) {
            files.push((name.clone(), mesh.to_obj(&format!("{} / {name}", obj.name))));
        }
    }
    let mut semantics = String::new();
    for link in &obj.links {
        let parent_joint = obj.joints.iter().find(|j| j.child == link.name);
        let line = match parent_joint {
            Some(j) if obj.switches.contains(&j.name) => "hinge switch",
            Some(j) if matches!(j.kind, JointKind::Revolute { .. }) => "hinge spout",
            _ => "static body",
        };
        let _ = writeln!(semantics, "{} {line}", link.name);
    }
    let mut out = vec![(URDF_FILE.to_string(), urdf), (SEMANTICS_FILE.to_string(), semantics)];
    out.extend(files);
    out
}

/// Writes the object's folder (`dir/<name>/...`), every file atomically (temporary + rename).
pub fn export(obj: &ArticulatedObject, dir: &Path) -> std::io::Result<PathBuf> {
    let root = dir.join(&obj.name);
    for (rel, text) in export_files(obj) {
        let path = root.join(&rel);
        let parent = path.parent().expect("files live in folders");
        std::fs::create_dir_all(parent)?;
        let tmp = parent.join(format!(".{}.tmp", path.file_name().unwrap().to_string_lossy()));
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, &path)?;
    }
    Ok(root)
}

/// Loads an object folder in the layout above.
pub fn load(dir: &Path) -> Result<ArticulatedObject, LoadError> {
    let urdf_path = dir.join(URDF_FILE);
    let urdf = std::fs::read_to_string(&urdf_path)
        .map_err(|error| LoadError::Io { path: urdf_path.clone(), error })?;
    let semantics = std::fs::read_to_string(dir.join(SEMANTICS_FILE)).ok();
    let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "object".into());
    parse(&name, &urdf, semantics.as_deref(), &urdf_path, |file| {
        std::fs::read_to_string(dir.join(file)).map_err(|e| e.to_string())
    })
}

/// Parses URDF text; `read_mesh` fetches a mesh file's text by its URDF filename. Used for
/// folders on disk and for the built-in suite's in-memory files alike.
pub fn parse(
    name: &str,
    urdf: &str,
    semantics: Option<&str>,
    path: &Path,
    read_mesh: impl Fn(&str) -> Result<String, String>,
) -> Result<ArticulatedObject, LoadError> {
    let p = || path.to_path_buf();
    let robot = urdf_rs::read_from_string(urdf)
        .map_err(|e| LoadError::Parse { path: p(), message: e.to_string() })?;
    let mut meshes = BTreeMap::new();
    let pose = |o: &urdf_rs::Pose| Origin { xyz: o.xyz.0.map(|v| v as f32), rpy: o.rpy.0.map(|v| v as f32) };
    let mut links = Vec::new();
    for l in &robot.links {
        let mut convert = |origin: &urdf_rs::Pose, g: &urdf_rs::Geometry| -> Result<Shape, LoadError> {
            let bad = |message: String| LoadError::BadShape { path: p(), link: l.name.clone(), message };
            let positive = |v: f64, what: &str| {
                if v.is_finite() && v > 0.0 {
                    Ok(v as f32)
                } else {
                    Err(bad(format!("{what} {v} must be positive")))
                }
            };
            let geometry = match g {
                urdf_rs::Geometry::Box { size } => Geometry::Box {
                    size: [
                        positive(size.0[0], "box size")?,
                        positive(size.0[1], "box size")?,
                        positive(size.0[2], "box size")?,
                    ],
                },
                urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                    radius: positive(*radius, "cylinder radius")?,
                    length: positive(*length, "cylinder length")?,
                },
                urdf_rs::Geometry::Sphere { radius } => {
                    Geometry::Sphere { radius: positive(*radius, "sphere radius")? }
                }
                urdf_rs::Geometry::Capsule { .. } => {
                    return Err(bad("capsule geometry is not supported".into()))
                }
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let file = filename.trim_start_matches("package://").to_string();
                    if !meshes.contains_key(&file) {
                        let text = read_mesh(&file).map_err(|error| LoadError::MissingMesh {
                            path: p(),
                            link: l.name.clone(),
                            mesh: file.clone(),
                            error,
                        })?;
                        let mesh = TriMesh::from_obj(&text).map_err(|message| LoadError::BadMesh {
                            path: p(),
                            link: l.name.clone(),
                            mesh: file.clone(),
                            message,
                        })?;
                        meshes.insert(file.clone(), mesh);
                    }
                    let scale = scale.as_ref().map_or([1.0; 3], |s| s.0.map(|v| v as f32));
                    Geometry::Mesh { filename: file, scale }
                }
            };
            let origin = pose(origin);
            if origin.xyz.iter().chain(&origin.rpy).any(|v| !v.is_finite()) {
                return Err(bad("origin is not finite".into()));
            }
            Ok(Shape { origin, geometry })
        };
        let visual = l.visual.iter().map(|v| convert(&v.origin, &v.geometry)).collect::<Result<_, _>>()?;
        let collision =
            l.collision.iter().map(|c| convert(&c.origin, &c.geometry)).collect::<Result<Vec<_>, _>>()?;
        links.push(Link { name: l.name.clone(), collision, visual });
    }
    // A link with a visual mesh but no collision collides as its meshes' convex decomposition.
    for link in &mut links {
        if link.collision.is_empty() {
            link.collision =
                link.visual.iter().filter(|s| matches!(s.geometry, Geometry::Mesh { .. })).cloned().collect();
        }
    }
    let names: BTreeSet<&str> = links.iter().map(|l| l.name.as_str()).collect();
    let mut joints = Vec::new();
    for j in &robot.joints {
        for link in [&j.parent.link, &j.child.link] {
            if !names.contains(link.as_str()) {
                return Err(LoadError::UnknownLink { path: p(), joint: j.name.clone(), link: link.clone() });
            }
        }
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Revolute => {
                let (lower, upper) = (j.limit.lower, j.limit.upper);
                if lower == 0.0 && upper == 0.0 || lower.is_infinite() && upper.is_infinite() {
                    return Err(LoadError::NoLimits { path: p(), joint: j.name.clone() });
                }
                if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                    return Err(LoadError::BadLimits { path: p(), joint: j.name.clone(), lower, upper });
                }
                JointKind::Revolute { lower: lower as f32, upper: upper as f32 }
            }
            urdf_rs::JointType::Continuous => {
                return Err(LoadError::NoLimits { path: p(), joint: j.name.clone() })
            }
            ref other => {
                return Err(LoadError::UnsupportedJoint {
                    path: p(),
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        let axis = j.axis.xyz.0;
        let norm = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !norm.is_finite() || norm < 1e-9 {
            return Err(LoadError::BadAxis { path: p(), joint: j.name.clone(), axis });
        }
        let (damping, friction) =
            j.dynamics.as_ref().map_or((0.0, 0.0), |d| (d.damping as f32, d.friction as f32));
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            origin: pose(&j.origin),
            // Renormalise only what is not already unit length, so files round-trip exactly.
            axis: if (norm - 1.0).abs() < 1e-6 {
                axis.map(|v| v as f32)
            } else {
                axis.map(|v| (v / norm) as f32)
            },
            damping,
            friction,
        });
    }
    // A tree: one root, every other link the child of exactly one joint, all reachable.
    let mut child_count: BTreeMap<&str, usize> = BTreeMap::new();
    for j in &joints {
        *child_count.entry(j.child.as_str()).or_default() += 1;
    }
    if let Some((l, _)) = child_count.iter().find(|(_, &c)| c > 1) {
        return Err(LoadError::Structure {
            path: p(),
            message: format!("link '{l}' is the child of several joints"),
        });
    }
    let roots: Vec<&str> = names.iter().copied().filter(|l| !child_count.contains_key(l)).collect();
    if roots.len() != 1 {
        return Err(LoadError::Structure {
            path: p(),
            message: format!("expected one root link, found {roots:?}"),
        });
    }
    let switch_links: Option<BTreeSet<String>> = semantics.map(|s| {
        s.lines()
            .filter(|l| l.split_whitespace().nth(2) == Some("switch"))
            .filter_map(|l| l.split_whitespace().next().map(str::to_string))
            .collect()
    });
    let switches: Vec<String> = joints
        .iter()
        .filter(|j| matches!(j.kind, JointKind::Revolute { .. }))
        .filter(|j| switch_links.as_ref().is_none_or(|s| s.contains(&j.child)))
        .map(|j| j.name.clone())
        .collect();
    if switches.is_empty() {
        return Err(LoadError::Structure { path: p(), message: "no revolute switch joint to turn".into() });
    }
    let obj = ArticulatedObject { name: name.to_string(), links, joints, switches, meshes };
    if obj.link_poses(|_| 0.0).len() != obj.links.len() {
        return Err(LoadError::Structure {
            path: p(),
            message: "some links are not connected to the root".into(),
        });
    }
    Ok(obj)
}

/// Round trip through the file form in memory: what the built-in suite does so that it runs on
/// exactly what `gsl env export` writes.
pub fn through_files(obj: &ArticulatedObject) -> Result<ArticulatedObject, LoadError> {
    let files: BTreeMap<String, String> = export_files(obj).into_iter().collect();
    let path = PathBuf::from(format!("<builtin>/{}/{URDF_FILE}", obj.name));
    parse(&obj.name, &files[URDF_FILE], files.get(SEMANTICS_FILE).map(String::as_str), &path, |f| {
        files.get(f).cloned().ok_or_else(|| "no such file".to_string())
    })
}
