"""The contact model of synthesis as CasADi SX: fingertip spheres on an SDF -> contacts and wrenches.

A fingertip contact sphere touches the object where its centre's signed distance equals its
radius; the contact point is the centre projected onto the surface along the SDF gradient, the
inward normal the negated unit gradient, and the friction cone's primitive wrenches follow
``firmopt.wrench``'s convention and tangent rule, so the program and the certifier build the same
wrench space from the same contacts.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from firmopt.wrench import Convention, tangent_from_reference

__all__ = ["contact_wrenches", "NORM_EPS"]

#: Added to squared norms before a square root in the contact model (the SDF gradient's and the
#: tangent's), so the expressions and their gradients stay finite everywhere.
NORM_EPS = 1e-16


def contact_wrenches(n_tips: int, convention: Convention) -> ca.Function:
    """SX function ``(c, d, g, mu, a) -> (W, points, normals)`` of the contact model.

    For fingertip sphere centres ``c`` (3 x n_tips), the object's SDF values ``d`` and gradients
    ``g`` there and reference axes ``a``: the contact point is the centre projected onto the
    surface, ``p = c - d g/|g|``, the inward normal ``n = -g/|g|``, the tangents those of
    :func:`firmopt.wrench.tangent_from_reference` (the reference axis is a parameter fixed per
    solve), and ``W`` the primitive wrenches of ``firmopt.wrench`` for ``convention`` (its edges,
    normalization and torque scale; torques about the object frame's origin, contact-major
    columns ``i * n_edges + j``).
    """
    c = ca.SX.sym("c", 3, n_tips)
    d = ca.SX.sym("d", n_tips)
    g = ca.SX.sym("g", 3, n_tips)
    mu = ca.SX.sym("mu")
    a = ca.SX.sym("a", 3, n_tips)
    ang = 2.0 * np.pi * np.arange(convention.n_edges) / convention.n_edges
    scale = 1.0 if convention.normalization == "unit_normal" else 1.0 / ca.sqrt(1.0 + mu * mu)
    cols, points, normals = [], [], []
    for i in range(n_tips):
        gi = g[:, i] / ca.sqrt(ca.sumsqr(g[:, i]) + NORM_EPS)
        p = c[:, i] - d[i] * gi
        n = -gi
        tx = tangent_from_reference(a[:, i], n, eps=NORM_EPS)
        ty = ca.cross(n, tx)
        for th in ang:
            f = n + mu * (math.cos(th) * tx + math.sin(th) * ty)
            cols.append(scale * ca.vertcat(f, convention.torque_scale * ca.cross(p, f)))
        points.append(p)
        normals.append(n)
    return ca.Function(
        "grasp_wrenches", [c, d, g, mu, a], [ca.horzcat(*cols), ca.horzcat(*points), ca.horzcat(*normals)],
        ["c", "d", "g", "mu", "a"], ["W", "points", "normals"], {"cse": True},
    )
