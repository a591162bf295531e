//! URDF as real files write it, read with quick-xml's streaming parser: the links (visual,
//! collision and inertial elements, each with its origin) and the joints, nothing else.
//!
//! Written here rather than taken from urdf-rs because PartNet-Mobility's files (ManiSkill2's
//! faucets among them) leave out `effort` and `velocity` on `<limit>`, which urdf-rs rejects, and
//! because urdf-rs's serde reader recurses into unknown elements, so a deeply nested file
//! overflows the stack. Unknown elements and attributes are skipped here without recursion;
//! what the format requires (a link's name, a joint's parent) is an error naming the element and
//! its line.

use crate::Error;
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// Deepest element nesting accepted (URDF needs five).
pub const MAX_DEPTH: usize = 64;

/// A pose as URDF writes it: translation, then roll-pitch-yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    Box { size: [f64; 3] },
    Cylinder { radius: f64, length: f64 },
    Sphere { radius: f64 },
    Capsule { radius: f64, length: f64 },
    Mesh { filename: String, scale: Option<[f64; 3]> },
}

/// A `<visual>` or `<collision>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    pub origin: Pose,
    pub geometry: Geometry,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Inertial {
    pub origin: Pose,
    pub mass: f64,
    /// ixx, ixy, ixz, iyy, iyz, izz.
    pub inertia: [f64; 6],
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Link {
    pub name: String,
    pub inertial: Option<Inertial>,
    pub visuals: Vec<Element>,
    pub collisions: Vec<Element>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

impl JointType {
    pub fn name(self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
            JointType::Floating => "floating",
            JointType::Planar => "planar",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointType,
    pub origin: Pose,
    pub parent: String,
    pub child: String,
    /// `<axis xyz>`; URDF's default is (1, 0, 0).
    pub axis: [f64; 3],
    /// `<limit lower upper>` (each 0 when left out, as the URDF spec says).
    pub limit: Option<(f64, f64)>,
    /// `<dynamics damping friction>` (each 0 when left out).
    pub dynamics: Option<(f64, f64)>,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Robot {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
}

/// What is being read: the element a child belongs to.
enum Open {
    Link(Link),
    Joint(Box<Joint>, usize),
}

/// Reads a URDF document.
pub fn read(text: &str) -> Result<Robot, Error> {
    let line_of = |pos: u64| {
        text.as_bytes()[..(pos as usize).min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
    };
    let mut reader = Reader::from_str(text);
    let mut robot = Robot::default();
    let mut seen_robot = false;
    // Element names from the root down to the current one.
    let mut path: Vec<String> = Vec::new();
    let mut open: Option<Open> = None;
    // The visual/collision/inertial being read, and where it goes.
    let mut element: Option<(bool, Pose, Option<Geometry>)> = None;
    let mut inertial: Option<Inertial> = None;
    loop {
        let pos = reader.buffer_position();
        let event = reader.read_event().map_err(|e| Error::Xml {
            line: line_of(reader.error_position()),
            message: format!("not well-formed XML: {e}"),
        })?;
        let err = |message: String| Error::Xml { line: line_of(pos), message };
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            Event::End(_) => (None, false),
            Event::Eof => {
                if let Some(unclosed) = path.last() {
                    return Err(err(format!("the file ends inside an unclosed <{unclosed}>")));
                }
                break;
            }
            _ => continue,
        };
        if let Some(e) = start {
            let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
            if path.len() >= MAX_DEPTH {
                return Err(err(format!("elements nested deeper than {MAX_DEPTH}")));
            }
            path.push(name);
            let at: Vec<&str> = path.iter().map(String::as_str).collect();
            let attrs = Attrs { e: &e, reader: &reader, line: line_of(pos) };
            match at.as_slice() {
                ["robot"] => {
                    if seen_robot {
                        return Err(err("more than one <robot>".into()));
                    }
                    seen_robot = true;
                    robot.name = attrs.get("name")?.unwrap_or_default();
                }
                [other] => return Err(err(format!("the document's root is <{other}>, not <robot>"))),
                ["robot", "link"] => {
                    open =
                        Some(Open::Link(Link { name: attrs.required("name", "link")?, ..Default::default() }))
                }
                ["robot", "link", kind @ ("visual" | "collision")] => {
                    element = Some((*kind == "visual", Pose::default(), None));
                }
                ["robot", "link", "visual" | "collision", "origin"] => {
                    if let Some((_, o, _)) = element.as_mut() {
                        *o = attrs.pose()?;
                    }
                }
                ["robot", "link", "visual" | "collision", "geometry", shape] => {
                    let g = match *shape {
                        "box" => Some(Geometry::Box { size: attrs.required_vec3("size", "box")? }),
                        "cylinder" => Some(Geometry::Cylinder {
                            radius: attrs.required_f64("radius", "cylinder")?,
                            length: attrs.required_f64("length", "cylinder")?,
                        }),
                        "sphere" => {
                            Some(Geometry::Sphere { radius: attrs.required_f64("radius", "sphere")? })
                        }
                        "capsule" => Some(Geometry::Capsule {
                            radius: attrs.required_f64("radius", "capsule")?,
                            length: attrs.required_f64("length", "capsule")?,
                        }),
                        "mesh" => Some(Geometry::Mesh {
                            filename: attrs.required("filename", "mesh")?,
                            scale: attrs.vec3("scale")?,
                        }),
                        _ => None,
                    };
                    if let (Some(g), Some((_, _, slot))) = (g, element.as_mut()) {
                        *slot = Some(g);
                    }
                }
                ["robot", "link", "inertial"] => inertial = Some(Inertial::default()),
                ["robot", "link", "inertial", field] => {
                    if let Some(i) = inertial.as_mut() {
                        match *field {
                            "origin" => i.origin = attrs.pose()?,
                            "mass" => {
                                i.mass = attrs.required_f64("value", "mass")?;
                                // Zero is a massless frame (URDFs have them); below zero is no body.
                                if !(i.mass.is_finite() && i.mass >= 0.0) {
                                    return Err(attrs.err(format!(
                                        "<mass value=\"{}\"> must be a finite number of kilograms, at least 0",
                                        i.mass
                                    )));
                                }
                            }
                            "inertia" => {
                                for (k, key) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"].iter().enumerate()
                                {
                                    i.inertia[k] = attrs.f64(key)?.unwrap_or(0.0);
                                }
                            }
                            _ => {}
                        }
                    }
                }
                ["robot", "joint"] => {
                    let name = attrs.required("name", "joint")?;
                    let kind = match attrs.required("type", "joint")?.as_str() {
                        "revolute" => JointType::Revolute,
                        "continuous" => JointType::Continuous,
                        "prismatic" => JointType::Prismatic,
                        "fixed" => JointType::Fixed,
                        "floating" => JointType::Floating,
                        "planar" => JointType::Planar,
                        other => {
                            return Err(err(format!(
                                "joint '{name}': unknown type '{other}' (revolute, continuous, prismatic, fixed, floating or planar)"
                            )))
                        }
                    };
                    let joint = Joint {
                        name,
                        kind,
                        origin: Pose::default(),
                        parent: String::new(),
                        child: String::new(),
                        axis: [1.0, 0.0, 0.0],
                        limit: None,
                        dynamics: None,
                    };
                    open = Some(Open::Joint(Box::new(joint), line_of(pos)));
                }
                ["robot", "joint", field] => {
                    if let Some(Open::Joint(j, _)) = open.as_mut() {
                        match *field {
                            "origin" => j.origin = attrs.pose()?,
                            "parent" => j.parent = attrs.required("link", "parent")?,
                            "child" => j.child = attrs.required("link", "child")?,
                            "axis" => j.axis = attrs.vec3("xyz")?.unwrap_or([1.0, 0.0, 0.0]),
                            "limit" => {
                                j.limit = Some((
                                    attrs.f64("lower")?.unwrap_or(0.0),
                                    attrs.f64("upper")?.unwrap_or(0.0),
                                ))
                            }
                            "dynamics" => {
                                j.dynamics = Some((
                                    attrs.f64("damping")?.unwrap_or(0.0),
                                    attrs.f64("friction")?.unwrap_or(0.0),
                                ))
                            }
                            _ => {}
                        }
                    }
                }
                _ => {}
            }
            if !empty {
                continue;
            }
        }
        // The end of the element on top of the path (or of an empty element just opened).
        let Some(closed) = path.pop() else {
            return Err(err("a closing tag with nothing open".into()));
        };
        match (path.len(), closed.as_str()) {
            (1, "link") => {
                if let Some(Open::Link(l)) = open.take() {
                    robot.links.push(l);
                }
            }
            (1, "joint") => {
                if let Some(Open::Joint(j, line)) = open.take() {
                    for (what, v) in [("parent", &j.parent), ("child", &j.child)] {
                        if v.is_empty() {
                            return Err(Error::Xml {
                                line,
                                message: format!("joint '{}' has no <{what} link=...>", j.name),
                            });
                        }
                    }
                    robot.joints.push(*j);
                }
            }
            (2, kind @ ("visual" | "collision")) => {
                if let (Some((visual, origin, geometry)), Some(Open::Link(l))) =
                    (element.take(), open.as_mut())
                {
                    let Some(geometry) = geometry else {
                        return Err(err(format!("link '{}': a <{kind}> without a known <geometry>", l.name)));
                    };
                    let list = if visual { &mut l.visuals } else { &mut l.collisions };
                    list.push(Element { origin, geometry });
                }
            }
            (2, "inertial") => {
                if let Some(Open::Link(l)) = open.as_mut() {
                    l.inertial = inertial.take();
                }
            }
            _ => {}
        }
    }
    if !seen_robot {
        return Err(Error::Xml { line: 1, message: "no <robot> element".into() });
    }
    Ok(robot)
}

/// The attributes of one element, read with its line for errors.
struct Attrs<'a, 'r> {
    e: &'a BytesStart<'r>,
    reader: &'a Reader<&'r [u8]>,
    line: usize,
}

impl Attrs<'_, '_> {
    fn err(&self, message: String) -> Error {
        Error::Xml { line: self.line, message }
    }
    fn get(&self, key: &str) -> Result<Option<String>, Error> {
        for a in self.e.attributes() {
            let a = a.map_err(|e| self.err(format!("bad attribute: {e}")))?;
            if a.key.local_name().as_ref() == key.as_bytes() {
                let v = a
                    .decode_and_unescape_value(self.reader.decoder())
                    .map_err(|e| self.err(format!("attribute '{key}': {e}")))?;
                return Ok(Some(v.into_owned()));
            }
        }
        Ok(None)
    }
    fn required(&self, key: &str, element: &str) -> Result<String, Error> {
        self.get(key)?.ok_or_else(|| self.err(format!("<{element}> needs a '{key}' attribute")))
    }
    fn numbers(&self, key: &str) -> Result<Option<Vec<f64>>, Error> {
        let Some(v) = self.get(key)? else { return Ok(None) };
        v.split_whitespace()
            .map(|s| match s.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(self.err(format!("attribute {key}=\"{v}\": '{s}' is not a finite number"))),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
    fn f64(&self, key: &str) -> Result<Option<f64>, Error> {
        match self.numbers(key)? {
            None => Ok(None),
            Some(v) if v.len() == 1 => Ok(Some(v[0])),
            Some(v) => Err(self.err(format!("attribute '{key}' has {} numbers, expected 1", v.len()))),
        }
    }
    fn required_f64(&self, key: &str, element: &str) -> Result<f64, Error> {
        self.f64(key)?.ok_or_else(|| self.err(format!("<{element}> needs a '{key}' attribute")))
    }
    fn vec3(&self, key: &str) -> Result<Option<[f64; 3]>, Error> {
        match self.numbers(key)? {
            None => Ok(None),
            Some(v) if v.len() == 3 => Ok(Some([v[0], v[1], v[2]])),
            Some(v) => Err(self.err(format!("attribute '{key}' has {} numbers, expected 3", v.len()))),
        }
    }
    fn required_vec3(&self, key: &str, element: &str) -> Result<[f64; 3], Error> {
        self.vec3(key)?.ok_or_else(|| self.err(format!("<{element}> needs a '{key}' attribute")))
    }
    fn pose(&self) -> Result<Pose, Error> {
        Ok(Pose { xyz: self.vec3("xyz")?.unwrap_or_default(), rpy: self.vec3("rpy")?.unwrap_or_default() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error's line and message, which must be the XML reader's.
    #[derive(Debug)]
    struct Xml {
        line: usize,
        message: String,
    }

    impl std::fmt::Display for Xml {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "line {}: {}", self.line, self.message)
        }
    }

    fn xml(e: Error) -> Xml {
        match e {
            Error::Xml { line, message } => Xml { line, message },
            other => panic!("not an XML error: {other}"),
        }
    }

    #[test]
    fn reads_partnet_mobility_style_joints() {
        let text = r#"<?xml version="1.0" ?>
<robot name="5004">
  <link name="base"/>
  <link name="link_0">
    <visual name="handle-1">
      <origin xyz="0.1 0 0"/>
      <geometry><mesh filename="textured_objs/original-1.obj"/></geometry>
      <material name="m"><color rgba="1 1 1 1"/></material>
    </visual>
    <visual><geometry><mesh filename="textured_objs/original-2.obj"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 1.57 0"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
    <unknown><deeper><still/></deeper></unknown>
  </link>
  <joint name="joint_0" type="revolute">
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <child link="link_0"/>
    <parent link="base"/>
    <limit lower="-1.5" upper="0.25"/>
  </joint>
  <joint name="joint_1" type="continuous">
    <parent link="base"/><child link="link_0"/>
  </joint>
</robot>"#;
        let r = read(text).unwrap();
        assert_eq!(r.name, "5004");
        assert_eq!(r.links.len(), 2);
        assert_eq!(r.links[1].visuals.len(), 2);
        assert_eq!(r.links[1].visuals[0].origin.xyz, [0.1, 0.0, 0.0]);
        assert_eq!(r.links[1].collisions[0].geometry, Geometry::Box { size: [0.1, 0.2, 0.3] });
        assert_eq!(r.joints[0].limit, Some((-1.5, 0.25)));
        assert_eq!(r.joints[0].axis, [0.0, 1.0, 0.0]);
        assert_eq!(r.joints[1].kind, JointType::Continuous);
        assert_eq!(r.joints[1].axis, [1.0, 0.0, 0.0]);
        assert_eq!(r.joints[1].limit, None);
    }

    #[test]
    fn errors_name_the_element_and_line() {
        let e = read("<robot>\n<link/>\n</robot>").map_err(xml).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains("'name'"), "{e}");
        let e = read("<robot><link name=\"a\"><visual><origin xyz=\"nan 0 0\"/></visual></link></robot>")
            .map_err(xml)
            .unwrap_err();
        assert!(e.message.contains("not a finite number"), "{e}");
        let e = read("<robot>\n<joint name=\"j\" type=\"revolute\">\n<parent link=\"a\"/>\n</joint></robot>")
            .map_err(xml)
            .unwrap_err();
        assert!(e.message.contains("no <child"), "{e}");
        assert_eq!(e.line, 2);
        let e = read("<robot><joint name=\"j\" type=\"hinge\"/></robot>").map_err(xml).unwrap_err();
        assert!(e.message.contains("unknown type 'hinge'"), "{e}");
        assert!(read("<notrobot/>").is_err());
        let e = read("<robot><link name=\"a\">").map_err(xml).unwrap_err();
        assert!(e.message.contains("unclosed <link>"), "{e}");
        let e = read("<robot><link name=\"a\"><inertial><mass value=\"-2\"/></inertial></link></robot>")
            .map_err(xml)
            .unwrap_err();
        assert!(e.message.contains("mass") && e.message.contains("-2"), "{e}");
        assert!(
            read("<robot><link name=\"a\"><inertial><mass value=\"0\"/></inertial></link></robot>").is_ok()
        );
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let depth = 30_000;
        let text = format!("<robot>{}{}</robot>", "<x>".repeat(depth), "</x>".repeat(depth));
        let e = read(&text).map_err(xml).unwrap_err();
        assert!(e.message.contains("nested deeper"), "{e}");
    }
}
