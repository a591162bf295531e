//! The procedural TurnFaucet suite: five families of faucets with continuous shape parameters,
//! generated deterministically from a seed.
//!
//! Frame: z up, the faucet's front (where the user and the end-effector are) towards −y, the
//! origin on the floor under the base. Every switch starts at its lower limit, 0, and is turned
//! towards its upper limit; which way that is physically depends on the sign of its axis.

use super::spec::{ArticulatedObject, Geometry, Joint, JointKind, Link, Origin, Shape};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Rotation, Vector};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f32::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// One lever or knob on top of a column with a fixed spout.
    Lever,
    /// One switch, with a spout that swivels on its own (non-target) hinge.
    RotatingSpout,
    /// Two knobs either side of an arched spout (hot and cold, turning opposite ways).
    TwoKnob,
    /// A plate on the wall, the switch turning about a horizontal axis out of the wall.
    WallMounted,
    /// A tall gooseneck spout with the knob built into its column.
    CurvedSpout,
}

impl Family {
    pub const ALL: [Family; 5] =
        [Family::Lever, Family::RotatingSpout, Family::TwoKnob, Family::WallMounted, Family::CurvedSpout];
    pub fn name(self) -> &'static str {
        match self {
            Family::Lever => "lever",
            Family::RotatingSpout => "rotating-spout",
            Family::TwoKnob => "two-knob",
            Family::WallMounted => "wall-mounted",
            Family::CurvedSpout => "curved-spout",
        }
    }
    /// Share of the suite, after the real 60 (ManiSkill2's TurnFaucet train set): 39 with one
    /// switch (23 fixed spout, 13 rotating, 3 stem) and 21 with two.
    fn weight(self) -> u32 {
        match self {
            Family::Lever => 16,
            Family::RotatingSpout => 13,
            Family::TwoKnob => 21,
            Family::WallMounted => 5,
            Family::CurvedSpout => 5,
        }
    }
}

/// What the generator decided for one faucet: recorded for `gsl env info` and for analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaucetInfo {
    pub id: String,
    pub family: Family,
    pub num_handles: usize,
    /// Largest extent of the model, metres (version 1: 0.145–0.265; version 2: 0.30).
    pub size: f32,
    /// Shape and joint parameters, in metres and radians, before the final scaling to `size`
    /// for lengths (the scale factor is `scale`).
    pub params: BTreeMap<String, f32>,
}

pub const DEFAULT_SUITE_SEED: u64 = 0;
pub const DEFAULT_SUITE_SIZE: usize = 60;
/// Largest generated suite (each faucet costs memory and a collision plan).
pub const MAX_SUITE_SIZE: usize = 10_000;

pub fn faucet_id(index: usize) -> String {
    format!("faucet-{index:04}")
}

/// The family of every faucet of a suite: each family's share by largest remainder, in an order
/// shuffled by the seed.
pub fn suite_families(count: usize, seed: u64) -> Vec<Family> {
    use rand::seq::SliceRandom;
    let total: u32 = Family::ALL.iter().map(|f| f.weight()).sum();
    let mut quota: Vec<(Family, usize, f64)> = Family::ALL
        .iter()
        .map(|&f| {
            let exact = count as f64 * f.weight() as f64 / total as f64;
            (f, exact.floor() as usize, exact - exact.floor())
        })
        .collect();
    let mut left = count - quota.iter().map(|q| q.1).sum::<usize>();
    let mut by_rem: Vec<usize> = (0..quota.len()).collect();
    by_rem.sort_by(|&a, &b| quota[b].2.total_cmp(&quota[a].2).then(a.cmp(&b)));
    for &i in by_rem.iter().cycle() {
        if left == 0 {
            break;
        }
        quota[i].1 += 1;
        left -= 1;
    }
    let mut out: Vec<Family> = quota.iter().flat_map(|&(f, n, _)| std::iter::repeat_n(f, n)).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    out.shuffle(&mut rng);
    out
}

/// Which procedural suite (`docs/suite-v2.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "u32", into = "u32")]
pub enum SuiteVersion {
    /// The first suite: faucets of 0.145–0.265 m, generated without a solvability check.
    V1,
    /// ManiSkill2's real size (0.30 m largest side) and only faucets the plain scripted
    /// expert turns (`curated::V2_CANDIDATES`).
    V2,
}

impl SuiteVersion {
    pub fn number(self) -> u32 {
        match self {
            SuiteVersion::V1 => 1,
            SuiteVersion::V2 => 2,
        }
    }
}

impl TryFrom<u32> for SuiteVersion {
    type Error = crate::Error;
    fn try_from(n: u32) -> Result<Self, Self::Error> {
        match n {
            1 => Ok(SuiteVersion::V1),
            2 => Ok(SuiteVersion::V2),
            _ => Err(crate::Error::UnknownVersion(n)),
        }
    }
}

impl From<SuiteVersion> for u32 {
    fn from(v: SuiteVersion) -> u32 {
        v.number()
    }
}

/// Version 2's largest side of a faucet's bounding box: ManiSkill2's (`bbox × scale` in its
/// `info_faucet_train.json` is 0.300 m for 59 of its 60 faucets).
pub const V2_SIZE: f32 = 0.30;
/// The suite seed and size version 2 was curated for; smaller suites are its first faucets.
pub const V2_SEED: u64 = 0;
pub const V2_COUNT: usize = super::curated::V2_CANDIDATES.len();

/// Generates faucet `index` of the version-1 suite with this seed.
pub fn generate(index: usize, count: usize, seed: u64) -> (FaucetInfo, ArticulatedObject) {
    let family = suite_families(count, seed)[index];
    draw(index, family, seed, 0, None)
}

/// Faucet `index` of version 2: the candidate the curation took for it.
pub fn generate_v2(index: usize) -> (FaucetInfo, ArticulatedObject) {
    generate_v2_candidate(index, super::curated::V2_CANDIDATES[index])
}

/// Candidate `candidate` for index `index` of version 2 (what the curation tries in turn):
/// version 1's family for the index, drawn from stream `candidate · 2^32 + 1 + index` (so
/// candidate 0 is version 1's draw), scaled to [`V2_SIZE`].
pub fn generate_v2_candidate(index: usize, candidate: u32) -> (FaucetInfo, ArticulatedObject) {
    let family = suite_families(V2_COUNT, V2_SEED)[index];
    draw(index, family, V2_SEED, candidate, Some(V2_SIZE))
}

/// One faucet of `family`, from the random stream of (`index`, `candidate`); scaled to
/// `size` (largest side) when given, else by version 1's rule.
fn draw(
    index: usize,
    family: Family,
    seed: u64,
    candidate: u32,
    size: Option<f32>,
) -> (FaucetInfo, ArticulatedObject) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((candidate as u64) << 32) + 1 + index as u64);
    let mut b =
        Builder { rng, params: BTreeMap::new(), links: Vec::new(), joints: Vec::new(), switches: Vec::new() };
    match family {
        Family::Lever => b.lever(),
        Family::RotatingSpout => b.rotating_spout(),
        Family::TwoKnob => b.two_knob(),
        Family::WallMounted => b.wall_mounted(),
        Family::CurvedSpout => b.curved_spout(),
    }
    let scale_draw = b.uniform("scale_draw", 0.85, 1.2);
    let mut obj = ArticulatedObject {
        name: faucet_id(index),
        links: b.links,
        joints: b.joints,
        switches: b.switches,
        meshes: BTreeMap::new(),
    };
    let extent = rest_extent(&obj);
    let scale = match size {
        Some(size) => size / extent,
        // Version 1: a modest factor (handles must stay big enough for a fingertip), then into
        // 0.145–0.265 m.
        None => (extent * scale_draw).clamp(0.145, 0.265) / extent,
    };
    let size = extent * scale;
    scale_object(&mut obj, scale);
    let mut params = b.params;
    params.insert("scale".into(), scale);
    if candidate > 0 {
        params.insert("candidate".into(), candidate as f32);
    }
    let info = FaucetInfo { id: faucet_id(index), family, num_handles: obj.switches.len(), size, params };
    (info, obj)
}

/// Largest side of the bounding box of all visual shapes at rest.
pub fn rest_extent(obj: &ArticulatedObject) -> f32 {
    let (lo, hi) = super::bounds(obj);
    (hi - lo).max_element()
}

fn scale_object(obj: &mut ArticulatedObject, s: f32) {
    obj.scale_geometry(s);
    for j in &mut obj.joints {
        // Friction torques scale with the lever arm.
        j.friction *= s;
        j.damping *= s;
    }
}

/// The kinds of handle a switch can have.
#[derive(Debug, Clone, Copy)]
enum Handle {
    /// A bar of `length` from the axis, `height` along the axis, `thickness` across.
    Lever { length: f32, height: f32, thickness: f32 },
    /// A round knob with one or two fins through it (a fin gives a finger something to push).
    Knob { radius: f32, height: f32, fin_reach: f32, cross: bool },
}

struct Builder {
    rng: ChaCha8Rng,
    params: BTreeMap<String, f32>,
    links: Vec<Link>,
    joints: Vec<Joint>,
    switches: Vec<String>,
}

fn v(x: f32, y: f32, z: f32) -> Vector {
    Vector::new(x, y, z)
}

fn box_shape(center: Vector, size: [f32; 3], rot: Rotation) -> Shape {
    Shape { origin: Origin::from_rotation(center.to_array(), rot), geometry: Geometry::Box { size } }
}

fn cylinder_between(a: Vector, b: Vector, radius: f32) -> Shape {
    let mid = (a + b) / 2.0;
    Shape {
        origin: Origin::z_towards(mid.to_array(), b - a),
        geometry: Geometry::Cylinder { radius, length: (b - a).length() },
    }
}

/// Rotation whose columns are the given orthonormal axes.
fn frame(x: Vector, y: Vector, z: Vector) -> Rotation {
    Rotation::from_mat3(&rapier3d::glamx::Mat3::from_cols(x, y, z))
}

impl Builder {
    fn uniform(&mut self, name: &str, lo: f32, hi: f32) -> f32 {
        let x = self.rng.random_range(lo..hi);
        self.params.insert(name.into(), x);
        x
    }
    fn coin(&mut self, name: &str, p: f64) -> bool {
        let x = self.rng.random_bool(p);
        self.params.insert(name.into(), if x { 1.0 } else { 0.0 });
        x
    }
    fn sign(&mut self, name: &str) -> f32 {
        let s = if self.coin(name, 0.5) { 1.0 } else { -1.0 };
        self.params.insert(name.into(), s); // record ±1, not the coin's 1/0
        s
    }

    fn body_link(&mut self, name: &str, shapes: Vec<Shape>) {
        self.links.push(Link { name: name.into(), collision: shapes.clone(), visual: shapes });
    }

    fn random_handle(&mut self, prefix: &str, lever_prob: f64) -> Handle {
        if self.coin(&format!("{prefix}lever"), lever_prob) {
            Handle::Lever {
                length: self.uniform(&format!("{prefix}lever_length"), 0.045, 0.09),
                height: self.uniform(&format!("{prefix}lever_height"), 0.024, 0.034),
                thickness: self.uniform(&format!("{prefix}lever_thickness"), 0.008, 0.014),
            }
        } else {
            Handle::Knob {
                radius: self.uniform(&format!("{prefix}knob_radius"), 0.012, 0.02),
                height: self.uniform(&format!("{prefix}knob_height"), 0.026, 0.04),
                fin_reach: self.uniform(&format!("{prefix}knob_fin_reach"), 0.028, 0.045),
                cross: self.coin(&format!("{prefix}knob_cross"), 0.0),
            }
        }
    }

    /// Adds a switch link on a revolute joint. `at`: the joint point on the parent's surface
    /// (parent frame); `out`: unit direction the handle sticks out along; `axis_sign` picks the
    /// physical turning direction; `arm`: where the lever/fin points at angle 0 (⟂ `out`).
    #[allow(clippy::too_many_arguments)]
    fn switch(
        &mut self,
        name: &str,
        parent: &str,
        at: Vector,
        out: Vector,
        arm: Vector,
        handle: Handle,
        axis_sign: f32,
        range: f32,
    ) {
        let arm = (arm - out * arm.dot(out)).normalize();
        let side = out.cross(arm);
        let rot = frame(arm, side, out);
        let mut shapes = Vec::new();
        match handle {
            Handle::Lever { length, height, thickness } => {
                let hub_r = (thickness * 0.9).max(0.008);
                shapes.push(cylinder_between(Vector::ZERO, out * height, hub_r));
                shapes.push(box_shape(
                    arm * (length / 2.0) + out * (height / 2.0),
                    [length, thickness, height],
                    rot,
                ));
            }
            Handle::Knob { radius, height, fin_reach, cross } => {
                shapes.push(cylinder_between(Vector::ZERO, out * height, radius));
                let fin = [2.0 * fin_reach, 0.008, height];
                shapes.push(box_shape(out * (height / 2.0), fin, rot));
                if cross {
                    shapes.push(box_shape(out * (height / 2.0), fin, frame(side, -arm, out)));
                }
            }
        }
        self.links.push(Link { name: name.into(), collision: shapes.clone(), visual: shapes });
        let friction = self.uniform(&format!("{name}_friction"), 0.01, 0.05);
        let damping = self.uniform(&format!("{name}_damping"), 0.002, 0.01);
        self.params.insert(format!("{name}_range"), range);
        self.params.insert(format!("{name}_axis_sign"), axis_sign);
        self.joints.push(Joint {
            name: format!("{name}_joint"),
            kind: JointKind::Revolute { lower: 0.0, upper: range },
            parent: parent.into(),
            child: name.into(),
            origin: Origin::at(at.to_array()),
            axis: (out * axis_sign).to_array(),
            damping,
            friction,
        });
        self.switches.push(format!("{name}_joint"));
    }

    fn plate_and_column(&mut self, column_height: f32, column_radius: f32) -> Vec<Shape> {
        let (w, d, t) =
            (self.uniform("base_width", 0.05, 0.08), self.uniform("base_depth", 0.04, 0.06), 0.01);
        vec![
            box_shape(v(0.0, 0.0, t / 2.0), [w, d, t], Rotation::IDENTITY),
            cylinder_between(v(0.0, 0.0, t), v(0.0, 0.0, t + column_height), column_radius),
        ]
    }

    fn straight_spout(&mut self, from: Vector, radius: f32) -> Vec<Shape> {
        let len = self.uniform("spout_length", 0.06, 0.12);
        let drop = self.uniform("spout_drop", 0.0, 0.03);
        let end = from + v(0.0, -len, -drop);
        vec![
            cylinder_between(from, end, radius),
            cylinder_between(end, end - v(0.0, 0.0, 0.02), radius * 0.9),
        ]
    }

    fn lever(&mut self) {
        let h = self.uniform("column_height", 0.10, 0.16);
        let r = self.uniform("column_radius", 0.015, 0.022);
        let mut body = self.plate_and_column(h, r);
        let sr = self.uniform("spout_radius", 0.008, 0.012);
        let frac = self.uniform("spout_height_frac", 0.55, 0.8);
        body.extend(self.straight_spout(v(0.0, 0.0, 0.01 + h * frac), sr));
        self.body_link("base", body);
        let top = v(0.0, 0.0, 0.01 + h);
        let handle = self.random_handle("", 0.7);
        let sign = self.sign("axis_sign");
        if matches!(handle, Handle::Lever { .. }) && self.coin("lift_lever", 0.3) {
            // A lift lever: hinge across the top, the bar pointing back, lifted up (about +x,
            // whichever side its hub sticks out of).
            let range = self.uniform("range", 0.3 * PI, 0.45 * PI);
            let out = v(sign, 0.0, 0.0);
            self.switch(
                "switch",
                "base",
                top + v(0.0, 0.0, 0.012),
                out,
                v(0.0, 1.0, 0.0),
                handle,
                sign,
                range,
            );
        } else {
            let phi = self.uniform("arm_angle", -PI, PI);
            let range = self.uniform("range", 0.4 * PI, 0.9 * PI);
            let arm = v(phi.cos(), phi.sin(), 0.0);
            self.switch("switch", "base", top, v(0.0, 0.0, 1.0), arm, handle, sign, range);
        }
    }

    fn rotating_spout(&mut self) {
        let h = self.uniform("column_height", 0.11, 0.17);
        let r = self.uniform("column_radius", 0.016, 0.024);
        let body = self.plate_and_column(h, r);
        self.body_link("base", body);
        // The swivelling spout: its own link on a stiff vertical hinge, not a switch.
        let sr = self.uniform("spout_radius", 0.008, 0.012);
        let zs = 0.01 + h * self.uniform("spout_height_frac", 0.5, 0.75);
        let spout = {
            let mut s = vec![cylinder_between(v(0.0, 0.0, -0.012), v(0.0, 0.0, 0.012), r * 1.15)];
            s.extend(self.straight_spout(Vector::ZERO, sr));
            s
        };
        self.body_link("spout", spout);
        let swing = self.uniform("spout_swing", 0.4, 0.9);
        self.joints.push(Joint {
            name: "spout_joint".into(),
            kind: JointKind::Revolute { lower: -swing, upper: swing },
            parent: "base".into(),
            child: "spout".into(),
            origin: Origin::at([0.0, 0.0, zs]),
            axis: [0.0, 0.0, 1.0],
            damping: 0.02,
            friction: 0.2,
        });
        let handle = self.random_handle("", 0.5);
        let sign = self.sign("axis_sign");
        if self.coin("side_mounted", 0.5) {
            // On the left or right flank of the column, clear of the spout in front.
            let beta =
                if self.coin("mount_left", 0.5) { PI } else { 0.0 } + self.uniform("mount_angle", -0.5, 0.5);
            let out = v(beta.cos(), beta.sin(), 0.0);
            let zk = 0.01 + h * self.uniform("mount_height_frac", 0.8, 0.95);
            let phi = self.uniform("arm_angle", -PI, PI);
            let up = v(0.0, 0.0, 1.0);
            let arm = Rotation::from_axis_angle(out, phi) * up;
            let range = self.uniform("range", 0.4 * PI, 0.8 * PI);
            self.switch("switch", "base", out * r + v(0.0, 0.0, zk), out, arm, handle, sign, range);
        } else {
            let phi = self.uniform("arm_angle", -PI, PI);
            let range = self.uniform("range", 0.4 * PI, 0.9 * PI);
            self.switch(
                "switch",
                "base",
                v(0.0, 0.0, 0.01 + h),
                v(0.0, 0.0, 1.0),
                v(phi.cos(), phi.sin(), 0.0),
                handle,
                sign,
                range,
            );
        }
    }

    fn arc(&mut self, start: Vector, radius: f32, sweep: f32, segments: usize, thickness: f32) -> Vec<Shape> {
        // Rises from `start`, curving over towards −y: centre of curvature in front of it.
        let centre = start + v(0.0, -radius, 0.0);
        let point = |t: f32| centre + v(0.0, radius * t.cos(), radius * t.sin());
        (0..segments)
            .map(|i| {
                let (a, b) = (sweep * i as f32 / segments as f32, sweep * (i + 1) as f32 / segments as f32);
                cylinder_between(point(a), point(b), thickness)
            })
            .collect()
    }

    fn two_knob(&mut self) {
        let w = self.uniform("base_width", 0.17, 0.22);
        let t = 0.012;
        let mut body = vec![box_shape(v(0.0, 0.0, t / 2.0), [w, 0.06, t], Rotation::IDENTITY)];
        let riser = self.uniform("riser_height", 0.03, 0.08);
        let sr = self.uniform("spout_radius", 0.009, 0.013);
        body.push(cylinder_between(v(0.0, 0.0, t), v(0.0, 0.0, t + riser), sr * 1.3));
        let rho = self.uniform("arch_radius", 0.04, 0.07);
        let sweep = self.uniform("arch_sweep", 0.7 * PI, 0.9 * PI);
        body.extend(self.arc(v(0.0, 0.0, t + riser), rho, sweep, 7, sr));
        let spacing = self.uniform("knob_spacing", 0.075, 0.095).min(w / 2.0 - 0.015);
        let post_h = self.uniform("post_height", 0.015, 0.04);
        let post_r = self.uniform("post_radius", 0.012, 0.018);
        for x in [-spacing, spacing] {
            body.push(cylinder_between(v(x, 0.0, t), v(x, 0.0, t + post_h), post_r));
        }
        self.body_link("base", body);
        let handle = self.random_handle("", 0.4);
        let sign = self.sign("axis_sign");
        // Arms point away from the arch in the middle (the right one mirrors the left).
        let phi = self.uniform("arm_angle", 0.6 * PI, 1.4 * PI);
        let range = self.uniform("range", 0.4 * PI, 0.8 * PI);
        let up = v(0.0, 0.0, 1.0);
        // Mirror images: the right-hand knob turns the other way, its arm mirrored in x.
        self.switch(
            "switch_left",
            "base",
            v(-spacing, 0.0, t + post_h),
            up,
            v(phi.cos(), phi.sin(), 0.0),
            handle,
            sign,
            range,
        );
        self.switch(
            "switch_right",
            "base",
            v(spacing, 0.0, t + post_h),
            up,
            v(-phi.cos(), phi.sin(), 0.0),
            handle,
            -sign,
            range,
        );
    }

    fn wall_mounted(&mut self) {
        let handle = self.random_handle("", 0.6);
        let reach = match handle {
            Handle::Lever { length, .. } => length,
            Handle::Knob { fin_reach, radius, .. } => fin_reach.max(radius),
        };
        let w = self.uniform("plate_width", 0.12, 0.2);
        let thick = 0.012;
        // The switch sits high enough that its whole sweep clears the spout below it: a real
        // handle could not turn through the spout, and neither can the fingertip behind it.
        let sr = self.uniform("spout_radius", 0.009, 0.013);
        let z_spout = self.uniform("spout_height", 0.05, 0.09);
        let zk = z_spout + sr + reach + self.uniform("switch_clearance", 0.035, 0.06);
        let (lo, hi) = (z_spout - 0.03, zk + 0.03);
        // The wall plate lies in the xz plane with its front face at y = -thick.
        let mut body =
            vec![box_shape(v(0.0, -thick / 2.0, (lo + hi) / 2.0), [w, thick, hi - lo], Rotation::IDENTITY)];
        body.extend(self.straight_spout(v(0.0, -thick, z_spout), sr));
        self.body_link("base", body);
        let sign = self.sign("axis_sign");
        let xk = self.uniform("switch_x", -0.3, 0.3) * w;
        let phi = self.uniform("arm_angle", -PI, PI);
        let range = self.uniform("range", 0.4 * PI, 0.85 * PI);
        let out = v(0.0, -1.0, 0.0);
        self.switch(
            "switch",
            "base",
            v(xk, -thick, zk),
            out,
            v(phi.cos(), 0.0, phi.sin()),
            handle,
            sign,
            range,
        );
    }

    fn curved_spout(&mut self) {
        let h = self.uniform("column_height", 0.14, 0.22);
        let r = self.uniform("column_radius", 0.01, 0.014);
        let mut body = self.plate_and_column(h, r);
        let rho = self.uniform("neck_radius", 0.04, 0.07);
        let sweep = self.uniform("neck_sweep", 0.8 * PI, 1.0 * PI);
        let thin = self.uniform("neck_thickness", 0.006, 0.009);
        body.extend(self.arc(v(0.0, 0.0, 0.01 + h), rho, sweep, 8, thin));
        self.body_link("base", body);
        // The knob sits in the column itself, sticking out sideways, a short fin to turn it by.
        let side = self.sign("knob_side");
        let beta = self.uniform("knob_direction", -0.6, 0.6);
        let out = Rotation::from_rotation_z(beta) * v(side, 0.0, 0.0);
        let zk = 0.01 + h * self.uniform("knob_height_frac", 0.45, 0.85);
        let handle = Handle::Knob {
            radius: self.uniform("knob_radius", 0.011, 0.016),
            height: self.uniform("knob_height", 0.024, 0.034),
            fin_reach: self.uniform("knob_fin_reach", 0.025, 0.04),
            cross: false,
        };
        let sign = self.sign("axis_sign");
        let phi = self.uniform("arm_angle", -PI, PI);
        let arm = Rotation::from_axis_angle(out, phi) * v(0.0, 0.0, 1.0);
        let range = self.uniform("range", 0.4 * PI, 0.8 * PI);
        self.switch("switch", "base", out * r + v(0.0, 0.0, zk), out, arm, handle, sign, range);
    }
}
