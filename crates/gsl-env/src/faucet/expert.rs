//! The scripted expert: reads the true geometry, goes behind the target handle and pushes it
//! the way it turns. It proves every variation solvable and is a demonstration source.
//!
//! The same waypoints drive both agents: the fingertip's centre, or the Panda's TCP with the
//! gripper closed and pointing along the handle's axis into it (turning with the handle), turned
//! into the controller's action (a TCP-frame pose delta, or joint deltas through inverse
//! kinematics).

use super::task::{AgentKind, Privileged, TurnFaucet};
use crate::panda::{self, Controller, PandaModel};
use crate::Env;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::math::{Rotation, Vector};
use std::f32::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Phase {
    /// Straight up to a height above the whole object.
    #[default]
    Rise,
    /// Across at that height to above the pre-contact point.
    Over,
    /// Down (or across) to the pre-contact point, clear of the handle.
    Approach,
    /// Into the slot behind the handle.
    Behind,
    /// Push along the handle's direction of motion.
    Push,
}

/// A stateful controller for one episode at a time (call [`Expert::reset`] per episode).
///
/// For the Panda it plans: at an episode's first step it rehearses each of its [`STYLES`] on a
/// replay of the episode (a fresh env reset with the same seed and variation: the simulation
/// is deterministic, so the replay is the episode itself) and follows the first style that
/// turns the handle to its target, else the one that got it farthest. That is privileged
/// access to the simulator, like its view of the geometry: fine for a demonstrator, and what
/// makes one script work across arms that meet faucets in different ways.
#[derive(Debug, Clone)]
pub struct Expert {
    phase: Phase,
    /// The Panda's TCP orientation at the handle angle it was chosen at (the first step); it
    /// turns with the handle afterwards, so the pads never slide along it.
    grip: Option<(Rotation, f32)>,
    style: Style,
    /// Control steps spent in the current phase.
    phase_steps: usize,
    /// Rehearse the styles at an episode's start (off inside a rehearsal).
    plan: bool,
}

impl Default for Expert {
    fn default() -> Expert {
        Expert { phase: Phase::Rise, grip: None, style: STYLES[0], phase_steps: 0, plan: true }
    }
}

/// One way of meeting the handle. The first of [`STYLES`] is the plain script; the others
/// change one or two choices a Panda can get wrong for some faucets (its hand against a
/// spout, a wrist at its joint limit).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Style {
    /// Take the other of the two pad orientations than the one with more joint margin.
    pub other_flip: bool,
    /// The fingers' opening along the handle's direction of motion instead of its radius.
    pub tangent_span: bool,
    /// Push this far (m) out along the handle's radius from its grasp point.
    pub radial_shift: f32,
    /// Fingers pointing down, coming down onto the handle, instead of in along its axis.
    pub from_above: bool,
    /// Keep the hand's orientation while pushing instead of turning it with the handle.
    pub fixed_grip: bool,
    /// After turning the handle by [`REGRIP_TURN`], lift off and meet it afresh (a finger
    /// turning a knob in strokes), so the wrist never has to follow a long sweep.
    pub regrip: bool,
    /// Aim the push further ahead of the handle ([`PANDA_STRONG_PUSH_ARC`]).
    pub strong_push: bool,
    /// Meet the handle this far (m) out along its axis from its grasp point, so the fingertips
    /// keep off the surface it is mounted on (a wall plate, a column).
    pub shallow: f32,
    /// Come down along the handle's axis with the fingers open, close them on its hub (the
    /// knob's body, the lever's boss) and turn the wrist: a twist about the TCP's own axis,
    /// where the other styles push one side of the handle round with the closed pads.
    pub twist: bool,
    /// Tilt the fingertips this far (rad) away from the arm's base (negative: towards it): a
    /// hand pointing straight down at a low handle far out is at the wrist's joint limit.
    pub tilt: f32,
    /// Tilt the fingertips this far (rad) down (negative: up), for a handle on a horizontal
    /// axis that a level hand meets at the wrist's joint limits.
    pub pitch: f32,
}

/// The curation check of suite version 2 (`docs/suite-v2.md`, rule 2): of `episodes` episodes
/// of `variation` (seeds `gsl_seed::rollout_episode(0, e)`, as `gsl env rollout`), how many
/// the plain style alone (no rehearsal) turns to the target; it stops counting once more than
/// `failures_allowed` have failed (the faucet has failed the check then).
pub fn plain_successes(
    env: &mut TurnFaucet,
    variation: usize,
    episodes: u64,
    failures_allowed: u64,
) -> Result<u64, crate::EnvError> {
    let (mut wins, mut losses) = (0, 0);
    for e in 0..episodes {
        env.reset(gsl_seed::rollout_episode(0, e), variation)?;
        let mut expert = Expert::with_style(STYLES[0]);
        let mut won = false;
        loop {
            let action = expert.act(env);
            let step = env.step(&action)?;
            if step.info.success {
                won = true;
            }
            if won || step.terminated || step.truncated {
                break;
            }
        }
        if won {
            wins += 1;
        } else {
            losses += 1;
            if losses > failures_allowed {
                break;
            }
        }
    }
    Ok(wins)
}

/// Control steps the Panda tries to reach a waypoint before it starts over.
const STUCK_STEPS: usize = 40;

/// How far one stroke of a regripping style turns the handle, rad.
pub const REGRIP_TURN: f32 = 0.9;

const PLAIN: Style = Style {
    other_flip: false,
    tangent_span: false,
    radial_shift: 0.0,
    from_above: false,
    fixed_grip: false,
    regrip: false,
    strong_push: false,
    shallow: 0.0,
    twist: false,
    tilt: 0.0,
    pitch: 0.0,
};

/// The styles the planning expert rehearses, in order of preference.
pub const STYLES: [Style; 24] = [
    PLAIN,
    Style { other_flip: true, ..PLAIN },
    Style { tangent_span: true, ..PLAIN },
    Style { radial_shift: 0.015, ..PLAIN },
    Style { radial_shift: -0.015, ..PLAIN },
    Style { fixed_grip: true, ..PLAIN },
    Style { from_above: true, ..PLAIN },
    Style { from_above: true, tangent_span: true, ..PLAIN },
    Style { from_above: true, fixed_grip: true, ..PLAIN },
    Style { regrip: true, ..PLAIN },
    Style { regrip: true, tangent_span: true, ..PLAIN },
    Style { regrip: true, radial_shift: 0.015, ..PLAIN },
    Style { strong_push: true, ..PLAIN },
    Style { strong_push: true, radial_shift: 0.015, ..PLAIN },
    Style { shallow: 0.008, ..PLAIN },
    Style { shallow: 0.008, radial_shift: 0.015, ..PLAIN },
    Style { shallow: 0.008, from_above: true, ..PLAIN },
    Style { twist: true, ..PLAIN },
    Style { twist: true, regrip: true, ..PLAIN },
    Style { tilt: 0.4, ..PLAIN },
    Style { tilt: 0.3, twist: true, ..PLAIN },
    Style { tilt: -0.3, twist: true, ..PLAIN },
    Style { pitch: 0.3, twist: true, ..PLAIN },
    Style { pitch: 0.3, ..PLAIN },
];

/// Half-width of the Panda's closed pads across the handle (the 17.5 mm side faces it), plus a
/// little for the handle's own half-thickness.
const PANDA_CONTACT: f32 = 0.0088 + 0.004;
/// How far ahead of the handle (arc length) the Panda's push aims, per control step.
const PANDA_PUSH_ARC: f32 = 0.02;
/// The same for a style that pushes harder (further ahead: the arm's drives pull harder).
const PANDA_STRONG_PUSH_ARC: f32 = 0.035;

/// The gripper action that opens each finger 35 mm (a 7 cm gap, wider than any hub) while a
/// twisting hand comes down over the handle.
const TWIST_OPEN: f32 = 0.8;
/// How far the twisting hand's orientation leads the handle, rad: further than the fingers can
/// turn before one meets the fin or bar, so they push it rather than rub the hub.
const TWIST_LEAD: f32 = 0.6;
/// The twisting grip starts turned this far ahead (rad) of the one with the fin (or bar) along
/// the pads, midway between the two fingers, so a finger's side lies close behind it.
const TWIST_OFFSET: f32 = 0.7;

/// Gap between the effector surface and the handle's centre line when waiting behind it.
const BEHIND_GAP: f32 = 0.02;
const CLEARANCE: f32 = 0.06;
const FAR_CLEARANCE: f32 = 0.15;

impl Expert {
    /// An expert that always plays `style`, without rehearsing.
    pub fn with_style(style: Style) -> Expert {
        Expert { style, plan: false, ..Expert::default() }
    }

    pub fn reset(&mut self) {
        self.phase = Phase::Rise;
        self.grip = None;
        self.phase_steps = 0;
    }

    /// The style this episode follows (chosen at its first step when planning).
    pub fn style(&self) -> Style {
        self.style
    }

    /// The expert as a policy for demonstration collection (`gsl_rl::dapg::collect_successes`):
    /// (env, observation, first step of an episode?) → action, resetting itself at each start.
    pub fn policy(&mut self) -> impl FnMut(&TurnFaucet, &[f32], bool) -> Vec<f32> + '_ {
        move |env, _, first| {
            if first {
                self.reset();
            }
            self.act(env)
        }
    }

    /// The action for the current state of `env` (which must have been reset), of the env's
    /// action length.
    pub fn act(&mut self, env: &TurnFaucet) -> Vec<f32> {
        let panda = env.config.agent == AgentKind::Panda;
        if self.plan && panda && env.episode_start().is_some_and(|(_, _, steps)| steps == 0) {
            self.reset();
            self.style = rehearse(env);
        }
        let mut p = env.privileged().expect("expert needs a running episode");
        if panda {
            p.grasp += p.radial * self.style.radial_shift + p.outward * self.style.shallow;
            p.lever_arm += self.style.radial_shift;
            if self.style.twist {
                // Hold the hub: the point on the axis level with the grasp point.
                p.grasp = p.anchor + p.axis * (p.grasp - p.anchor).dot(p.axis);
            }
        }
        if self.style.regrip
            && self.phase == Phase::Push
            && self.grip.is_some_and(|(_, angle0)| (p.angle - angle0).abs() > REGRIP_TURN)
        {
            self.phase = Phase::Rise;
            self.grip = None;
        }
        // Stuck on the way in (the hand against the object): start over from above, with the
        // grip chosen afresh for where the handle is now.
        if panda && !matches!(self.phase, Phase::Push | Phase::Rise) && self.phase_steps > STUCK_STEPS {
            self.phase = Phase::Rise;
            self.grip = None;
            self.phase_steps = 0;
        }
        let before = self.phase;
        let target = self.target(&p, panda);
        self.phase_steps = if self.phase == before { self.phase_steps + 1 } else { 0 };
        match env.config.agent {
            AgentKind::Fingertip => {
                let a = (target - p.ee) / env.config.action_scale;
                a.clamp(Vector::splat(-1.0), Vector::splat(1.0)).to_array().to_vec()
            }
            AgentKind::Panda => {
                let style = self.style;
                let (grip0, angle0) =
                    *self.grip.get_or_insert_with(|| (grip_orientation(env, &p, style), p.angle));
                // A twisting hand holds the handle: it turns ahead of it, not after it.
                let lead = if style.twist && self.phase == Phase::Push { TWIST_LEAD } else { 0.0 };
                let grip = if style.fixed_grip {
                    grip0
                } else {
                    Rotation::from_axis_angle(p.axis, p.angle - angle0 + lead) * grip0
                };
                let open = style.twist && self.phase != Phase::Push;
                panda_action(env, &p, target, grip, if open { TWIST_OPEN } else { -1.0 })
            }
        }
    }

    fn target(&mut self, p: &Privileged, panda: bool) -> Vector {
        // The arm tracks less tightly than the fingertip, and its pads are wider: arrive closer.
        let tol = if panda { 0.006 } else { 0.015 };
        let behind = if panda && self.style.twist {
            p.grasp
        } else {
            p.grasp - p.tangent * (p.ee_radius + BEHIND_GAP)
        };
        // Come in along the handle's own axis, from far enough out to clear what sticks out of
        // the body beside it (a spout under a wall-mounted handle, say).
        let approach = if panda && self.style.from_above {
            behind + Vector::Z * CLEARANCE
        } else {
            let reach = if p.outward.z.abs() > 0.7 { CLEARANCE } else { FAR_CLEARANCE };
            behind + p.outward * reach
        };
        let safe_z = approach.z.max(p.object_top + 0.03);
        let over = Vector::new(approach.x, approach.y, safe_z);
        let near = |a: Vector, tol: f32| (p.ee - a).length() < tol;
        loop {
            match self.phase {
                Phase::Rise if p.ee.z >= safe_z - 0.01 => self.phase = Phase::Over,
                Phase::Rise => return Vector::new(p.ee.x, p.ee.y, safe_z + 0.01),
                Phase::Over if near(over, tol) => self.phase = Phase::Approach,
                Phase::Over => return over,
                Phase::Approach if near(approach, tol) => self.phase = Phase::Behind,
                Phase::Approach => return approach,
                // A twisting hand's open fingers leave room round the hub: close enough is nearer.
                Phase::Behind if near(behind, if self.style.twist { 0.012 } else { 0.008 }) => {
                    self.phase = Phase::Push
                }
                Phase::Behind => return behind,
                Phase::Push => {
                    // Lost the handle (slipped off or overtaken): start over from above.
                    let rel = p.ee - p.grasp;
                    let along = rel.dot(p.tangent);
                    let off = (rel - p.tangent * along).length();
                    let lost = if panda && self.style.twist {
                        rel.length() > 0.02
                    } else {
                        along > 0.0 || off > 0.04
                    };
                    if lost {
                        self.phase = Phase::Rise;
                        continue;
                    }
                    if panda {
                        // Aim a little ahead of the pads' contact on the handle's own circle:
                        // the TCP goes round the axis with it, at its height and radius.
                        let contact = p.grasp - p.tangent * contact_offset(self.style);
                        let arm = contact - p.anchor;
                        return p.anchor + Rotation::from_axis_angle(p.axis, push_turn(p, self.style)) * arm;
                    }
                    // Push along the direction of motion, and pull hard back onto the grasp
                    // point's radius and height so the fingertip neither rides over the handle
                    // nor slides off its end.
                    let err = p.grasp - p.ee;
                    let perp = err - p.tangent * err.dot(p.tangent);
                    return p.ee + p.tangent * 0.06 + perp * 1.5;
                }
            }
        }
    }
}

/// How far ahead of the handle the Panda's push aims, as a turn about its axis (rad).
fn push_turn(p: &Privileged, style: Style) -> f32 {
    let arc = if style.strong_push { PANDA_STRONG_PUSH_ARC } else { PANDA_PUSH_ARC };
    (arc / p.lever_arm.max(0.01)).min(0.5)
}

/// Where the TCP sits from the grasp point, back along the direction of motion: the closed
/// pads' half-width behind the handle, or nothing when the fingers hold its hub.
fn contact_offset(style: Style) -> f32 {
    if style.twist {
        0.0
    } else {
        PANDA_CONTACT
    }
}

/// Rehearses every style on a replay of `env`'s episode (at its first step): the first that
/// succeeds, else the one that turned the handle farthest.
fn rehearse(env: &TurnFaucet) -> Style {
    let (seed, variation, _) = env.episode_start().expect("a running episode");
    let mut replay = TurnFaucet::new(env.suite().clone(), env.config.clone());
    let mut best = (f32::NEG_INFINITY, STYLES[0]);
    for style in STYLES {
        if replay.reset(seed, variation).is_err() {
            return STYLES[0];
        }
        let mut expert = Expert::with_style(style);
        let mut farthest = f32::NEG_INFINITY;
        for _ in 0..env.config.max_steps {
            let action = expert.act(&replay);
            match replay.step(&action) {
                Ok(step) if step.info.success => return style,
                Ok(_) => farthest = farthest.max(replay.progress().unwrap_or(0.0)),
                Err(_) => break,
            }
        }
        if farthest > best.0 {
            best = (farthest, style);
        }
    }
    best.1
}

/// Fingers pointing along the handle's axis into it (−outward), or down onto it, the fingers'
/// opening direction along the handle's radius (or its tangent), so the closed pads' narrow
/// side meets the handle. The pads look the same turned half a turn about the fingers: of the
/// two, the one whose wrist can follow the handle to its target angle (by inverse kinematics)
/// and keeps farther from joint limits (or the other, if the style says so).
fn grip_orientation(env: &TurnFaucet, p: &Privileged, style: Style) -> Rotation {
    let base = Vector::from(super::task::PANDA_BASE);
    let away = p.grasp - base;
    let away = Vector::new(away.x, away.y, 0.0).normalize_or_zero();
    // The finger direction z turned by `angle` towards the unit vector `to`.
    let tilt = |z: Vector, to: Vector, angle: f32| {
        if angle == 0.0 {
            z
        } else {
            (z * angle.cos() + to * angle.sin()).normalize()
        }
    };
    let z = if style.from_above { -Vector::Z } else { -p.outward };
    let z = tilt(tilt(z, away, style.tilt), -Vector::Z, style.pitch);
    // Twisting: the fingers close across the fin or bar (then turned by TWIST_OFFSET).
    let (first, second) =
        if style.tangent_span || style.twist { (p.tangent, p.radial) } else { (p.radial, p.tangent) };
    let mut y = first - z * first.dot(z);
    if y.length() < 1e-3 {
        y = second - z * second.dot(z);
    }
    if y.length() < 1e-3 {
        y = z.any_orthonormal_vector();
    }
    let y = y.normalize();
    let x = y.cross(z);
    let a = Rotation::from_mat3(&rapier3d::glamx::Mat3::from_cols(x, y, z));
    let a = if style.twist { Rotation::from_axis_angle(p.axis, TWIST_OFFSET) * a } else { a };
    let b = a * Rotation::from_rotation_z(PI);
    let Some(q) = arm_angles(env) else { return a };
    let m = PandaModel::get();
    let limits = m.arm_limits();
    let turn = Rotation::from_axis_angle(p.axis, p.target_angle - p.angle);
    let contact = p.grasp - p.tangent * contact_offset(style);
    let end_point = p.anchor + turn * (contact - p.anchor);
    let margin = |g: Rotation| -> f64 {
        let pose = |at: Vector, r: Rotation| {
            Isometry3::from_parts(nalgebra::Translation3::from(to_na(at - base)), rot_na(r))
        };
        let start = m.inverse_kinematics(&pose(contact, g), &q);
        let end = start.and_then(|s| m.inverse_kinematics(&pose(end_point, turn * g), &s));
        match (start, end) {
            (Some(s), Some(e)) => (0..panda::ARM_DOF)
                .flat_map(|i| {
                    [s[i] - limits[i].0, limits[i].1 - s[i], e[i] - limits[i].0, limits[i].1 - e[i]]
                })
                .fold(f64::INFINITY, f64::min),
            (Some(_), None) => -1.0,
            _ => -2.0,
        }
    };
    if (margin(b) > margin(a)) != style.other_flip {
        b
    } else {
        a
    }
}

/// The arm's seven joint angles now, for the kinematic model (None before a Panda episode).
fn arm_angles(env: &TurnFaucet) -> Option<Vec<f64>> {
    let scene = env.scene()?;
    let qpos = scene.arm()?.qpos(&scene.world);
    Some(qpos[..panda::ARM_DOF].iter().map(|&v| v as f64).collect())
}

fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn rot_na(r: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w as f64, r.x as f64, r.y as f64, r.z as f64))
}

/// The controller's action that moves the TCP towards `target` with orientation `grip`, the
/// gripper at `gripper` (−1 closed, 1 open).
fn panda_action(env: &TurnFaucet, p: &Privileged, target: Vector, grip: Rotation, gripper: f32) -> Vec<f32> {
    let tcp_rot = rot_na(p.tcp_rotation);
    let goal_rot = rot_na(grip);
    let base = Vector::from(super::task::PANDA_BASE);
    match env.config.controller {
        Controller::PdJointDeltaPos => {
            let q = arm_angles(env).expect("a running Panda episode");
            // One control step's worth of the way (≤ 0.1 m, ≤ 0.1 rad), solved exactly.
            let step = (target - p.ee).clamp_length_max(0.1);
            let rot_err = (goal_rot * tcp_rot.inverse()).scaled_axis();
            let rot_step = if rot_err.norm() > 0.1 { rot_err * (0.1 / rot_err.norm()) } else { rot_err };
            let goal = Isometry3::from_parts(
                nalgebra::Translation3::from(to_na(p.ee + step - base)),
                UnitQuaternion::from_scaled_axis(rot_step) * tcp_rot,
            );
            let m = PandaModel::get();
            let sol = m.inverse_kinematics(&goal, &q);
            let mut a: Vec<f32> = (0..panda::ARM_DOF)
                .map(|i| sol.map_or(0.0, |s| ((s[i] - q[i]) / 0.1).clamp(-1.0, 1.0) as f32))
                .collect();
            a.push(gripper);
            a
        }
        _ => {
            let inv = tcp_rot.inverse();
            let dp = inv * to_na(target - p.ee) / panda::controller::POS_BOUND;
            let dr = (inv * goal_rot).scaled_axis() / panda::controller::ROT_BOUND;
            let dr = if dr.norm() > 1.0 { dr / dr.norm() } else { dr };
            let full: Vec<f32> = dp
                .iter()
                .map(|v| v.clamp(-1.0, 1.0) as f32)
                .chain(dr.iter().map(|&v| v as f32))
                .chain([gripper])
                .collect();
            // The controller holds still when its inverse kinematics fails: plan around that
            // (the expert may look ahead), with smaller steps, then without the turn.
            let q = arm_angles(env).expect("a running Panda episode");
            let m = PandaModel::get();
            let tcp = m.tcp_pose(&q);
            let feasible =
                |a: &[f32]| m.inverse_kinematics(&panda::controller::ee_delta_target(&tcp, a), &q).is_some();
            let scaled = |k: f32, turn: bool| -> Vec<f32> {
                full.iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        if i < 3 {
                            v * k
                        } else if i < 6 {
                            if turn {
                                v * k
                            } else {
                                0.0
                            }
                        } else {
                            v
                        }
                    })
                    .collect()
            };
            for candidate in [
                scaled(1.0, true),
                scaled(0.5, true),
                scaled(1.0, false),
                scaled(0.25, true),
                scaled(0.5, false),
            ] {
                if feasible(&candidate) {
                    return candidate;
                }
            }
            full
        }
    }
}
