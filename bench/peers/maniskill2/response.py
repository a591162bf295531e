"""ManiSkill2's TurnFaucet-v0 and gsl's on the same faucets (docs/fidelity.md).

Usage (in the venv setup.sh makes, from any folder; ASSETS is setup.sh's DIR/ms2assets):
  response.py ASSETS smoke                    one faucet loaded and stepped in each simulator
  response.py ASSETS speed N REWARD           ManiSkill2's control steps/s, one env, random
                                              pd_ee_delta_pose actions, 200 steps on each of N
                                              faucets (REWARD: normalized_dense | sparse)
  response.py ASSETS response OUT.json [IDS]  the same open-loop actions from the same start in
                                              both: gsl's scripted expert's actions (recorded in
                                              gsl) and seeded random ones, replayed in each

"The same start": both with the arm at ManiSkill2's rest pose exactly (no joint noise) and the
faucet at the origin with no xy or yaw noise. Faucets with one switch only (each simulator draws
the target of a two-switch faucet with its own generator).
"""
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import physics_only  # noqa: F401,E402  (before mani_skill2)
import gymnasium as gym  # noqa: E402
import mani_skill2.envs  # noqa: F401,E402
from sapien.core import Pose  # noqa: E402

# ManiSkill2's observation and gsl's `maniskill` observation share this layout (`gsl env spec`).
TCP_POS, ANGLE_DIST = slice(25, 28), 39
STEPS = 200


def ms2_env(assets, ids, reward="normalized_dense", noise=0.02):
    return gym.make("TurnFaucet-v0", obs_mode="state", control_mode="pd_ee_delta_pose", reward_mode=reward,
                    asset_root=assets, model_json=os.path.join(assets, "models.json"), model_ids=ids,
                    robot_init_qpos_noise=noise)


def ms2_reset_exact(env, model_id):
    """Reset, then undo ManiSkill2's placement noise: the faucet at the origin, unturned."""
    env.reset(seed=0, options={"model_id": model_id})
    u = env.unwrapped
    z = u.faucet.pose.p[2]
    u.faucet.set_pose(Pose([0.0, 0.0, z], [1.0, 0.0, 0.0, 0.0]))
    qpos = u._faucet_init_qpos.copy()
    qpos[u.target_joint_idx] = u.init_angle
    u.faucet.set_qpos(qpos)
    u.last_angle_diff = u.target_angle - u.current_angle
    return u.get_obs()


def gsl_env(model_id):
    import gsl
    return gsl.TurnFaucetEnv(task={"qpos_noise": 0.0, "xy_noise": 0.0, "yaw_noise": 0.0}, variations=[model_id])


def one_switch_ids(assets):
    models = json.load(open(os.path.join(assets, "models.json")))
    return [m for m, v in models.items() if sum(s[2] == "switch" for s in v["semantics"]) == 1]


def smoke(assets):
    mid = one_switch_ids(assets)[0]
    env = ms2_env(assets, [mid])
    obs = ms2_reset_exact(env, mid)
    for _ in range(10):
        obs, *_ = env.step(env.action_space.sample())
    print(f"ManiSkill2 TurnFaucet-v0 on {mid}: observation {obs.shape}, tcp at {np.round(obs[TCP_POS], 3)}")
    g = gsl_env(mid)
    obs, _ = g.reset(seed=0, options={"variation": mid})
    print(f"gsl on {mid}: observation {obs.shape}, tcp at {np.round(obs[TCP_POS], 3)}")


def speed(assets, n, reward):
    ids = sorted(json.load(open(os.path.join(assets, "models.json"))))
    ids = ids[:: max(1, len(ids) // n)][:n]
    env = ms2_env(assets, ids, reward)
    rng = np.random.default_rng(0)
    busy = 0.0
    for k, mid in enumerate(ids):
        env.reset(seed=k, options={"model_id": mid})
        actions = rng.uniform(-1, 1, (STEPS, 7)).astype(np.float32)
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        busy += time.perf_counter() - t
    print(json.dumps({"peer": "ManiSkill2 0.5.3 TurnFaucet-v0", "reward_mode": reward, "faucets": len(ids),
                      "steps": STEPS * len(ids), "steps_per_s": round(STEPS * len(ids) / busy, 1)}))


def rollout(step, obs, actions):
    """TCP positions and remaining angles along an open-loop action sequence."""
    tcp, angle, success = [obs[TCP_POS].tolist()], [float(obs[ANGLE_DIST])], False
    for a in actions:
        obs, _, _, _, info = step(np.asarray(a, dtype=np.float32))
        tcp.append(obs[TCP_POS].tolist())
        angle.append(float(obs[ANGLE_DIST]))
        success = success or bool(info.get("success", False))
    return {"tcp": tcp, "angle_dist": angle, "success": success}


def response(assets, out, ids):
    rows = []
    for mid in ids:
        g = gsl_env(mid)
        obs, _ = g.reset(seed=0, options={"variation": mid})
        expert, start = [], obs
        for _ in range(STEPS):  # gsl's expert, closed loop in gsl: the actions to replay
            a = g.expert_action()
            expert.append(a.tolist())
            obs, _, _, _, info = g.step(a)
        sequences = {"expert": expert, "random": np.random.default_rng(0).uniform(-1, 1, (STEPS, 7)).tolist()}
        m = ms2_env(assets, [mid], noise=0.0)
        row = {"id": mid}
        for name, actions in sequences.items():
            obs, _ = g.reset(seed=0, options={"variation": mid})
            ours = rollout(lambda a: g.step(a), obs, actions)
            theirs = rollout(lambda a: m.step(a), ms2_reset_exact(m, mid), actions)
            gap = np.linalg.norm(np.array(ours["tcp"]) - np.array(theirs["tcp"]), axis=1)
            row[name] = {"gsl": ours, "maniskill2": theirs,
                         "tcp_gap_m": {"start": float(gap[0]), "step_20": float(gap[min(20, STEPS)]),
                                       "max": float(gap.max()), "end": float(gap[-1])},
                         "angle_dist_end": {"gsl": ours["angle_dist"][-1], "maniskill2": theirs["angle_dist"][-1]}}
            print(f"{mid} {name:7s} tcp gap start {gap[0]:.4f} m, step 20 {gap[min(20, STEPS)]:.4f}, max {gap.max():.4f};"
                  f" success gsl {ours['success']} maniskill2 {theirs['success']};"
                  f" angle to go gsl {ours['angle_dist'][-1]:.3f} maniskill2 {theirs['angle_dist'][-1]:.3f}", flush=True)
        rows.append(row)
    with open(out, "w") as f:
        json.dump(rows, f)


def main():
    assets, what = sys.argv[1], sys.argv[2]
    if what == "smoke":
        smoke(assets)
    elif what == "speed":
        speed(assets, int(sys.argv[3]), sys.argv[4])
    elif what == "response":
        ids = sys.argv[4].split(",") if len(sys.argv) > 4 else one_switch_ids(assets)[:8]
        response(assets, sys.argv[3], ids)
    else:
        sys.exit(f"unknown command {what!r} (smoke, speed, response)")


if __name__ == "__main__":
    main()
