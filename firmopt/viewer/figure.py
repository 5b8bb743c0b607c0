"""Plotly figures of grasps: the 3-D scene, the certificate and the eps(mu) curve, per grasp.

One figure holds every grasp of a pool (a dropdown shows one at a time): the scene (the hand's
visual meshes where its description has them, its collision primitives otherwise; the object
translucent so the contacts show; contact points; friction cones at ``mu_nom`` and at ``v_beta``;
the palm frame), a table of the certificate, and ``eps(mu)`` with the prior's density,
``v_beta``, ``mu_nom`` and ``mu_star`` marked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..certificate import certify
from ..friction import Prior, check_beta
from ..prior_specs import parse_prior
from ..grasp import Grasp
from ..metrics import eps_curve
from ..wrench import ContactSet

__all__ = ["grasp_figure", "GraspScene", "scene_of", "CONE_COLORS"]

#: Colours of the friction cones at mu_nom and at v_beta.
CONE_COLORS = {"mu_nom": "#2ca02c", "v_beta": "#d62728"}
HAND_COLOR, OBJECT_COLOR, CONTACT_COLOR = "#7f8c9a", "#d9a55b", "#111111"


@dataclass
class GraspScene:
    """What can be drawn of one grasp record (``notes`` say what could not be, and why)."""

    grasp: Grasp
    object_mesh: Any = None  # trimesh.Trimesh in the object frame
    hand_meshes: list = field(default_factory=list)
    hand_kind: str = ""  # "visual meshes" | "collision primitives" | ""
    notes: list = field(default_factory=list)


def scene_of(grasp: Grasp, obj=None, hand=None, hands: dict | None = None) -> GraspScene:
    """Resolve the object (``grasp.object`` id) and hand (``grasp.hand``) of a record for drawing."""
    from ..objects import from_id

    scene = GraspScene(grasp)
    if obj is None and grasp.object:
        try:
            obj = from_id(grasp.object)
        except (ValueError, FileNotFoundError) as exc:
            scene.notes.append(f"object {grasp.object!r} not drawn: {exc}")
    if obj is not None:
        scene.object_mesh = obj.mesh
    if hand is None and grasp.hand:
        hand = _hand(grasp.hand, hands if hands is not None else {}, scene.notes)
    if hand is not None and grasp.q is not None:
        from ..robots.visuals import collision_meshes, visual_meshes

        try:
            scene.hand_meshes = visual_meshes(hand, grasp.q, grasp.palm_pose)
            scene.hand_kind = "visual meshes"
            if not scene.hand_meshes:
                scene.hand_meshes = collision_meshes(hand, grasp.q, grasp.palm_pose)
                scene.hand_kind = "collision primitives"
        except ValueError as exc:
            scene.notes.append(f"hand not drawn: {exc}")
    elif grasp.hand and grasp.q is None:
        scene.notes.append(f"hand {grasp.hand!r} not drawn: the record has no q")
    return scene


def _hand(name: str, cache: dict, notes: list):
    from .. import robots

    if name not in cache:
        try:
            cache[name] = robots.load(name)
        except (ValueError, FileNotFoundError, KeyError) as exc:
            cache[name] = None
            notes.append(f"hand {name!r} not drawn: {exc}")
    return cache[name]


# -- traces ------------------------------------------------------------------------------------


def _mesh3d(meshes, name, color, opacity, **kw):
    import plotly.graph_objects as go
    import trimesh

    m = trimesh.util.concatenate(meshes) if isinstance(meshes, list) else meshes
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], name=name, color=color,
                     opacity=opacity, showlegend=True, flatshading=False, hoverinfo="name",
                     lighting={"ambient": 0.55, "diffuse": 0.8, "specular": 0.15}, **kw)


def _cones(contacts: ContactSet, mu: float, height: float, sections: int = 24):
    """Friction cones (apex at the contact, along the inward normal, half-angle atan(mu)) as one mesh."""
    import trimesh

    parts = []
    a = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    r = mu * height
    for p, n, tx, ty in zip(contacts.points, contacts.normals, contacts.tx, contacts.ty):
        rim = p + height * n + r * (np.cos(a)[:, None] * tx + np.sin(a)[:, None] * ty)
        vertices = np.vstack([p, rim, p + height * n])
        k = np.arange(sections)
        side = np.column_stack([np.zeros(sections, int), 1 + k, 1 + (k + 1) % sections])
        cap = np.column_stack([np.full(sections, sections + 1), 1 + (k + 1) % sections, 1 + k])
        parts.append(trimesh.Trimesh(vertices, np.vstack([side, cap]), process=False))
    return parts


def _scene_traces(scene: GraspScene, mu_nom: float, v_beta: float) -> list:
    import plotly.graph_objects as go

    g, traces = scene.grasp, []
    size = float(np.ptp(scene.object_mesh.vertices, axis=0).max()) if scene.object_mesh is not None else \
        float(max(np.ptp(g.contacts.points, axis=0).max(), 0.02))
    if scene.hand_meshes:
        traces.append(_mesh3d(scene.hand_meshes, f"hand ({scene.hand_kind})", HAND_COLOR, 1.0))
    if scene.object_mesh is not None:
        traces.append(_mesh3d(scene.object_mesh, "object", OBJECT_COLOR, 0.35))
    height = 0.3 * size
    for key, mu in (("mu_nom", mu_nom), ("v_beta", v_beta)):
        traces.append(_mesh3d(_cones(g.contacts, mu, height), f"cones at {key} = {mu:.3g}", CONE_COLORS[key], 0.3))
    p = g.contacts.points
    names = list(g.contact_names) if g.contact_names else [f"contact {i}" for i in range(len(p))]
    traces.append(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="markers", name="contacts", text=names,
                               marker={"size": 5, "color": CONTACT_COLOR}, hoverinfo="text"))
    if g.palm_pose is not None:
        T, L = np.asarray(g.palm_pose), 0.5 * size
        for axis, color in zip(range(3), ("#e41a1c", "#4daf4a", "#377eb8")):
            end = T[:3, 3] + L * T[:3, axis]
            traces.append(go.Scatter3d(x=[T[0, 3], end[0]], y=[T[1, 3], end[1]], z=[T[2, 3], end[2]], mode="lines",
                                       line={"color": color, "width": 6}, name=f"palm {'xyz'[axis]}",
                                       legendgroup="palm", showlegend=axis == 0, hoverinfo="name"))
    return traces


def _table(grasp: Grasp, cert, prior: Prior, beta: float, notes: list):
    import plotly.graph_objects as go

    def f(x):
        return "inf" if isinstance(x, float) and math.isinf(x) else (f"{x:.4g}" if isinstance(x, float) else str(x))

    rows = [("grasp", grasp.id or "(no id)"), ("hand", grasp.hand or "-"), ("object", grasp.object or "-"),
            ("prior", prior.describe() if hasattr(prior, "describe") else str(prior)), ("beta", f(beta)),
            ("certified (eps_beta > 0)", "yes" if cert.certified else "no"), ("status", cert.status),
            ("eps(mu_nom)", f(cert.eps_nom)), ("eps_beta = eps(v_beta)", f(cert.eps_beta)),
            ("Q_beta = CVaR_beta(eps)", f(cert.q_beta)), ("l*(mu_nom)", f(cert.l_star)),
            ("l*(v_beta)", f(cert.l_star_beta)), ("v_beta = CVaR_beta(mu)", f(cert.v_beta)),
            ("mu* (critical friction)", f(cert.mu_star)), ("beta_c", f(cert.beta_c))]
    rows += [("note", n) for n in [*notes, *cert.notes]]
    return go.Table(header={"values": ["certificate", "value"], "align": "left", "fill": {"color": "#e8e8e8"}},
                    cells={"values": [[r[0] for r in rows], [r[1] for r in rows]], "align": "left", "height": 20},
                    columnwidth=[0.55, 0.45], name="certificate")


def _curve(grasp: Grasp, cert, prior: Prior, mu_nom: float, n_edges: int, n_points: int):
    import plotly.graph_objects as go

    ends = [mu_nom, cert.v_beta, float(prior.ppf(0.999))] + ([cert.mu_star] if math.isfinite(cert.mu_star) else [])
    mus = np.linspace(0.0, 1.15 * max(ends), n_points)
    eps = eps_curve(grasp.contacts, mus, n_edges=n_edges)
    fine = np.linspace(0.0, mus[-1], 20 * n_points)  # the density on a finer grid than the LPs
    density = np.gradient(np.asarray(prior.cdf(fine), dtype=float), fine)
    top = float(np.nanmax(np.abs(eps))) or 1.0
    traces = [go.Scatter(x=mus, y=eps, mode="lines", name="eps(mu)", line={"color": "#1f77b4", "width": 3}),
              go.Scatter(x=fine, y=density, mode="lines", name="prior density", fill="tozeroy",
                         line={"color": "#aaaaaa"}, opacity=0.5, yaxis="y2")]
    marks = [("v_beta", cert.v_beta, CONE_COLORS["v_beta"]), ("mu_nom", mu_nom, CONE_COLORS["mu_nom"])]
    if math.isfinite(cert.mu_star):
        marks.append(("mu*", cert.mu_star, "#9467bd"))
    for label, x, color in marks:
        traces.append(go.Scatter(x=[x, x], y=[-top, top], mode="lines", name=f"{label} = {x:.3g}",
                                 line={"color": color, "dash": "dash"}))
    return traces


def _title(grasp: Grasp, cert, prior: Prior, beta: float, k: int, n: int) -> str:
    """The figure title while grasp ``k`` of ``n`` is shown (the dropdown swaps it with the traces)."""
    what = " on ".join(x for x in (grasp.hand, grasp.object) if x)
    head = f"{grasp.id or f'grasp {k}'}" + (f" ({what})" if what else "") + (f", {k + 1} of {n}" if n > 1 else "")
    return f"{head}: {'certified' if cert.certified else 'not certified'} under prior {prior}, beta = {beta:g}"


def grasp_figure(
    grasps: Grasp | Sequence[Grasp],
    prior: Prior | str = "nominal",
    beta: float = 0.9,
    *,
    mu_nom: float = 0.7,
    n_edges: int = 8,
    obj=None,
    hand=None,
    n_points: int = 41,
):
    """One plotly figure of one grasp or several (a dropdown picks the grasp shown).

    Parameters
    ----------
    grasps : Grasp or sequence of Grasp
    prior, beta, mu_nom, n_edges
        The certificate's prior, confidence, nominal friction and cone edges (:func:`firmopt.certify`).
    obj, hand : optional
        The object and hand to draw for every grasp (default: from each record's ``object`` id and
        ``hand`` name; what cannot be resolved is left out and said in the table).
    n_points : int
        Frictions on the ``eps(mu)`` curve.
    """
    from plotly.subplots import make_subplots

    grasps = [grasps] if isinstance(grasps, Grasp) else list(grasps)
    if not grasps:
        raise ValueError("grasps is empty: nothing to draw")
    if not all(isinstance(g, Grasp) for g in grasps):
        raise TypeError("grasps must be a Grasp or a sequence of Grasp records")
    prior, beta = parse_prior(prior), check_beta(beta)
    fig = make_subplots(rows=2, cols=2, column_widths=[0.6, 0.4], row_heights=[0.6, 0.4],
                        specs=[[{"type": "scene", "rowspan": 2}, {"type": "table"}],
                               [None, {"type": "xy", "secondary_y": True}]],
                        horizontal_spacing=0.04, vertical_spacing=0.08)
    owner, hands, titles = [], {}, []
    for k, g in enumerate(grasps):
        scene = scene_of(g, obj, hand, hands)
        cert = certify(g, prior, beta, mu_nom=mu_nom, n_edges=n_edges)
        titles.append(_title(g, cert, prior, beta, k, len(grasps)))
        for t in _scene_traces(scene, mu_nom, cert.v_beta):
            fig.add_trace(t, row=1, col=1)
            owner.append(k)
        fig.add_trace(_table(g, cert, prior, beta, scene.notes), row=1, col=2)
        owner.append(k)
        for t in _curve(g, cert, prior, mu_nom, n_edges, n_points):
            fig.add_trace(t, row=2, col=2, secondary_y=t.yaxis == "y2")
            owner.append(k)
    owner = np.asarray(owner)
    for trace, k in zip(fig.data, owner):
        trace.visible = bool(k == 0)
    if len(grasps) > 1:
        buttons = [{"label": g.id or f"grasp {k}", "method": "update",
                    "args": [{"visible": (owner == k).tolist()}, {"title.text": titles[k]}]}
                   for k, g in enumerate(grasps)]
        fig.update_layout(updatemenus=[{"buttons": buttons, "x": 0.0, "y": 1.08, "xanchor": "left",
                                        "showactive": True}])
    fig.update_scenes(aspectmode="data", xaxis_title="x [m]", yaxis_title="y [m]", zaxis_title="z [m]")
    fig.update_xaxes(title_text="friction coefficient mu", row=2, col=2)
    fig.update_yaxes(title_text="eps(mu)", row=2, col=2, secondary_y=False)
    fig.update_yaxes(title_text="prior density", row=2, col=2, secondary_y=True, showgrid=False, rangemode="tozero")
    fig.update_layout(title={"text": titles[0], "x": 0.2 if len(grasps) > 1 else 0.02},
                      height=850, margin={"l": 10, "r": 10, "t": 70, "b": 70},
                      legend={"orientation": "h", "x": 0.0, "y": -0.07, "yanchor": "top"})
    return fig
