"""Peer for `gsl bench ppo-step`: one PPO minibatch step in PyTorch (policy 40->256->256->8 tanh
with state-independent log-std, value 40->256->256->1, batch 400: clipped surrogate + 0.5 value
loss, backward, grad-norm clip, Adam), median over repeats, torch with 2 threads.

    bench/peers/.venv/bin/python bench/peers/torch_update_step.py   (after run_sb3.sh made the venv)"""
import json
import time

import torch

torch.set_num_threads(2)
torch.manual_seed(0)
obs_dim, act_dim, batch = 40, 8, 400


def mlp(out):
    return torch.nn.Sequential(torch.nn.Linear(obs_dim, 256), torch.nn.Tanh(), torch.nn.Linear(256, 256), torch.nn.Tanh(), torch.nn.Linear(256, out))


actor, critic = mlp(act_dim), mlp(1)
log_std = torch.nn.Parameter(torch.zeros(act_dim))
params = list(actor.parameters()) + list(critic.parameters()) + [log_std]
opt = torch.optim.Adam(params, lr=3e-4, eps=1e-5)
obs, act = torch.randn(batch, obs_dim), torch.randn(batch, act_dim)
old_logp, adv, ret = torch.randn(batch) - 10, torch.randn(batch), torch.randn(batch)


def step(with_value):
    mean = actor(obs)
    dist = torch.distributions.Normal(mean, log_std.exp())
    ratio = (dist.log_prob(act).sum(-1) - old_logp).exp()
    pg = torch.max(-adv * ratio, -adv * ratio.clamp(0.8, 1.2)).mean()
    loss = pg + (0.5 * 0.5 * ((critic(obs).squeeze(-1) - ret) ** 2).mean() if with_value else 0.0)
    opt.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(params, 0.5)
    opt.step()


out = {}
for name, with_value in [("policy_only_ms", False), ("policy_and_value_ms", True)]:
    for _ in range(20):
        step(with_value)
    times = []
    for _ in range(200):
        t = time.perf_counter()
        step(with_value)
        times.append(time.perf_counter() - t)
    out[name] = 1e3 * sorted(times)[len(times) // 2]
print(json.dumps({"peer": f"pytorch {torch.__version__}", **out}))
