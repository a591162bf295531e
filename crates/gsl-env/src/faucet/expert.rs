//! The scripted expert: reads the true geometry, goes behind the target handle and pushes it
//! the way it turns. It proves every variation solvable and is a demonstration source.

use super::task::{Privileged, TurnFaucet};
use rapier3d::math::Vector;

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
#[derive(Debug, Clone, Default)]
pub struct Expert {
    phase: Phase,
}

/// Gap between the effector surface and the handle's centre line when waiting behind it.
const BEHIND_GAP: f32 = 0.02;
const CLEARANCE: f32 = 0.06;
const FAR_CLEARANCE: f32 = 0.15;

impl Expert {
    pub fn reset(&mut self) {
        self.phase = Phase::Rise;
    }

    /// The action for the current state of `env` (which must have been reset).
    pub fn act(&mut self, env: &TurnFaucet) -> [f32; 3] {
        let p = env.privileged().expect("expert needs a running episode");
        let target = self.target(&p);
        let a = (target - p.ee) / env.config.action_scale;
        a.clamp(Vector::splat(-1.0), Vector::splat(1.0)).to_array()
    }

    fn target(&mut self, p: &Privileged) -> Vector {
        let behind = p.grasp - p.tangent * (p.ee_radius + BEHIND_GAP);
        // Come in along the handle's own axis, from far enough out to clear what sticks out of
        // the body beside it (a spout under a wall-mounted handle, say).
        let reach = if p.outward.z.abs() > 0.7 { CLEARANCE } else { FAR_CLEARANCE };
        let approach = behind + p.outward * reach;
        let safe_z = approach.z.max(p.object_top + 0.03);
        let over = Vector::new(approach.x, approach.y, safe_z);
        let near = |a: Vector, tol: f32| (p.ee - a).length() < tol;
        loop {
            match self.phase {
                Phase::Rise if p.ee.z >= safe_z - 0.01 => self.phase = Phase::Over,
                Phase::Rise => return Vector::new(p.ee.x, p.ee.y, safe_z + 0.01),
                Phase::Over if near(over, 0.015) => self.phase = Phase::Approach,
                Phase::Over => return over,
                Phase::Approach if near(approach, 0.015) => self.phase = Phase::Behind,
                Phase::Approach => return approach,
                Phase::Behind if near(behind, 0.008) => self.phase = Phase::Push,
                Phase::Behind => return behind,
                Phase::Push => {
                    // Lost the handle (slipped off or overtaken): start over from above.
                    let rel = p.ee - p.grasp;
                    let along = rel.dot(p.tangent);
                    let off = (rel - p.tangent * along).length();
                    if along > 0.0 || off > 0.04 {
                        self.phase = Phase::Rise;
                        continue;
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
