"""Prior specifications: the one syntax that turns text and JSON into friction priors.

Every option, record and config that names a prior (``--prior``, ``--priors``, a pool's
``prior`` field, a study's ``priors``) goes through :func:`parse_prior` (one spec) or
:func:`parse_priors` (several in one option, split by :func:`split_prior_specs`). The forms: a
preset name (:data:`firmopt.friction.PRESETS`), a compact ``"kind:a,b"`` string
(:data:`COMPACT_FORMS`) or a JSON object as :meth:`firmopt.friction.Prior.to_dict` writes it
(:func:`prior_from_dict`, fields in :data:`PRIOR_FIELDS`).
"""

from __future__ import annotations

import json
import math
from typing import Sequence

from .friction import PRESETS, Empirical, FromScipy, Mixture, Normal, PointMass, Prior, Uniform

__all__ = ["PRIOR_FIELDS", "COMPACT_FORMS", "PRIOR_SPEC_HELP", "prior_from_dict", "parse_prior", "split_prior_specs",
           "parse_priors"]


#: The fields of each :meth:`Prior.to_dict` description (``"type"`` aside); ``args``/``kwds`` of
#: ``"scipy"`` are optional.
PRIOR_FIELDS: dict[str, tuple[str, ...]] = {
    "normal": ("mean", "std"),
    "uniform": ("low", "high"),
    "point": ("value",),
    "empirical": ("samples",),
    "mixture": ("components",),
    "scipy": ("name",),
}


def prior_from_dict(d: dict) -> Prior:
    """Rebuild a prior from :meth:`Prior.to_dict` output.

    Raises
    ------
    ValueError
        If ``d`` is not a dict, its ``type`` is unknown, a field of that type is missing (the
        message names it) or a value is out of range.
    """
    if not isinstance(d, dict) or "type" not in d:
        raise ValueError(f"a prior description must be a dict with a 'type' key, got {d!r}")
    kind = d["type"]
    if kind not in PRIOR_FIELDS:
        raise ValueError(f"unknown prior type {kind!r}; expected one of {', '.join(PRIOR_FIELDS)}")
    missing = [f for f in PRIOR_FIELDS[kind] if f not in d]
    if missing:
        raise ValueError(
            f"prior of type {kind!r} is missing the field {missing[0]!r} "
            f"(fields: {', '.join(PRIOR_FIELDS[kind])}), got {d!r}"
        )
    if kind == "normal":
        return Normal(d["mean"], d["std"])
    if kind == "uniform":
        return Uniform(d["low"], d["high"])
    if kind == "point":
        return PointMass(d["value"])
    if kind == "empirical":
        if isinstance(d["samples"], (str, bytes, dict)) or not hasattr(d["samples"], "__len__"):
            raise ValueError(f"prior field 'samples' must be a list of numbers >= 0, got {d['samples']!r}")
        try:
            return Empirical(d["samples"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"prior field 'samples' must be a list of numbers >= 0 ({exc}), got {d['samples']!r}") from None
    if kind == "mixture":
        comps = d["components"]
        if not isinstance(comps, (list, tuple)) or not all(isinstance(c, (list, tuple)) and len(c) == 2 for c in comps):
            raise ValueError(f"prior field 'components' must be a list of [weight, prior] pairs, got {comps!r}")
        return Mixture([(w, prior_from_dict(p)) for w, p in comps])
    return _scipy_prior(d)


def _scipy_prior(d: dict) -> Prior:
    from scipy import stats

    name, args, kwds = d["name"], d.get("args", []), d.get("kwds", {})
    dist = getattr(stats, name, None) if isinstance(name, str) else None
    if not isinstance(dist, stats.rv_continuous):
        raise ValueError(f"prior field 'name' must name a continuous scipy.stats distribution, got {name!r}")
    if not isinstance(args, (list, tuple)) or not isinstance(kwds, dict):
        raise ValueError(f"prior fields 'args' (a list) and 'kwds' (a dict) are malformed, got {args!r}, {kwds!r}")
    try:
        frozen = dist(*args, **kwds)
        bad = math.isnan(float(frozen.support()[0]))  # scipy's answer to parameters out of range
    except (TypeError, ValueError) as exc:
        raise ValueError(f"scipy.stats.{name} refuses args={args!r}, kwds={kwds!r}: {exc}") from None
    if bad:
        raise ValueError(f"scipy.stats.{name} refuses args={args!r}, kwds={kwds!r} (parameters out of range)")
    return FromScipy(frozen)


#: The compact forms ``"kind:a,b"`` accepted by :func:`parse_prior`: kind -> (class, number of values).
COMPACT_FORMS: dict[str, tuple[type, int]] = {"normal": (Normal, 2), "uniform": (Uniform, 2), "point": (PointMass, 1)}
PRIOR_SPEC_HELP = (
    f"one of {sorted(PRESETS)}, 'normal:MEAN,STD', 'uniform:LOW,HIGH', 'point:VALUE' "
    "or a JSON description such as '{\"type\": \"normal\", \"mean\": 0.7, \"std\": 0.1}'"
)


def parse_prior(spec: str | Prior | dict) -> Prior:
    """Parse one prior from a preset name, a compact string or a JSON description.

    Accepted forms: ``"nominal"``, ``"adverse"``, ``"normal:0.7,0.1"``, ``"uniform:0.2,0.5"``,
    ``"point:0.5"``, a JSON object as written by :meth:`Prior.to_dict` (mixtures included), that
    object as a dict, or a :class:`Prior` (returned as is). Several priors in one string are
    :func:`parse_priors`'s job.

    Raises
    ------
    ValueError
        Naming the spec and the accepted forms (or the malformed field of a description).
    """
    if isinstance(spec, Prior):
        return spec
    if isinstance(spec, dict):
        return prior_from_dict(spec)
    if not isinstance(spec, str):
        raise ValueError(f"a prior must be a Prior, a dict or a string ({PRIOR_SPEC_HELP}), got {type(spec).__name__}")
    text = spec.strip()
    if text.lower() in PRESETS:
        return PRESETS[text.lower()]
    if text.startswith(("{", "[")):
        try:
            value = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"prior {spec!r} is not valid JSON ({exc.msg} at character {exc.pos})") from None
        return prior_from_dict(value)
    kind, _, args = text.partition(":")
    kind = kind.strip().lower()
    try:
        vals = [float(a) for a in args.split(",")] if args.strip() else []
    except ValueError:
        vals = None
    if kind in COMPACT_FORMS and vals is not None and len(vals) == COMPACT_FORMS[kind][1]:
        return COMPACT_FORMS[kind][0](*vals)
    raise ValueError(f"cannot parse prior {spec!r}; use {PRIOR_SPEC_HELP}")


def split_prior_specs(text: str) -> list[str]:
    """Split a list of prior specs (one command-line option) into the specs, each for :func:`parse_prior`.

    Specs are separated by commas; a comma followed by a number continues a compact spec's values
    (``"uniform:0.2,0.6,normal:0.7,0.1"`` is two priors) and a JSON object is taken whole
    (``'nominal,{"type": "mixture", "components": [...]}'`` is two priors). A JSON array of specs
    (strings or objects) gives each of them.

    Raises
    ------
    ValueError
        On malformed JSON or a missing separator (the message shows where).
    """
    if not isinstance(text, str):
        raise ValueError(f"a list of priors must be a string, got {type(text).__name__}")
    decoder = json.JSONDecoder()
    specs: list[str] = []
    i, n = 0, len(text)
    while True:
        while i < n and (text[i].isspace() or text[i] == ","):
            i += 1
        if i >= n:
            return specs
        if text[i] in "{[":
            try:
                value, end = decoder.raw_decode(text, i)
            except json.JSONDecodeError as exc:
                raise ValueError(f"priors {text!r}: invalid JSON at character {exc.pos} ({exc.msg})") from None
            items = value if isinstance(value, list) else [value]
            for item in items:
                if not isinstance(item, (str, dict)):
                    raise ValueError(f"priors {text!r}: a JSON list must hold prior specs (strings or objects), got {item!r}")
            if isinstance(value, list):
                specs.extend(item if isinstance(item, str) else json.dumps(item) for item in items)
            else:
                specs.append(text[i:end])  # the object as the user wrote it (its name in tables)
            i = end
            while i < n and text[i].isspace():
                i += 1
            if i < n and text[i] != ",":
                raise ValueError(f"priors {text!r}: expected ',' after the JSON at character {i}")
            continue
        j = i
        while j < n:
            if text[j] == ",":
                k = j + 1
                while k < n and text[k].isspace():
                    k += 1
                if k >= n or not (text[k].isdigit() or text[k] in ".+-"):
                    break  # a comma before a name (or the end) ends this spec
            j += 1
        specs.append(text[i:j].strip())
        i = j


def parse_priors(text: str | Sequence, name: str = "priors") -> list[Prior]:
    """Several priors from one option (:func:`split_prior_specs`) or a sequence of specs.

    ``name`` is the option's name in the error (``"--prior"``).

    Raises
    ------
    ValueError
        If no prior is named or one of them does not parse (see :func:`parse_prior`).
    """
    specs = split_prior_specs(text) if isinstance(text, str) else list(text)
    if not specs:
        raise ValueError(f"{name} must name at least one prior ({PRIOR_SPEC_HELP}), got {text!r}")
    return [parse_prior(s) for s in specs]
