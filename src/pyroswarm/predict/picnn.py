"""Fully convolutional partially input-convex networks (Amos, Xu, Kolter 2017, "Input Convex Neural
Networks", the PICNN of section 3.2), as the spread predictors Convex-NN-S and Convex-NN-SQ.

Two paths. The u path sees the features x and is an ordinary ReLU CNN. The z path carries the convex
input y (Convex-NN-SQ: the quench map q; Convex-NN-S: the fire-state maps burning and burned):

    z_1     = relu( Wy_0 * (y . gy_0(u_0)) + Wu_0 * u_0 )
    z_{k+1} = relu( Wz_k * (z_k . relu(gz_k(u_k))) + Wy_k * (y . gy_k(u_k)) + Wu_k * u_k )

with * a 3x3 convolution, . the elementwise product, Wz_k >= 0 (kept so by projection after each
optimizer step) and relu convex and nondecreasing. Each pre-activation is affine in y plus a
nonnegative combination of convex functions of y, so every z_k, and the output z_L, is convex in y for
any x. For fixed x the whole network is the LP epigraph z_{k+1} >= A_k z_k + B_k y + c_k, z >= 0,
which the planner embeds exactly (see `pyroswarm.predict.export`).

The output z_L >= 0, one channel, is the predicted probability that a cell burns at t+1 (trained to
be calibrated, see `train.loss`); the burn cost is C_t+1 = sum value x z_L.
"""

from __future__ import annotations

import torch
from torch import nn


class ConvPICNN(nn.Module):
    """x: [B, in_x, H, W] features; y: [B, in_y, H, W] convex input. forward -> (z [B, H, W], s [B, H, W])
    with s the last pre-activation (z = relu(s))."""

    def __init__(self, in_x: int, in_y: int, hidden_u: int = 32, hidden_z: int = 4, layers: int = 2):
        super().__init__()
        if layers < 1:
            raise ValueError(f"layers must be >= 1, got {layers}")
        self.in_x, self.in_y, self.hidden_u, self.hidden_z, self.layers = in_x, in_y, hidden_u, hidden_z, layers
        self.u = nn.ModuleList(
            [nn.Conv2d(in_x if k == 0 else hidden_u, hidden_u, 3, padding=1) for k in range(layers - 1)]
        )
        u_ch = [in_x] + [hidden_u] * (layers - 1)
        out_ch = [hidden_z] * (layers - 1) + [1]
        self.wy = nn.ModuleList([nn.Conv2d(in_y, out_ch[k], 3, padding=1, bias=False) for k in range(layers)])
        self.gy = nn.ModuleList([nn.Conv2d(u_ch[k], in_y, 1) for k in range(layers)])
        self.wu = nn.ModuleList([nn.Conv2d(u_ch[k], out_ch[k], 3, padding=1) for k in range(layers)])
        self.wz = nn.ModuleList([nn.Conv2d(hidden_z, out_ch[k], 3, padding=1, bias=False) for k in range(1, layers)])
        self.gz = nn.ModuleList([nn.Conv2d(u_ch[k], hidden_z, 1) for k in range(1, layers)])
        with torch.no_grad():
            for w in self.wz:
                w.weight.abs_().mul_(0.5)
            for g in self.gy:  # start with y passed through (gate ~ 1)
                g.bias.fill_(1.0)

    def project(self) -> None:
        """Keep the convex path's weights nonnegative (call after each optimizer step)."""
        with torch.no_grad():
            for w in self.wz:
                w.weight.clamp_(min=0.0)

    def features(self, x: torch.Tensor) -> list[torch.Tensor]:
        us = [x]
        for conv in self.u:
            us.append(torch.relu(conv(us[-1])))
        return us

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        us = self.features(x)
        z = None
        s = None
        for k in range(self.layers):
            s = self.wy[k](y * self.gy[k](us[k])) + self.wu[k](us[k])
            if k > 0:
                s = s + self.wz[k - 1](z * torch.relu(self.gz[k - 1](us[k])))
            z = torch.relu(s)
        return z[:, 0], s[:, 0]

    def config(self) -> dict:
        return {
            "in_x": self.in_x,
            "in_y": self.in_y,
            "hidden_u": self.hidden_u,
            "hidden_z": self.hidden_z,
            "layers": self.layers,
        }
