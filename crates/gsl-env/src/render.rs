//! Pictures of a TurnFaucet scene without a GPU or a display: a z-buffered, flat-shaded
//! triangle rasteriser over the faucet's surface meshes (the target handle highlighted), the
//! Panda's link meshes (or the fingertip) and a checkered ground, seen by a perspective camera.
//!
//! Our own rather than a crate's: what is needed is triangle fill with a depth test and one
//! light (about a hundred lines of edge functions), and owning the projection lets a test check
//! pixels against hand-computed points. The caller encodes frames (PNG, GIF).

use crate::faucet::task::TurnFaucet;
use crate::geometry::TriMesh;
use nalgebra::{Isometry3, Point3, Vector3};

/// A perspective camera: `eye` looking at `target`, z up, vertical field of view in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    pub fov_y: f32,
}

impl Camera {
    /// ManiSkill2's render camera for TurnFaucet: the whole robot and faucet.
    pub const OVERVIEW: Camera = Camera { eye: [-1.3, 0.6, 0.6], target: [0.0, 0.0, 0.4], fov_y: 1.0 };

    /// Close to the faucet, in front of it (`front`: the horizontal direction its front faces,
    /// where the agent comes from), a little to the side and above.
    pub fn closeup(focus: [f32; 3], front: [f32; 2]) -> Camera {
        let side = [front[1], -front[0]];
        let target = [focus[0], focus[1], focus[2] + 0.06];
        let eye = [
            focus[0] + 0.55 * front[0] + 0.35 * side[0],
            focus[1] + 0.55 * front[1] + 0.35 * side[1],
            focus[2] + 0.4,
        ];
        Camera { eye, target, fov_y: 0.9 }
    }

    /// The faucet with the robot beside it: from the robot's left, a little above the faucet.
    pub fn scene(focus: [f32; 3]) -> Camera {
        Camera {
            eye: [focus[0] + 0.15, focus[1] + 1.35, 0.75],
            target: [focus[0] - 0.3, focus[1], 0.28],
            fov_y: 0.85,
        }
    }

    /// Pixel coordinates (x right, y down) and camera depth of a world point, if in front.
    pub fn project(&self, width: usize, height: usize, p: [f32; 3]) -> Option<(f32, f32, f32)> {
        let view = self.view();
        let c = view * Point3::new(p[0], p[1], p[2]);
        // Camera looks along −z in its frame.
        let depth = -c.z;
        if depth < NEAR {
            return None;
        }
        let f = 0.5 * height as f32 / (0.5 * self.fov_y).tan();
        Some((0.5 * width as f32 + f * c.x / depth, 0.5 * height as f32 - f * c.y / depth, depth))
    }

    fn view(&self) -> Isometry3<f32> {
        let eye = Point3::from(self.eye);
        let target = Point3::from(self.target);
        Isometry3::look_at_rh(&eye, &target, &Vector3::z())
    }
}

const NEAR: f32 = 0.02;

/// An RGB image, rows top to bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Frame {
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// Colours of the scene's parts.
pub const SKY: [u8; 3] = [236, 240, 245];
pub const FAUCET: [f32; 3] = [0.62, 0.64, 0.68];
pub const TARGET: [f32; 3] = [0.95, 0.45, 0.1];
pub const ROBOT: [f32; 3] = [0.93, 0.93, 0.9];
pub const FINGERS: [f32; 3] = [0.3, 0.3, 0.32];
const GROUND: [[f32; 3]; 2] = [[0.78, 0.76, 0.72], [0.7, 0.68, 0.64]];

/// A triangle in world coordinates with its colour.
pub struct Triangle {
    pub v: [[f32; 3]; 3],
    pub color: [f32; 3],
}

fn push_mesh(out: &mut Vec<Triangle>, mesh: &TriMesh, pose: &Isometry3<f32>, color: [f32; 3]) {
    let w: Vec<[f32; 3]> =
        mesh.vertices.iter().map(|v| (pose * Point3::new(v[0], v[1], v[2])).coords.into()).collect();
    for t in &mesh.triangles {
        let get = |i: u32| w.get(i as usize).copied();
        if let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) {
            out.push(Triangle { v: [a, b, c], color });
        }
    }
}

fn iso_f32(p: &rapier3d::math::Pose) -> Isometry3<f32> {
    let t = p.translation;
    let r = p.rotation;
    Isometry3::from_parts(
        nalgebra::Translation3::new(t.x, t.y, t.z),
        nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// The scene's triangles now: ground, faucet (target handle highlighted), robot.
pub fn scene_triangles(env: &TurnFaucet) -> Vec<Triangle> {
    let mut out = Vec::new();
    // A checkered ground, 1.6 m square around the robot and the faucet, in 10 cm tiles.
    let tile = 0.1;
    for i in -12..4 {
        for j in -8..8 {
            let (x, y) = (i as f32 * tile, j as f32 * tile);
            let color = GROUND[((i + j) & 1) as usize];
            let [a, b, c, d] =
                [[x, y, 0.0], [x + tile, y, 0.0], [x + tile, y + tile, 0.0], [x, y + tile, 0.0]];
            out.push(Triangle { v: [a, b, c], color });
            out.push(Triangle { v: [a, c, d], color });
        }
    }
    let Some(scene) = env.scene() else { return out };
    let target = env.target_body();
    for (b, body) in scene.plan.bodies.iter().enumerate() {
        let color = if Some(b) == target { TARGET } else { FAUCET };
        push_mesh(&mut out, &body.mesh, &iso_f32(&scene.body_pose(b)), color);
    }
    match &scene.agent {
        crate::faucet::sim::Agent::Panda(arm) => {
            let m = crate::panda::PandaModel::get();
            for (l, pose) in arm.link_poses(&scene.world) {
                let finger = l == crate::panda::model::LEFT_FINGER || l == crate::panda::model::RIGHT_FINGER;
                for (origin, mesh) in &m.links[l].meshes {
                    let p: Isometry3<f32> = nalgebra::convert(pose * origin);
                    push_mesh(&mut out, mesh, &p, if finger { FINGERS } else { ROBOT });
                }
            }
        }
        crate::faucet::sim::Agent::Fingertip { params, .. } => {
            let (ee, _) = scene.effector_state();
            let ball = TriMesh::sphere(params.radius);
            push_mesh(&mut out, &ball, &Isometry3::translation(ee.x, ee.y, ee.z), FINGERS);
        }
    }
    out
}

/// Draws `triangles` as `camera` sees them.
pub fn rasterize(triangles: &[Triangle], camera: &Camera, width: usize, height: usize) -> Frame {
    let mut rgb: Vec<u8> = SKY.iter().copied().cycle().take(3 * width * height).collect();
    let mut depth = vec![f32::INFINITY; width * height];
    let light = Vector3::new(-0.4f32, 0.3, 0.85).normalize();
    for t in triangles {
        let Some(p) = t.v.iter().map(|&v| camera.project(width, height, v)).collect::<Option<Vec<_>>>()
        else {
            continue; // a triangle crossing the near plane: not in these scenes' views
        };
        let a = Vector3::from(t.v[0]);
        let n = (Vector3::from(t.v[1]) - a).cross(&(Vector3::from(t.v[2]) - a));
        let Some(n) = n.try_normalize(1e-12) else { continue };
        let shade = 0.35 + 0.65 * n.dot(&light).abs();
        let color = t.color.map(|c| (255.0 * (c * shade).clamp(0.0, 1.0)) as u8);
        let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (p[1].1 - p[0].1);
        if area.abs() < 1e-9 {
            continue;
        }
        let min_x = p.iter().map(|q| q.0).fold(f32::INFINITY, f32::min).floor().max(0.0) as usize;
        let max_x = p.iter().map(|q| q.0).fold(f32::NEG_INFINITY, f32::max).ceil().min(width as f32 - 1.0);
        let min_y = p.iter().map(|q| q.1).fold(f32::INFINITY, f32::min).floor().max(0.0) as usize;
        let max_y = p.iter().map(|q| q.1).fold(f32::NEG_INFINITY, f32::max).ceil().min(height as f32 - 1.0);
        if max_x < 0.0 || max_y < 0.0 {
            continue;
        }
        for y in min_y..=max_y as usize {
            for x in min_x..=max_x as usize {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let edge = |i: usize, j: usize| {
                    (p[j].0 - p[i].0) * (py - p[i].1) - (p[j].1 - p[i].1) * (px - p[i].0)
                };
                let (w0, w1, w2) = (edge(1, 2) / area, edge(2, 0) / area, edge(0, 1) / area);
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                // Perspective-correct depth: interpolate 1/z.
                let z = 1.0 / (w0 / p[0].2 + w1 / p[1].2 + w2 / p[2].2);
                let k = y * width + x;
                if z < depth[k] {
                    depth[k] = z;
                    rgb[3 * k..3 * k + 3].copy_from_slice(&color);
                }
            }
        }
    }
    Frame { width, height, rgb }
}

/// The scene of `env` now, as `camera` sees it.
pub fn render(env: &TurnFaucet, camera: &Camera, width: usize, height: usize) -> Frame {
    rasterize(&scene_triangles(env), camera, width, height)
}

/// The horizontal direction the faucet's front faces in this task (the generator's faucets face
/// −y before the task's `object_yaw` turns them).
pub fn faucet_front(env: &TurnFaucet) -> [f32; 2] {
    let yaw = env.config.object_yaw;
    [yaw.sin(), -yaw.cos()]
}

/// The world bounding box (low, high corners) now of the faucet's bodies `bodies` (all of them
/// when None).
pub fn faucet_bounds(env: &TurnFaucet, bodies: Option<&[usize]>) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = (Vector3::repeat(f32::INFINITY), Vector3::repeat(f32::NEG_INFINITY));
    if let Some(scene) = env.scene() {
        for (b, body) in scene.plan.bodies.iter().enumerate() {
            if bodies.is_some_and(|only| !only.contains(&b)) {
                continue;
            }
            let pose = iso_f32(&scene.body_pose(b));
            for v in &body.mesh.vertices {
                let w = (pose * Point3::new(v[0], v[1], v[2])).coords;
                lo = lo.inf(&w);
                hi = hi.sup(&w);
            }
        }
    }
    (lo.into(), hi.into())
}

/// The middle of the faucet's bounding box now (what the close-up camera looks at).
pub fn faucet_center(env: &TurnFaucet) -> [f32; 3] {
    if env.scene().is_none() {
        return [0.0, 0.0, 0.1];
    }
    let (lo, hi) = faucet_bounds(env, None);
    [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_matches_hand_computed_points() {
        // Looking down −y from (0, 2, 0) at the origin, 90° field of view, 100 × 100 pixels:
        // focal length 50 px; a point 1 m in front and 0.5 m to the camera's right (world −x)
        // lands at x = 50 + 50 · 0.5 = 75, on the middle row.
        let cam =
            Camera { eye: [0.0, 2.0, 0.0], target: [0.0, 0.0, 0.0], fov_y: std::f32::consts::FRAC_PI_2 };
        let (x, y, d) = cam.project(100, 100, [0.0, 0.0, 0.0]).unwrap();
        assert!((x - 50.0).abs() < 1e-4 && (y - 50.0).abs() < 1e-4 && (d - 2.0).abs() < 1e-5);
        let (x, y, _) = cam.project(100, 100, [-0.5, 1.0, 0.0]).unwrap();
        assert!((x - 75.0).abs() < 1e-3 && (y - 50.0).abs() < 1e-3, "{x} {y}");
        // 0.5 m up at 1 m: 25 px above the middle.
        let (_, y, _) = cam.project(100, 100, [0.0, 1.0, 0.5]).unwrap();
        assert!((y - 25.0).abs() < 1e-3, "{y}");
        // Behind the camera: not drawn.
        assert!(cam.project(100, 100, [0.0, 3.0, 0.0]).is_none());
    }

    #[test]
    fn nearer_triangles_win_the_depth_test() {
        let cam = Camera { eye: [0.0, -1.0, 2.0], target: [0.0, 0.0, 0.0], fov_y: 1.0 };
        let square = |z: f32, color: [f32; 3]| {
            let [a, b, c, d] = [[-1.0, -1.0, z], [1.0, -1.0, z], [1.0, 1.0, z], [-1.0, 1.0, z]];
            [Triangle { v: [a, b, c], color }, Triangle { v: [a, c, d], color }]
        };
        // Drawn far-then-near and near-then-far: the same picture, the near square's colour.
        let (near, far) = (square(0.5, [1.0, 0.0, 0.0]), square(0.0, [0.0, 0.0, 1.0]));
        let a: Vec<Triangle> = far.into_iter().chain(near).collect();
        let (near, far) = (square(0.5, [1.0, 0.0, 0.0]), square(0.0, [0.0, 0.0, 1.0]));
        let b: Vec<Triangle> = near.into_iter().chain(far).collect();
        let (fa, fb) = (rasterize(&a, &cam, 64, 64), rasterize(&b, &cam, 64, 64));
        assert_eq!(fa, fb);
        let centre = fa.pixel(32, 32);
        assert!(centre[0] > 100 && centre[2] == 0, "{centre:?}");
    }
}
