"""Converts a PyTorch checkpoint of yanx27/Pointnet_Pointnet2_pytorch's `pointnet2_cls_ssg`
(e.g. log/classification/pointnet2_ssg_wo_normals/checkpoints/best_model.pth) to safetensors
that `gsl features --encoder pointnet2 --weights FILE` loads without renaming.

    python3 scripts/convert_pointnet2.py best_model.pth pointnet2_ssg.safetensors   # needs torch, safetensors"""
import sys

import torch
from safetensors.torch import save_file

src, dst = sys.argv[1], sys.argv[2]
ckpt = torch.load(src, map_location="cpu", weights_only=False)
state = ckpt.get("model_state_dict", ckpt)
state = {k.removeprefix("module."): v.float().contiguous() for k, v in state.items() if not k.endswith("num_batches_tracked")}
if state["sa1.mlp_convs.0.weight"].shape[1] != 3:
    sys.exit("this checkpoint was trained with normals (6 input channels); gsl encodes xyz only")
save_file(state, dst, metadata={"source": src, "sa1.npoint": "512", "sa1.radius": "0.2", "sa1.nsample": "32", "sa2.npoint": "128", "sa2.radius": "0.4", "sa2.nsample": "64"})
print(f"wrote {len(state)} tensors to {dst}")
