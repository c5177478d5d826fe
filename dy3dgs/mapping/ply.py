"""The map as a standard 3DGS PLY, the layout the original 3D Gaussian Splatting code writes and splat viewers open.

One `vertex` element, binary little endian, float32 properties in this order:
x y z nx ny nz f_dc_0 f_dc_1 f_dc_2 opacity scale_0 scale_1 scale_2 rot_0 rot_1 rot_2 rot_3
with the stored (pre-activation) values: opacity is a logit, scales are log metres, rot is a wxyz quaternion, and
f_dc is the degree-0 spherical-harmonic coefficient (colour = 0.5 + C0 * f_dc, C0 = 0.28209...). Normals are 0,
as 3DGS writes them. This map has no view-dependent colour, so no f_rest_* properties are written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dy3dgs.errors import Dy3dgsError

SH_C0 = 0.28209479177387814
PROPERTIES = ("x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity",
              "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3")


def gaussians_to_arrays(gaussians) -> dict[str, np.ndarray]:
    """A `GaussianMap` -> means (N,3), log_scales (N,3), quats (N,4) wxyz, opacity_logits (N,), colors (N,3)."""
    import torch

    with torch.no_grad():
        return {
            "means": gaussians.means.detach().numpy().astype(np.float32),
            "log_scales": gaussians.log_scales.detach().numpy().astype(np.float32),
            "quats": gaussians.quats.detach().numpy().astype(np.float32),
            "opacity_logits": gaussians.opacity_logits.detach().numpy().astype(np.float32),
            "colors": torch.sigmoid(gaussians.color_logits).detach().numpy().astype(np.float32),
        }


def write_ply(path, gaussians) -> Path:
    """Write a `GaussianMap` (or the dict of `gaussians_to_arrays`) to `path` as a 3DGS PLY; returns the path."""
    arrays = gaussians if isinstance(gaussians, dict) else gaussians_to_arrays(gaussians)
    n = len(arrays["means"])
    table = np.zeros((n, len(PROPERTIES)), dtype="<f4")
    table[:, 0:3] = arrays["means"]
    table[:, 6:9] = (arrays["colors"] - 0.5) / SH_C0
    table[:, 9] = arrays["opacity_logits"]
    table[:, 10:13] = arrays["log_scales"]
    table[:, 13:17] = arrays["quats"]
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {n}"]
    header += [f"property float {name}" for name in PROPERTIES]
    header += ["end_header"]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(table.tobytes())
    tmp.replace(path)
    return path


_PLY_TYPES = {"float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8", "uchar": "u1", "uint8": "u1",
              "char": "i1", "int8": "i1", "short": "<i2", "int16": "<i2", "ushort": "<u2", "uint16": "<u2",
              "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4"}


def read_ply(path) -> dict[str, np.ndarray]:
    """Read a binary little-endian 3DGS PLY -> means (N,3), log_scales (N,3), quats (N,4) wxyz,
    opacity_logits (N,), colors (N,3) (from f_dc), plus every raw property under `properties`."""
    path = Path(path)
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            raise Dy3dgsError(f"{path} is not a PLY file (first line is not 'ply')")
        count, fields, fmt = None, [], None
        while True:
            line = f.readline()
            if not line:
                raise Dy3dgsError(f"{path}: PLY header has no end_header line")
            words = line.decode("ascii").split()
            if not words:
                continue
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                if words[1] != "vertex":
                    raise Dy3dgsError(f"{path}: unexpected PLY element {words[1]!r}; a 3DGS PLY has only 'vertex'")
                count = int(words[2])
            elif words[0] == "property":
                if words[1] == "list" or words[1] not in _PLY_TYPES:
                    raise Dy3dgsError(f"{path}: unsupported PLY property {' '.join(words[1:])!r}")
                fields.append((words[2], _PLY_TYPES[words[1]]))
            elif words[0] == "end_header":
                break
        if fmt != "binary_little_endian":
            raise Dy3dgsError(f"{path}: PLY format {fmt!r}; only binary_little_endian 3DGS files are read")
        data = np.frombuffer(f.read(), dtype=np.dtype(fields), count=count)
    names = [name for name, _ in fields]
    missing = [p for p in PROPERTIES if p not in names and not p.startswith("n")]
    if missing:
        raise Dy3dgsError(f"{path}: not a 3DGS PLY, missing properties {', '.join(missing)}")

    def cols(*keys):
        return np.stack([data[k].astype(np.float32) for k in keys], axis=-1)

    return {
        "means": cols("x", "y", "z"),
        "log_scales": cols("scale_0", "scale_1", "scale_2"),
        "quats": cols("rot_0", "rot_1", "rot_2", "rot_3"),
        "opacity_logits": data["opacity"].astype(np.float32),
        "colors": 0.5 + SH_C0 * cols("f_dc_0", "f_dc_1", "f_dc_2"),
        "properties": {name: np.array(data[name]) for name in names},
    }


def renderable_from_ply(path) -> dict:
    """A 3DGS PLY as a renderer's inputs (`Renderer.rasterize`): means (N,3), quats (N,4) wxyz as stored (the
    renderers normalise them), scales (N,3) metres, opacities (N,), colors (N,3) in [0,1], as torch tensors."""
    import torch

    ply = read_ply(path)
    return {"means": torch.from_numpy(ply["means"]), "quats": torch.from_numpy(ply["quats"]),
            "scales": torch.exp(torch.from_numpy(ply["log_scales"])),
            "opacities": torch.sigmoid(torch.from_numpy(ply["opacity_logits"])),
            "colors": torch.from_numpy(np.clip(ply["colors"], 0, 1))}
