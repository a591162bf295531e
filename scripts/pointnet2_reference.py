"""PointNet++ SSG classification network (Qi et al. 2017) in PyTorch, with the module and
parameter names of yanx27/Pointnet_Pointnet2_pytorch's `pointnet2_cls_ssg` (so its state_dict
keys are the same), but with deterministic sampling: farthest-point sampling starts at index 0
(as the original CUDA kernel) where yanx27 starts at a random index. Distances are computed as
((a - b) ** 2).sum() like our Rust code. Used to make the parity fixture; not part of gsl."""
import torch
import torch.nn as nn
import torch.nn.functional as F


def fps(xyz, npoint):  # xyz [N, 3] -> indices [npoint]
    n = xyz.shape[0]
    idx = torch.zeros(npoint, dtype=torch.long)
    dist = torch.full((n,), float("inf"))
    far = 0
    for i in range(npoint):
        idx[i] = far
        d = ((xyz - xyz[far]) ** 2).sum(-1)
        dist = torch.minimum(dist, d)
        far = int(torch.argmax(dist))
    return idx


def ball_query(radius, nsample, xyz, centres):  # -> [S, nsample]
    d = ((centres[:, None, :] - xyz[None, :, :]) ** 2).sum(-1)
    out = []
    for row in d:
        inside = torch.nonzero(row <= radius * radius).flatten()[:nsample]
        pad = inside[0].repeat(nsample - len(inside))
        out.append(torch.cat([inside, pad]))
    return torch.stack(out)


class PointNetSetAbstraction(nn.Module):
    def __init__(self, npoint, radius, nsample, in_channel, mlp, group_all):
        super().__init__()
        self.npoint, self.radius, self.nsample, self.group_all = npoint, radius, nsample, group_all
        self.mlp_convs, self.mlp_bns = nn.ModuleList(), nn.ModuleList()
        last = in_channel
        for out in mlp:
            self.mlp_convs.append(nn.Conv2d(last, out, 1))
            self.mlp_bns.append(nn.BatchNorm2d(out))
            last = out

    def forward(self, xyz, points):  # single cloud: xyz [N, 3], points [N, C] or None
        if self.group_all:
            new_xyz = torch.zeros(1, 3)
            grouped = xyz[None]
            feats = points[None] if points is not None else None
        else:
            new_xyz = xyz[fps(xyz, self.npoint)]
            idx = ball_query(self.radius, self.nsample, xyz, new_xyz)
            grouped = xyz[idx] - new_xyz[:, None, :]
            feats = points[idx] if points is not None else None
        x = grouped if feats is None else torch.cat([grouped, feats], -1)  # [S, K, C]
        x = x.permute(2, 1, 0)[None]  # [1, C, K, S] as yanx27
        for conv, bn in zip(self.mlp_convs, self.mlp_bns):
            x = F.relu(bn(conv(x)))
        x = torch.max(x, 2)[0][0]  # [C', S]
        return new_xyz, x.T


class Encoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.sa1 = PointNetSetAbstraction(512, 0.2, 32, 3, [64, 64, 128], False)
        self.sa2 = PointNetSetAbstraction(128, 0.4, 64, 128 + 3, [128, 128, 256], False)
        self.sa3 = PointNetSetAbstraction(None, None, None, 256 + 3, [256, 512, 1024], True)

    def forward(self, xyz):
        l1_xyz, l1 = self.sa1(xyz, None)
        l2_xyz, l2 = self.sa2(l1_xyz, l1)
        _, l3 = self.sa3(l2_xyz, l2)
        return l3[0]  # the 1024-d global feature
