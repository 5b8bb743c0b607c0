"""Placement layouts of k rigid frames and their converters, placement gradients, Coal transforms.

Three layouts carry the same placements (position ``t`` and rotation ``R`` of each frame):

* positions (k, 3) and rotations (k, 3, 3): what numeric code uses;
* the FK layout of :func:`firmopt.robots.casadi_fk`: positions (3, k) side by side and rotations
  (3, 3k) side by side (``R_i`` is ``rotations[:, 3 i:3 i + 3]``);
* homogeneous matrices (k, 4, 4).
"""

from __future__ import annotations

import numpy as np

__all__ = ["from_fk_layout", "to_fk_layout", "from_homogeneous", "positions_rotations", "placement_gradients",
           "coal_transform"]


def from_fk_layout(p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (k, 3) and rotations (k, 3, 3) from the FK layout ``p`` (3, k), ``R`` (3, 3k)."""
    n = p.shape[1]
    return p.T, R.reshape(3, n, 3).transpose(1, 0, 2)


def to_fk_layout(positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The FK layout (3, k), (3, 3k) of positions (k, 3) and rotations (k, 3, 3)."""
    positions, rotations = np.asarray(positions), np.asarray(rotations)
    return positions.T, rotations.transpose(1, 0, 2).reshape(3, -1)


def from_homogeneous(placements) -> tuple[np.ndarray, np.ndarray]:
    """Positions (k, 3) and rotations (k, 3, 3) of homogeneous matrices (k, 4, 4)."""
    T = np.asarray(placements, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"placements must have shape (k, 4, 4), got {T.shape}")
    return T[:, :3, 3], T[:, :3, :3]


def positions_rotations(placements=None, positions=None, rotations=None) -> tuple[np.ndarray, np.ndarray]:
    """Finite positions (k, 3) and rotations (k, 3, 3) from any of the three layouts.

    Pass ``placements`` (k, 4, 4), or ``positions`` and ``rotations`` as (k, 3)/(k, 3, 3) or in the
    FK layout (3, k)/(3, 3k).

    Raises
    ------
    ValueError
        Shapes that match no layout, or NaN/inf entries.
    """
    if placements is not None:
        positions, rotations = from_homogeneous(placements)
    else:
        positions = np.asarray(positions, dtype=float)
        rotations = np.asarray(rotations, dtype=float)
        if positions.ndim == 2 and positions.shape[0] == 3 and rotations.shape == (3, 3 * positions.shape[1]):
            positions, rotations = from_fk_layout(positions, rotations)
        if positions.ndim != 2 or positions.shape[1] != 3 or rotations.shape != (len(positions), 3, 3):
            raise ValueError(
                "positions/rotations must be (k, 3)/(k, 3, 3) or the FK layout (3, k)/(3, 3k), "
                f"got {positions.shape}/{rotations.shape}"
            )
    if not (np.isfinite(positions).all() and np.isfinite(rotations).all()):
        raise ValueError("shape placements contain NaN or inf values")
    return positions, rotations


def placement_gradients(normals: np.ndarray, points: np.ndarray, positions: np.ndarray, rotations: np.ndarray):
    """Gradients of ``normals . x`` at the points ``x = R a + t`` of k rigid placements (``a`` fixed).

    ``d/dt = n`` and ``d/dR[a, b] = n[a] (R^T (x - t))[b]``: (k, 3) and (k, 3, 3) arrays, the
    first-order change of a distance whose witness point ``x`` moves with the placement (exact
    wherever the witness point is unique).
    """
    local = np.einsum("kba,kb->ka", rotations, points - positions)  # R^T (x - t)
    return normals, normals[:, :, None] * local[:, None, :]


def coal_transform(position: np.ndarray, rotation: np.ndarray):
    """``coal.Transform3s`` of one placement."""
    import coal

    return coal.Transform3s(rotation, position)
