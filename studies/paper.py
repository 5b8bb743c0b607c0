"""The numbers the FIRMGrasp paper reports, keyed by the LaTeX label of the table or section.

Quoted verbatim (fractions as reported, rounded as printed) so that every ``summary.md`` can put
what our pipeline measures next to them. Nothing in the studies reads these values except to
print them: no setting is chosen or tuned from them.
"""

from __future__ import annotations

__all__ = [
    "AGGREGATE",
    "FRICTION_SENSITIVE",
    "MAIN_RESULTS",
    "SYNTHESIS",
    "PREDICTIVE",
    "PREDICTIVE_QUARTILES",
    "SIM_EXEC",
    "HW_2X2",
    "DRKCERT",
    "DRKEXEC",
    "CROSSCORPUS",
    "OBJECT_ALIASES",
    "paper_object",
]

#: ``tab:aggregate``: Pearson r by metric pair and hand (1,599 grasps: 800 LEAP, 799 Allegro).
AGGREGATE: dict[str, dict[str, float]] = {
    "eps_nom vs l_star": {"leap": 0.62, "allegro": 0.62, "combined": 0.60},
    "eps_beta[nominal] vs eps_nom": {"leap": 0.95, "allegro": 0.95, "combined": 0.95},
    "eps_beta[nominal] vs l_star": {"leap": 0.72, "allegro": 0.71, "combined": 0.69},
    "eps_beta[adverse] vs eps_nom": {"leap": 0.38, "allegro": 0.30, "combined": 0.32},
    "eps_beta[adverse] vs l_star": {"leap": 0.57, "allegro": 0.52, "combined": 0.52},
}

#: ``ssec:divergence``: fraction of nominally force-closed grasps that lose closure under the
#: adverse prior at beta = 0.9 (849 of 1,599), per hand and for the objects the text names.
FRICTION_SENSITIVE: dict[str, float] = {
    "combined": 0.53, "leap": 0.57, "allegro": 0.49,
    "sphere": 0.05, "tennis_ball": 0.13, "mustard_bottle": 0.86, "potted_meat_can": 0.80,
}

#: ``tab:main_results`` (RealHand L6, one representative grasp per object).
MAIN_RESULTS: dict[str, dict[str, float]] = {
    "cube": {"n_c": 5, "eps_nom": 0.0075, "l_star": 0.0211, "eps_0.5": 0.0083, "eps_0.8": 0.0076, "eps_0.9": 0.0072,
             "eps_0.95": 0.0067, "eps_adv_0.9": -0.0003, "beta_c": 0.85},
    "box": {"n_c": 5, "eps_nom": 0.0099, "l_star": 0.0268, "eps_0.5": 0.0103, "eps_0.8": 0.0090, "eps_0.9": 0.0082,
            "eps_0.95": 0.0075, "eps_adv_0.9": -0.0001, "beta_c": 0.87},
    "cylinder": {"n_c": 5, "eps_nom": 0.0078, "l_star": 0.0266, "eps_0.5": 0.0085, "eps_0.8": 0.0078, "eps_0.9": 0.0073,
                 "eps_0.95": 0.0069, "eps_adv_0.9": 0.0010, "beta_c": 1.00},
    "potted_meat_can": {"n_c": 5, "eps_nom": 0.0089, "l_star": 0.0307, "eps_0.5": 0.0100, "eps_0.8": 0.0092,
                        "eps_0.9": 0.0085, "eps_0.95": 0.0079, "eps_adv_0.9": 0.0003, "beta_c": 0.99},
    "mustard_bottle": {"n_c": 5, "eps_nom": 0.0081, "l_star": 0.0259, "eps_0.5": 0.0086, "eps_0.8": 0.0077,
                       "eps_0.9": 0.0071, "eps_0.95": 0.0065, "eps_adv_0.9": -0.0036, "beta_c": 0.46},
    "tomato_soup_can": {"n_c": 5, "eps_nom": 0.0091, "l_star": 0.0328, "eps_0.5": 0.0099, "eps_0.8": 0.0087,
                        "eps_0.9": 0.0080, "eps_0.95": 0.0075, "eps_adv_0.9": 0.0003, "beta_c": 0.97},
    "tennis_ball": {"n_c": 5, "eps_nom": 0.0070, "l_star": 0.0294, "eps_0.5": 0.0075, "eps_0.8": 0.0066,
                    "eps_0.9": 0.0061, "eps_0.95": 0.0057, "eps_adv_0.9": 0.0010, "beta_c": 1.00},
}

#: ``tab:synthesis`` (combined LEAP and Allegro, adverse prior, beta = 0.9) and ``ssec:synth_objective``.
SYNTHESIS: dict[str, dict[str, float]] = {
    "risk_min_weight": {"sensitive": 72, "n": 125, "fraction": 0.576, "median_eps_beta": -0.00119, "solve_s": 19.3,
                        "fraction_leap": 0.754},
    "min_weight": {"sensitive": 86, "n": 127, "fraction": 0.677, "median_eps_beta": -0.00322, "solve_s": 14.9,
                   "fraction_leap": 0.873},
}

#: ``tab:predictive`` (shake n = 302, pick n = 51; mu in {0.2, 0.3, 0.4}) and ``sssec:realizedrobust``.
PREDICTIVE: dict[str, dict[str, float]] = {
    "eps_beta": {"shake_auc": 0.629, "shake_rho": 0.25, "pick_auc": 0.78, "pick_rho": 0.55},
    "l_star": {"shake_auc": 0.578, "shake_rho": 0.14, "pick_auc": 0.75, "pick_rho": 0.50},
    "eps_nom": {"shake_auc": 0.534, "shake_rho": 0.05, "pick_auc": 0.67, "pick_rho": 0.33},
    "oracle": {"shake_auc": 0.639},
    # fraction of paired bootstrap resamples in which eps_beta's AUC exceeds the other predictor's
    "bootstrap_above": {"l_star": 0.979, "eps_nom": 1.0},
    "n": {"shake_attempted": 641, "shake_established": 302, "pick_attempted": 105, "pick_established": 51},
}

#: Lowest and highest quartile bins (``sssec:realizedrobust``, ``sssec:pickcompanion``).
PREDICTIVE_QUARTILES: dict[str, tuple[float, float]] = {
    "shake eps_beta": (0.34, 0.64), "shake eps_nom": (0.50, 0.50),
    "pick eps_beta": (0.25, 0.88), "pick eps_nom low": (0.40, float("nan")),
}

#: ``tab:sim_exec``: attempted, grip, shake hold, lift grip, lift held per object (LEAP, mu = 0.7).
SIM_EXEC: dict[str, tuple[int, int, int, int, int]] = {
    "cube": (100, 36, 31, 4, 4),
    "box": (98, 45, 43, 7, 7),
    "cylinder": (100, 57, 52, 10, 10),
    "master_chef_can": (96, 52, 49, 7, 7),
    "mustard_bottle": (82, 33, 27, 5, 5),
    "potted_meat_can": (98, 28, 26, 4, 4),
    "tennis_ball": (67, 51, 51, 14, 14),
}

#: ``tab:hw_2x2``: n and retention at mu = 0.2, 0.3, 0.4, 0.7.
HW_2X2: dict[str, dict] = {
    "high": {"n": 109, "rates": {0.2: 0.41, 0.3: 0.57, 0.4: 0.69, 0.7: 0.93}},
    "low": {"n": 44, "rates": {0.2: 0.32, 0.3: 0.36, 0.4: 0.50, 0.7: 0.96}},
}

#: ``tab:drkcert``: lift success by certification.
DRKCERT: dict[str, dict] = {
    "certified": {"n": 27, "rates": {0.7: 1.00, 0.4: 0.89, 0.3: 0.81, 0.2: 0.70}},
    "nominal_only": {"n": 24, "rates": {0.7: 1.00, 0.4: 0.50, 0.3: 0.42, 0.2: 0.25}},
}

#: ``tab:drkexec``: grasps, lifted, success at mu = 0.7, 0.4, 0.3, 0.2 per object.
DRKEXEC: dict[str, tuple] = {
    "cube": (15, 4, 1.00, 1.00, 1.00, 1.00),
    "box": (15, 7, 1.00, 0.71, 0.57, 0.57),
    "cylinder": (15, 10, 1.00, 0.60, 0.40, 0.20),
    "master_chef_can": (15, 7, 1.00, 0.43, 0.29, 0.29),
    "mustard_bottle": (15, 5, 1.00, 0.40, 0.40, 0.00),
    "potted_meat_can": (15, 4, 1.00, 1.00, 1.00, 0.50),
    "tennis_ball": (15, 14, 1.00, 0.86, 0.86, 0.79),
    "total": (105, 51, 1.00, 0.71, 0.63, 0.49),
}

#: ``tab:crosscorpus``: dataset, hand, N, certified fraction (nominal, adverse).
CROSSCORPUS: list[tuple[str, str, int, float, float]] = [
    ("FRoGGeR", "leap", 800, 0.994, 0.429),
    ("FRoGGeR", "allegro", 799, 1.000, 0.509),
    ("DexGraspNet", "shadow", 400, 0.332, 0.038),
]

#: Our object names -> the paper's (the YCB mesh folders and the primitive stand-ins).
OBJECT_ALIASES: dict[str, str] = {
    "006_mustard_bottle": "mustard_bottle",
    "002_master_chef_can": "master_chef_can",
    "005_tomato_soup_can": "tomato_soup_can",
    "010_potted_meat_can": "potted_meat_can",
    "056_tennis_ball": "tennis_ball",
}


def paper_object(name: str) -> str:
    """The paper's name for one of our objects (YCB folder names map to the short names)."""
    return OBJECT_ALIASES.get(name, name)
