//! A procedural shape corpus for pre-training the encoder (no ShapeNet here): 12 classes of
//! primitives and multi-part compositions, each part sampled analytically on its surface with
//! points allocated by area, in random poses and proportions. The faucet-like class is drawn by
//! its own rules, independent of the TurnFaucet suite's generator.

use crate::cloud::{normalize_unit_sphere, Point};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f32::consts::{PI, TAU};

pub const CLASSES: [&str; 12] = [
    "box",
    "sphere",
    "cylinder",
    "cone",
    "torus",
    "capsule",
    "l-bracket",
    "table",
    "mug",
    "lamp",
    "chair",
    "faucet",
];

/// A surface piece with an analytic uniform sampler, in its own frame.
#[derive(Debug, Clone, Copy)]
enum Part {
    Box([f32; 3]),
    Sphere(f32),
    /// radius, height (along z, centred), with caps
    Cylinder(f32, f32),
    /// base radius, height (apex up, base at z = −h/2), with base disk
    Cone(f32, f32),
    /// major radius, minor radius (around z)
    Torus(f32, f32),
}

#[derive(Debug, Clone, Copy)]
struct Placed {
    part: Part,
    at: [f32; 3],
    /// Rotation about x then z (radians): enough for the compositions below.
    rx: f32,
    rz: f32,
}

impl Part {
    fn area(&self) -> f32 {
        match *self {
            Part::Box([a, b, c]) => 2.0 * (a * b + b * c + a * c),
            Part::Sphere(r) => 4.0 * PI * r * r,
            Part::Cylinder(r, h) => TAU * r * h + 2.0 * PI * r * r,
            Part::Cone(r, h) => PI * r * (r * r + h * h).sqrt() + PI * r * r,
            Part::Torus(big, small) => 4.0 * PI * PI * big * small,
        }
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> Point {
        match *self {
            Part::Box([a, b, c]) => {
                let faces = [(b * c, 0), (a * c, 1), (a * b, 2)];
                let total: f32 = faces.iter().map(|f| f.0).sum();
                let mut r = rng.random::<f32>() * total;
                let axis = faces.iter().find(|f| {
                    r -= f.0;
                    r <= 0.0
                });
                let axis = axis.map_or(2, |f| f.1);
                let half = [a / 2.0, b / 2.0, c / 2.0];
                let mut p = [0.0; 3];
                for (k, v) in p.iter_mut().enumerate() {
                    *v = if k == axis {
                        if rng.random_bool(0.5) {
                            half[k]
                        } else {
                            -half[k]
                        }
                    } else {
                        rng.random_range(-half[k]..=half[k])
                    };
                }
                p
            }
            Part::Sphere(r) => {
                let z: f32 = rng.random_range(-1.0..1.0);
                let t: f32 = rng.random_range(0.0..TAU);
                let s = (1.0 - z * z).sqrt();
                [r * s * t.cos(), r * s * t.sin(), r * z]
            }
            Part::Cylinder(r, h) => {
                let side = TAU * r * h;
                let t: f32 = rng.random_range(0.0..TAU);
                if rng.random::<f32>() * self.area() < side {
                    [r * t.cos(), r * t.sin(), rng.random_range(-h / 2.0..h / 2.0)]
                } else {
                    let rr = r * rng.random::<f32>().sqrt();
                    [rr * t.cos(), rr * t.sin(), if rng.random_bool(0.5) { h / 2.0 } else { -h / 2.0 }]
                }
            }
            Part::Cone(r, h) => {
                let side = PI * r * (r * r + h * h).sqrt();
                let t: f32 = rng.random_range(0.0..TAU);
                if rng.random::<f32>() * self.area() < side {
                    // Uniform on the lateral surface: radius fraction ∝ sqrt(u).
                    let f = rng.random::<f32>().sqrt();
                    [r * f * t.cos(), r * f * t.sin(), h / 2.0 - f * h]
                } else {
                    let rr = r * rng.random::<f32>().sqrt();
                    [rr * t.cos(), rr * t.sin(), -h / 2.0]
                }
            }
            Part::Torus(big, small) => loop {
                // Rejection on the tube angle for area uniformity.
                let (u, v): (f32, f32) = (rng.random_range(0.0..TAU), rng.random_range(0.0..TAU));
                if rng.random::<f32>() * (big + small) <= big + small * v.cos() {
                    let w = big + small * v.cos();
                    break [w * u.cos(), w * u.sin(), small * v.sin()];
                }
            },
        }
    }
}

fn place(part: Part, at: [f32; 3]) -> Placed {
    Placed { part, at, rx: 0.0, rz: 0.0 }
}

fn shape(class: usize, rng: &mut ChaCha8Rng) -> Vec<Placed> {
    let mut u = |lo: f32, hi: f32| rng.random_range(lo..hi);
    match CLASSES[class] {
        "box" => vec![place(Part::Box([u(0.3, 1.0), u(0.3, 1.0), u(0.3, 1.0)]), [0.0; 3])],
        "sphere" => vec![place(Part::Sphere(u(0.3, 1.0)), [0.0; 3])],
        "cylinder" => vec![place(Part::Cylinder(u(0.1, 0.5), u(0.5, 1.5)), [0.0; 3])],
        "cone" => vec![place(Part::Cone(u(0.2, 0.6), u(0.5, 1.5)), [0.0; 3])],
        "torus" => {
            let big = u(0.4, 0.8);
            vec![place(Part::Torus(big, u(0.08, 0.3) * big), [0.0; 3])]
        }
        "capsule" => {
            let (r, h) = (u(0.1, 0.4), u(0.5, 1.5));
            vec![
                place(Part::Cylinder(r, h), [0.0; 3]),
                place(Part::Sphere(r), [0.0, 0.0, h / 2.0]),
                place(Part::Sphere(r), [0.0, 0.0, -h / 2.0]),
            ]
        }
        "l-bracket" => {
            let (l1, l2, t, w) = (u(0.6, 1.2), u(0.4, 1.0), u(0.08, 0.2), u(0.2, 0.6));
            vec![
                place(Part::Box([l1, w, t]), [l1 / 2.0, 0.0, 0.0]),
                place(Part::Box([t, w, l2]), [0.0, 0.0, l2 / 2.0]),
            ]
        }
        "table" => {
            let (a, b, h, t, leg) = (u(0.8, 1.4), u(0.5, 1.0), u(0.5, 0.9), u(0.04, 0.1), u(0.03, 0.08));
            let mut parts = vec![place(Part::Box([a, b, t]), [0.0, 0.0, h])];
            for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                parts.push(place(
                    Part::Cylinder(leg, h),
                    [sx * (a / 2.0 - 0.1), sy * (b / 2.0 - 0.1), h / 2.0],
                ));
            }
            parts
        }
        "mug" => {
            let (r, h) = (u(0.25, 0.45), u(0.5, 1.0));
            let hr = u(0.15, 0.3) * h;
            vec![
                place(Part::Cylinder(r, h), [0.0; 3]),
                Placed {
                    part: Part::Torus(hr, u(0.02, 0.05)),
                    at: [r + hr * 0.6, 0.0, 0.0],
                    rx: PI / 2.0,
                    rz: 0.0,
                },
            ]
        }
        "lamp" => {
            let (h, br) = (u(0.8, 1.5), u(0.2, 0.4));
            vec![
                place(Part::Cylinder(br, 0.05), [0.0, 0.0, 0.0]),
                place(Part::Cylinder(u(0.02, 0.05), h), [0.0, 0.0, h / 2.0]),
                place(Part::Cone(u(0.2, 0.45), u(0.2, 0.4)), [0.0, 0.0, h]),
            ]
        }
        "chair" => {
            let (s, h, back) = (u(0.4, 0.6), u(0.4, 0.6), u(0.4, 0.8));
            let mut parts = vec![
                place(Part::Box([s, s, 0.05]), [0.0, 0.0, h]),
                place(Part::Box([s, 0.05, back]), [0.0, s / 2.0, h + back / 2.0]),
            ];
            for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                parts.push(place(Part::Cylinder(0.03, h), [sx * s * 0.45, sy * s * 0.45, h / 2.0]));
            }
            parts
        }
        "faucet" => {
            // A column, a spout reaching forward, a handle on top or at the side.
            let (h, r, reach) = (u(0.6, 1.2), u(0.06, 0.12), u(0.4, 0.9));
            let zs = h * u(0.6, 0.95);
            let mut parts = vec![
                place(Part::Box([u(0.3, 0.5), u(0.2, 0.4), 0.05]), [0.0; 3]),
                place(Part::Cylinder(r, h), [0.0, 0.0, h / 2.0]),
                Placed {
                    part: Part::Cylinder(r * 0.7, reach),
                    at: [0.0, -reach / 2.0, zs],
                    rx: PI / 2.0,
                    rz: 0.0,
                },
            ];
            let lever = u(0.2, 0.5);
            if rng.random_bool(0.5) {
                parts.push(Placed {
                    part: Part::Box([lever, 0.06, 0.08]),
                    at: [lever / 2.0, 0.0, h + 0.04],
                    rx: 0.0,
                    rz: rng.random_range(0.0..TAU),
                });
            } else {
                parts.push(Placed {
                    part: Part::Cylinder(r * 1.2, 0.12),
                    at: [r + 0.06, 0.0, h * 0.7],
                    rx: 0.0,
                    rz: 0.0,
                });
            }
            parts
        }
        _ => unreachable!(),
    }
}

fn rotate(p: Point, rx: f32, rz: f32) -> Point {
    let (sx, cx) = rx.sin_cos();
    let q = [p[0], cx * p[1] - sx * p[2], sx * p[1] + cx * p[2]];
    let (sz, cz) = rz.sin_cos();
    [cz * q[0] - sz * q[1], sz * q[0] + cz * q[1], q[2]]
}

/// Sample `index` of the corpus: (class, `n` points on the unit sphere), deterministic in
/// (seed, index). Classes cycle so every class has the same count.
pub fn sample(index: usize, n: usize, seed: u64) -> (usize, Vec<Point>) {
    let class = index % CLASSES.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    let parts = shape(class, &mut rng);
    let areas: Vec<f32> = parts.iter().map(|p| p.part.area()).collect();
    let total: f32 = areas.iter().sum();
    // Random pose of the whole: a turn about z and a small tilt; anisotropic stretch.
    let (yaw, tilt) = (rng.random_range(0.0..TAU), rng.random_range(-0.3..0.3));
    let stretch = [rng.random_range(0.8..1.25), rng.random_range(0.8..1.25), rng.random_range(0.8..1.25)];
    let mut pts = Vec::with_capacity(n);
    for _ in 0..n {
        let mut r = rng.random::<f32>() * total;
        let k = areas.iter().position(|a| {
            r -= a;
            r <= 0.0
        });
        let pl = parts[k.unwrap_or(parts.len() - 1)];
        let local = rotate(pl.part.sample(&mut rng), pl.rx, pl.rz);
        let p = [local[0] + pl.at[0], local[1] + pl.at[1], local[2] + pl.at[2]];
        let p = [p[0] * stretch[0], p[1] * stretch[1], p[2] * stretch[2]];
        pts.push(rotate(rotate(p, tilt, 0.0), 0.0, yaw));
    }
    normalize_unit_sphere(&mut pts);
    (class, pts)
}
