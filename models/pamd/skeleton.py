"""SMPL skeleton, rotations and forward kinematics in torch, matching runtime/src/motion.

The 151-float frame is [contact(4) | root(3) | 24 x rot6d(6)] in a z-up world (metres).
FK uses the neutral body-frame offsets (y-up, the values EDGE hard-codes); the world comes
from joint 0's global orientation, which already holds the y-up to z-up turn.
"""

import torch

JOINTS = 24
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
# Foot joints whose contact the frame carries: left ankle, right ankle, left toe, right toe.
FEET = [7, 8, 10, 11]
FRAME = 151
OFFSETS = [
    [0.0, 0.0, 0.0],
    [0.05858135, -0.08228004, -0.01766408],
    [-0.06030973, -0.09051332, -0.01354254],
    [0.00443945, 0.12440352, -0.03838522],
    [0.04345142, -0.38646945, 0.008037],
    [-0.04325663, -0.38368791, -0.00484304],
    [0.00448844, 0.1379564, 0.02682033],
    [-0.01479032, -0.42687458, -0.037428],
    [0.01905555, -0.4200455, -0.03456167],
    [-0.00226458, 0.05603239, 0.00285505],
    [0.04105436, -0.06028581, 0.12204243],
    [-0.03483987, -0.06210566, 0.13032329],
    [-0.0133902, 0.21163553, -0.03346758],
    [0.07170245, 0.11399969, -0.01889817],
    [-0.08295366, 0.11247234, -0.02370739],
    [0.01011321, 0.08893734, 0.05040987],
    [0.12292141, 0.04520509, -0.019046],
    [-0.11322832, 0.04685326, -0.00847207],
    [0.2553319, -0.01564902, -0.02294649],
    [-0.26012748, -0.01436928, -0.03126873],
    [0.26570925, 0.01269811, -0.00737473],
    [-0.26910836, 0.00679372, -0.00602676],
    [0.08669055, -0.01063603, -0.01559429],
    [-0.0887537, -0.00865157, -0.01010708],
]


def rot6d_to_matrix(d: torch.Tensor) -> torch.Tensor:
    """(..., 6) first two rows -> (..., 3, 3) by Gram-Schmidt (pytorch3d's convention)."""
    a1, a2 = d[..., :3], d[..., 3:]
    b1 = a1 / (a1.norm(dim=-1, keepdim=True) + 1e-8)
    a2 = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
    b2 = a2 / (a2.norm(dim=-1, keepdim=True) + 1e-8)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-2)


def matrix_to_quat(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 4) unit quaternions (w, x, y, z), w >= 0, differentiable."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    w = 0.5 * torch.sqrt(torch.clamp(1 + m00 + m11 + m22, min=1e-8))
    x = 0.5 * torch.sqrt(torch.clamp(1 + m00 - m11 - m22, min=1e-8))
    y = 0.5 * torch.sqrt(torch.clamp(1 - m00 + m11 - m22, min=1e-8))
    z = 0.5 * torch.sqrt(torch.clamp(1 - m00 - m11 + m22, min=1e-8))
    x = torch.copysign(x, m[..., 2, 1] - m[..., 1, 2])
    y = torch.copysign(y, m[..., 0, 2] - m[..., 2, 0])
    z = torch.copysign(z, m[..., 1, 0] - m[..., 0, 1])
    q = torch.stack([w, x, y, z], dim=-1)
    return q / q.norm(dim=-1, keepdim=True)


def split_frame(x: torch.Tensor):
    """(..., 151) -> contacts (..., 4), root (..., 3), rotations (..., 24, 3, 3)."""
    rot = rot6d_to_matrix(x[..., 7:].reshape(*x.shape[:-1], JOINTS, 6))
    return x[..., :4], x[..., 4:7], rot


def forward_kinematics(root: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
    """Root (..., 3) and local rotations (..., 24, 3, 3) -> joint positions (..., 24, 3)."""
    offsets = torch.tensor(OFFSETS, dtype=root.dtype, device=root.device)
    glob = [rot[..., 0, :, :]]
    pos = [root]
    for j in range(1, JOINTS):
        p = PARENTS[j]
        pos.append(pos[p] + torch.einsum("...ij,j->...i", glob[p], offsets[j]))
        glob.append(glob[p] @ rot[..., j, :, :])
    return torch.stack(pos, dim=-2)


def _compose(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a @ b for (..., 3, 3) as a sum of elementwise products."""
    return (a[..., :, :, None] * b[..., None, :, :]).sum(-2)


def foot_positions(root: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
    """Root (..., 3) and local rotations (..., 24, 3, 3) -> positions of the FEET joints
    (..., 4, 3), as `forward_kinematics` gives them but along the two leg chains only, with
    the 3 x 3 products written elementwise: in the refiner graph tract ran each small matmul
    as a packed matrix product, about 0.1 ms apiece, most of the graph's time."""
    offsets = torch.tensor(OFFSETS, dtype=root.dtype, device=root.device)
    glob = {0: rot[..., 0, :, :]}
    pos = {0: root}
    for j in (1, 2, 4, 5, 7, 8, 10, 11):
        p = PARENTS[j]
        pos[j] = pos[p] + (glob[p] * offsets[j]).sum(-1)
        if j not in FEET[2:]:  # the toes are the chains' ends
            glob[j] = _compose(glob[p], rot[..., j, :, :])
    return torch.stack([pos[j] for j in FEET], dim=-2)


def frame_positions(x: torch.Tensor) -> torch.Tensor:
    """Denormalised frames (..., 151) -> joint positions (..., 24, 3), z-up metres."""
    _, root, rot = split_frame(x)
    return forward_kinematics(root, rot)
