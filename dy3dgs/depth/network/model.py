"""A compact monocular depth network: a small U-Net that predicts relative inverse depth (disparity).

Stands in for Depth Anything V2 where its weights are absent. Like it, the output is affine-invariant
disparity: it is trained with a scale-and-shift-invariant loss (`losses.py`), so only the shape of the inverse
depth is meaningful; metres come from aligning it to the system's own map (`dy3dgs.depth.learned`).

Architecture (why so small: it must cost at most 15 ms per frame on 2 CPU cores): an encoder of five stride-2
stages (each a 3x3 stride-2 convolution and a 3x3 convolution, batch norm, ReLU) down to 1/32 of the input, and a
decoder that upsamples bilinearly, concatenates the encoder's skip at that scale and applies two 3x3
convolutions; a 3x3 head then gives one channel at half the input resolution, upsampled bilinearly to the
input size. The network runs at a fixed low internal resolution (`DepthNetConfig.input_width/height`, default
128x96) whatever the frame's size: `predict_disparity` resizes in and out.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

# RGB normalisation of the input (ImageNet statistics, as Depth Anything's preprocessing uses)
RGB_MEAN = (0.485, 0.456, 0.406)
RGB_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class DepthNetConfig:
    """Shape of the network. widths: channels of the five encoder stages (1/2 ... 1/32 of the input);
    input_width/height: the internal resolution the network runs at (px); frames are resized to it."""

    widths: tuple[int, ...] = (16, 24, 40, 64, 96)
    input_width: int = 128
    input_height: int = 96

    def to_dict(self) -> dict:
        return {**asdict(self), "widths": list(self.widths)}

    @classmethod
    def from_dict(cls, data: dict) -> "DepthNetConfig":
        return cls(widths=tuple(int(w) for w in data["widths"]), input_width=int(data["input_width"]),
                   input_height=int(data["input_height"]))


def _conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class DepthNet(nn.Module):
    """B x 3 x H x W RGB in [0, 1] -> B x 1 x H x W relative disparity (positive; larger = nearer).

    H and W must be multiples of 32 (the encoder halves them five times)."""

    def __init__(self, config: DepthNetConfig | None = None) -> None:
        super().__init__()
        self.config = config or DepthNetConfig()
        widths = self.config.widths
        self.register_buffer("mean", torch.tensor(RGB_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(RGB_STD).view(1, 3, 1, 1), persistent=False)
        self.encoder = nn.ModuleList()
        cin = 3
        for cout in widths:
            self.encoder.append(nn.Sequential(_conv(cin, cout, 2), _conv(cout, cout)))
            cin = cout
        self.decoder = nn.ModuleList()
        for skip in reversed(widths[:-1]):
            self.decoder.append(nn.Sequential(_conv(cin + skip, skip), _conv(skip, skip)))
            cin = skip
        self.head = nn.Conv2d(cin, 1, 3, 1, 1)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        h, w = rgb.shape[-2:]
        x = (rgb - self.mean) / self.std
        skips = []
        for stage in self.encoder:
            x = stage(x)
            skips.append(x)
        for stage, skip in zip(self.decoder, reversed(skips[:-1])):
            x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
            x = stage(torch.cat([x, skip], dim=1))
        # softplus keeps the disparity positive, which the scale alignment downstream needs (1 / disparity)
        out = F.softplus(self.head(x))
        return F.interpolate(out, size=(h, w), mode="bilinear", align_corners=False)


def parameter_count(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())
