"""Writes crates/gsl-pointcloud/tests/fixtures/pointnet2_{weights.safetensors,input.npy,expected.npy}:
random weights (and random batch-norm statistics, so BN is exercised) for the SSG encoder, a
1,024-point cloud on the unit sphere's scale, and the 1,024-d feature a PyTorch forward
(scripts/pointnet2_reference.py, eval mode) gives for it.

    bench/peers/.venv/bin/pip install safetensors   # torch comes from bench/peers/run_sb3.sh
    bench/peers/.venv/bin/python scripts/make_pointnet2_fixture.py"""
import os
import sys

import numpy as np
import torch
from safetensors.torch import save_file

sys.path.insert(0, os.path.dirname(__file__))
from pointnet2_reference import Encoder  # noqa: E402

torch.manual_seed(5)
model = Encoder()
for m in model.modules():
    if isinstance(m, torch.nn.BatchNorm2d):
        m.running_mean.uniform_(-0.2, 0.2)
        m.running_var.uniform_(0.5, 1.5)
        m.weight.data.uniform_(0.5, 1.5)
        m.bias.data.uniform_(-0.1, 0.1)
model.eval()
rng = np.random.default_rng(11)
pts = rng.normal(size=(1024, 3)).astype(np.float32) * np.array([1.0, 0.5, 0.3], dtype=np.float32)
pts -= pts.mean(0)
pts /= np.linalg.norm(pts, axis=1).max()
with torch.no_grad():
    feat = model(torch.from_numpy(pts)).numpy()
out = "crates/gsl-pointcloud/tests/fixtures"
state = {k: v.contiguous() for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")}
save_file(state, f"{out}/pointnet2_weights.safetensors", metadata={"producer": "scripts/make_pointnet2_fixture.py"})
np.save(f"{out}/pointnet2_input.npy", pts)
np.save(f"{out}/pointnet2_expected.npy", feat.astype(np.float32))
print("feature norm", float(np.linalg.norm(feat)), "nonzero", int((feat > 0).sum()))
