//! Articulated objects as files, in the PartNet-Mobility layout:
//! `DIR/<id>/mobility.urdf`, meshes under `DIR/<id>/textured_objs/`, and `semantics.txt`
//! naming the switch links (`<link> hinge switch`). Collision comes from URDF primitives where
//! given, from the convex decomposition of mesh collisions otherwise.
//!
//! The writer is ours (plain text, byte-for-byte deterministic); the reader is
//! [`crate::urdf_xml`].

use super::spec::{ArticulatedObject, Geometry, Joint, JointKind, Link, Origin, Shape};
use crate::geometry::TriMesh;
use crate::Error;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;
use std::path::{Path, PathBuf};

pub const URDF_FILE: &str = "mobility.urdf";
/// The convex-decomposed variant PartNet-Mobility ships beside it (preferred when present).
pub const CVX_URDF_FILE: &str = "mobility_cvx.urdf";
pub const SEMANTICS_FILE: &str = "semantics.txt";
pub const MESH_DIR: &str = "textured_objs";
/// A generated faucet's parameters and family, beside its URDF (ours; PartNet has none).
pub const INFO_FILE: &str = "info.json";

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
        Geometry::Mesh { filename, scale } | Geometry::ConvexMesh { filename, scale } => {
            format!("<mesh filename=\"{filename}\" scale=\"{}\"/>", fmt3(*scale))
        }
    }
}

/// A file name for a link's mesh: the link's name with anything but letters, digits, `-` and
/// `_` replaced (a link named `../../x` must not write outside the folder), plus a short hash of
/// the original name when anything was replaced, so two links never share a file.
fn file_stem_for(link: &str) -> String {
    let safe: String = link
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect();
    if safe == link && !safe.is_empty() {
        return safe;
    }
    let h = gsl_seed::fingerprint(link.as_bytes());
    format!("{safe}-{:08x}", h as u32)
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
            let file = format!("{MESH_DIR}/{}.obj", file_stem_for(&link.name));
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
        let _ = writeln!(urdf, "  <joint name=\"{}\" type=\"{}\">", j.name, j.kind.name());
        let _ = writeln!(urdf, "    {}", origin_xml(&j.origin));
        let _ = writeln!(urdf, "    <parent link=\"{}\"/>\n    <child link=\"{}\"/>", j.parent, j.child);
        let _ = writeln!(urdf, "    <axis xyz=\"{}\"/>", fmt3(j.axis));
        if let JointKind::Revolute { lower, upper } | JointKind::Prismatic { lower, upper } = j.kind {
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
            Some(j) if j.kind.turns() => "hinge spout",
            Some(j) if matches!(j.kind, JointKind::Prismatic { .. }) => "slider part",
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
    let stem = file_stem_for(&obj.name);
    let root = dir.join(&stem);
    for (rel, text) in export_files(obj) {
        // Every path stays inside the object's folder (loaded mesh paths were checked on load;
        // this holds for objects built in memory too).
        let p = Path::new(&rel);
        if p.is_absolute() || p.components().any(|c| !matches!(c, std::path::Component::Normal(_))) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{}: file '{rel}' would leave the object's folder", obj.name),
            ));
        }
        // Folders made under `dir` one by one, none of them a link: a link planted in the output
        // folder is an error, not a way to write elsewhere.
        let rel_dir = Path::new(&stem).join(p.parent().unwrap_or(Path::new("")));
        let parent = gsl_io::real_dir_under(dir, &rel_dir)?;
        let path = parent.join(p.file_name().expect("files have names"));
        gsl_io::write_atomic(&path, text.as_bytes())?;
    }
    Ok(root)
}

/// The object's URDF in `dir`: `mobility_cvx.urdf` (convex collision parts, what ManiSkill2
/// loads) when present, else `mobility.urdf`. None if neither exists.
pub fn urdf_path(dir: &Path) -> Option<PathBuf> {
    [CVX_URDF_FILE, URDF_FILE].iter().map(|f| dir.join(f)).find(|p| p.is_file())
}

/// Largest mesh or URDF file read (a bigger one is refused, not read until memory runs out).
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// Reads a text file that must be a regular file of at most [`MAX_FILE_BYTES`].
pub(crate) fn read_text(path: &Path) -> Result<String, gsl_io::ReadError> {
    gsl_io::read_text_capped(path, MAX_FILE_BYTES)
}

/// Per-object metadata in ManiSkill2's format (`mani_skill2/assets/partnet_mobility/meta/
/// info_faucet_train.json`: `{"5002": {"scale": .., "offset": [..], "semantics": [[link, kind,
/// label], ..], "bbox": ..}, ..}`); every field optional.
#[derive(Debug, Clone, Default, PartialEq, serde::Deserialize)]
pub struct ObjectMeta {
    #[serde(default)]
    pub scale: Option<f32>,
    #[serde(default)]
    pub offset: Option<[f32; 3]>,
    #[serde(default)]
    pub semantics: Option<Vec<[String; 3]>>,
}

/// Where a loaded object's switches and size came from, and what it is made of: what
/// `gsl env info` shows.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct LoadReport {
    /// The URDF file read (`mobility_cvx.urdf` or `mobility.urdf`).
    pub urdf: String,
    /// "metadata", "semantics.txt" or "every revolute joint".
    pub switches_from: String,
    /// Switch links that slide (pull-out stems): not turnable, left out.
    pub prismatic_switches: Vec<String>,
    pub mesh_files: usize,
    pub mesh_vertices: usize,
}

/// Loads an object folder in the layout above.
pub fn load(dir: &Path) -> Result<ArticulatedObject, Error> {
    load_with(dir, None).map(|(o, _)| o)
}

/// Loads an object folder; `meta` (from a metadata file) overrides `semantics.txt`.
pub fn load_with(dir: &Path, meta: Option<&ObjectMeta>) -> Result<(ArticulatedObject, LoadReport), Error> {
    let urdf_path = urdf_path(dir).unwrap_or_else(|| dir.join(URDF_FILE));
    let io = |path: &Path, error: String| Error::Io { path: path.to_path_buf(), error };
    let urdf = read_text(&urdf_path).map_err(|e| io(&urdf_path, e.to_string()))?;
    let semantics_path = dir.join(SEMANTICS_FILE);
    let (semantics, switches_from) = match meta.and_then(|m| m.semantics.clone()) {
        Some(entries) => (Some(entries), "metadata"),
        None if semantics_path.exists() => {
            let text = read_text(&semantics_path).map_err(|e| io(&semantics_path, e.to_string()))?;
            (Some(parse_semantics(&text, &semantics_path)?), SEMANTICS_FILE)
        }
        None => (None, "every revolute joint"),
    };
    let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "object".into());
    let root = std::fs::canonicalize(dir).map_err(|e| io(dir, e.to_string()))?;
    let mut report = LoadReport {
        urdf: urdf_path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        switches_from: switches_from.into(),
        ..Default::default()
    };
    let obj = parse_with(&name, &urdf, semantics.as_deref(), &urdf_path, &mut report, |file| {
        // Mesh paths are relative to the URDF and stay inside the object's folder (symlinks
        // resolved): a file elsewhere is refused, not read.
        let rel = Path::new(file);
        if rel.is_absolute() || rel.components().any(|c| matches!(c, std::path::Component::ParentDir)) {
            return Err(Error::MeshRefused);
        }
        let full = std::fs::canonicalize(dir.join(rel)).map_err(|e| Error::MeshRead(e.into()))?;
        if !full.starts_with(&root) {
            return Err(Error::MeshRefused);
        }
        read_text(&full).map_err(|e| Error::MeshRead(e.into()))
    })?;
    Ok((obj, report))
}

/// `semantics.txt`: one line per link, `<link> <joint kind> <label>`.
fn parse_semantics(text: &str, path: &Path) -> Result<Vec<[String; 3]>, Error> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] => {}
            [link, kind, label, ..] => out.push([link.to_string(), kind.to_string(), label.to_string()]),
            _ => {
                return Err(Error::Semantics {
                    path: path.to_path_buf(),
                    message: format!("line {}: expected '<link> <joint kind> <label>', got '{line}'", i + 1),
                })
            }
        }
    }
    Ok(out)
}

/// Parses URDF text; `read_mesh` fetches a mesh file's text by its URDF filename. Used for
/// folders on disk and for the built-in suite's in-memory files alike. `semantics`: the
/// `semantics.txt` text (its `switch` links are the switches; without it every revolute joint
/// is one).
pub fn parse(
    name: &str,
    urdf: &str,
    semantics: Option<&str>,
    path: &Path,
    read_mesh: impl Fn(&str) -> Result<String, Error>,
) -> Result<ArticulatedObject, Error> {
    let entries = semantics.map(|t| parse_semantics(t, &path.with_file_name(SEMANTICS_FILE))).transpose()?;
    parse_with(name, urdf, entries.as_deref(), path, &mut LoadReport::default(), read_mesh)
}

fn parse_with(
    name: &str,
    urdf: &str,
    semantics: Option<&[[String; 3]]>,
    path: &Path,
    report: &mut LoadReport,
    read_mesh: impl Fn(&str) -> Result<String, Error>,
) -> Result<ArticulatedObject, Error> {
    use crate::urdf_xml::{self, JointType};
    let p = || path.to_path_buf();
    let robot = urdf_xml::read(urdf).map_err(|e| Error::Parse { path: p(), message: e.to_string() })?;
    // Convex-decomposed files keep one convex piece per part of each collision mesh.
    let convex_parts = path.file_name().is_some_and(|f| f == CVX_URDF_FILE);
    let mut meshes = BTreeMap::new();
    let mut read_files = BTreeSet::new();
    let pose = |o: &urdf_xml::Pose| Origin { xyz: o.xyz.map(|v| v as f32), rpy: o.rpy.map(|v| v as f32) };
    let mut links = Vec::new();
    for l in &robot.links {
        let mut convert = |e: &urdf_xml::Element, collision: bool| -> Result<Vec<Shape>, Error> {
            let bad = |message: String| Error::BadShape { path: p(), link: l.name.clone(), message };
            let positive = |v: f64, what: &str| {
                if v.is_finite() && v > 0.0 {
                    Ok(v as f32)
                } else {
                    Err(bad(format!("{what} {v} must be positive")))
                }
            };
            let origin = pose(&e.origin);
            let one = |geometry| Ok(vec![Shape { origin, geometry }]);
            match &e.geometry {
                urdf_xml::Geometry::Box { size } => one(Geometry::Box {
                    size: [
                        positive(size[0], "box size")?,
                        positive(size[1], "box size")?,
                        positive(size[2], "box size")?,
                    ],
                }),
                urdf_xml::Geometry::Cylinder { radius, length } => one(Geometry::Cylinder {
                    radius: positive(*radius, "cylinder radius")?,
                    length: positive(*length, "cylinder length")?,
                }),
                urdf_xml::Geometry::Sphere { radius } => {
                    one(Geometry::Sphere { radius: positive(*radius, "sphere radius")? })
                }
                urdf_xml::Geometry::Capsule { .. } => Err(bad("capsule geometry is not supported".into())),
                urdf_xml::Geometry::Mesh { filename, scale } => {
                    let file = filename.trim_start_matches("package://").to_string();
                    let scale = scale.unwrap_or([1.0; 3]).map(|v| v as f32);
                    if scale.iter().any(|&v| !(v.is_finite() && v != 0.0)) {
                        return Err(bad(format!(
                            "mesh '{file}': scale {scale:?} must be finite and non-zero"
                        )));
                    }
                    read_files.insert(file.clone());
                    let text = read_mesh(&file).map_err(|e| match e {
                        Error::MeshRefused => {
                            Error::MeshOutside { path: p(), link: l.name.clone(), mesh: file.clone() }
                        }
                        Error::MeshRead(error) => Error::MissingMesh {
                            path: p(),
                            link: l.name.clone(),
                            mesh: file.clone(),
                            error: error.to_string(),
                        },
                        other => other,
                    })?;
                    let bad_mesh = |e: Error| Error::BadMesh {
                        path: p(),
                        link: l.name.clone(),
                        mesh: file.clone(),
                        message: e.to_string(),
                    };
                    if !(collision && convex_parts) {
                        if !meshes.contains_key(&file) {
                            let mesh = TriMesh::from_obj(&text).map_err(bad_mesh)?;
                            meshes.insert(file.clone(), mesh);
                        }
                        return one(Geometry::Mesh { filename: file, scale });
                    }
                    // One convex piece per part: each part is its own mesh entry.
                    let parts = TriMesh::obj_parts(&text).map_err(bad_mesh)?;
                    let mut shapes = Vec::new();
                    let stem = file.strip_suffix(".obj").unwrap_or(&file);
                    for (k, part) in parts.into_iter().enumerate() {
                        let key = format!("{stem}.part{k}.obj");
                        meshes.entry(key.clone()).or_insert(part);
                        shapes
                            .push(Shape { origin, geometry: Geometry::ConvexMesh { filename: key, scale } });
                    }
                    Ok(shapes)
                }
            }
        };
        let mut visual = Vec::new();
        for e in &l.visuals {
            visual.extend(convert(e, false)?);
        }
        let mut collision = Vec::new();
        for e in &l.collisions {
            collision.extend(convert(e, true)?);
        }
        links.push(Link { name: l.name.clone(), collision, visual });
    }
    // A link with a visual mesh but no collision collides as its meshes' convex decomposition.
    for link in &mut links {
        if link.collision.is_empty() {
            link.collision =
                link.visual.iter().filter(|s| matches!(s.geometry, Geometry::Mesh { .. })).cloned().collect();
        }
    }
    report.mesh_files = read_files.len();
    report.mesh_vertices = meshes.values().map(|m: &TriMesh| m.vertices.len()).sum();
    let names: BTreeSet<&str> = links.iter().map(|l| l.name.as_str()).collect();
    let mut joints = Vec::new();
    for j in &robot.joints {
        for link in [&j.parent, &j.child] {
            if !names.contains(link.as_str()) {
                return Err(Error::UnknownLink { path: p(), joint: j.name.clone(), link: link.clone() });
            }
        }
        let range = || -> Result<(f32, f32), Error> {
            let (lower, upper) = j.limit.unwrap_or((0.0, 0.0));
            if lower > upper {
                return Err(Error::BadLimits { path: p(), joint: j.name.clone(), lower, upper });
            }
            Ok((lower as f32, upper as f32))
        };
        let kind = match j.kind {
            JointType::Fixed => JointKind::Fixed,
            JointType::Revolute => {
                let (lower, upper) = range()?;
                JointKind::Revolute { lower, upper }
            }
            JointType::Continuous => JointKind::Continuous,
            JointType::Prismatic => {
                let (lower, upper) = range()?;
                JointKind::Prismatic { lower, upper }
            }
            other => {
                return Err(Error::UnsupportedJoint {
                    path: p(),
                    joint: j.name.clone(),
                    kind: other.name().into(),
                })
            }
        };
        let axis = j.axis;
        let norm = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !norm.is_finite() || norm < 1e-9 {
            return Err(Error::BadAxis { path: p(), joint: j.name.clone(), axis });
        }
        let (damping, friction) = j.dynamics.map_or((0.0, 0.0), |(d, f)| (d as f32, f as f32));
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent: j.parent.clone(),
            child: j.child.clone(),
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
        return Err(Error::Structure {
            path: p(),
            message: format!("link '{l}' is the child of several joints"),
        });
    }
    let roots: Vec<&str> = names.iter().copied().filter(|l| !child_count.contains_key(l)).collect();
    if roots.len() != 1 {
        return Err(Error::Structure {
            path: p(),
            message: format!("expected one root link, found {roots:?}"),
        });
    }
    let switches = match semantics {
        None => {
            // No semantics: every revolute joint with a range is a switch.
            joints
                .iter()
                .filter(|j| matches!(j.kind, JointKind::Revolute { lower, upper } if upper > lower))
                .map(|j| j.name.clone())
                .collect()
        }
        Some(entries) => {
            let sem_err =
                |message: String| Error::Semantics { path: path.with_file_name(SEMANTICS_FILE), message };
            let labelled: Vec<&str> =
                entries.iter().filter(|e| e[2] == "switch").map(|e| e[0].as_str()).collect();
            if labelled.is_empty() {
                return Err(sem_err("no link is labelled 'switch'".into()));
            }
            let mut switches = Vec::new();
            for link in labelled {
                if !names.contains(link) {
                    return Err(sem_err(format!("switch link '{link}' is not a link of the URDF")));
                }
                let Some(j) = joints.iter().find(|j| j.child == link) else {
                    return Err(sem_err(format!("switch link '{link}' has no joint (it is the root)")));
                };
                match j.kind {
                    JointKind::Revolute { lower, upper } if upper <= lower => {
                        return Err(Error::NoLimits { path: p(), joint: j.name.clone() })
                    }
                    JointKind::Revolute { .. } | JointKind::Continuous => switches.push(j.name.clone()),
                    JointKind::Prismatic { .. } => report.prismatic_switches.push(link.to_string()),
                    JointKind::Fixed => {
                        return Err(sem_err(format!(
                            "switch link '{link}' hangs on fixed joint '{}'",
                            j.name
                        )))
                    }
                }
            }
            if switches.is_empty() {
                return Err(sem_err(format!(
                    "every switch slides ({}): pull-out stems are not supported, and no switch turns",
                    report.prismatic_switches.join(", ")
                )));
            }
            switches
        }
    };
    if switches.is_empty() {
        return Err(Error::Structure {
            path: p(),
            message: "no revolute joint with a range to turn (and no semantics.txt naming the switches)"
                .into(),
        });
    }
    let obj = ArticulatedObject { name: name.to_string(), links, joints, switches, meshes };
    if obj.link_poses(|_| 0.0).len() != obj.links.len() {
        return Err(Error::Structure {
            path: p(),
            message: "some links are not connected to the root".into(),
        });
    }
    Ok(obj)
}

/// Round trip through the file form in memory: what the built-in suite does so that it runs on
/// exactly what `gsl env export` writes.
pub fn through_files(obj: &ArticulatedObject) -> Result<ArticulatedObject, Error> {
    let files: BTreeMap<String, String> = export_files(obj).into_iter().collect();
    let path = PathBuf::from(format!("<builtin>/{}/{URDF_FILE}", obj.name));
    parse(&obj.name, &files[URDF_FILE], files.get(SEMANTICS_FILE).map(String::as_str), &path, |f| {
        files.get(f).cloned().ok_or_else(|| Error::MeshRead("no such file".into()))
    })
}
