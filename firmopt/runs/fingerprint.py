"""Settings fingerprints: what a resumable run's records depend on, as one short comparable string.

Every resumable command (pools, sweeps, ``firmopt certify --records``, pool scores, study stages)
stamps its records with :func:`fingerprint` of the settings that determine them, and a resumed
run reuses a record only when the stamp matches. A stamp carries its scheme
(:data:`FINGERPRINT_SCHEME`), so a file stamped by another scheme (an earlier firmopt) is recognised
and refused with a message instead of being compared, or mixed, with records of this one.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any, Mapping

from ..records import to_jsonable

__all__ = ["FINGERPRINT_SCHEME", "fingerprint", "is_current_fingerprint", "canonical_json"]

#: Scheme tag that starts every fingerprint (changing the canonical form means a new tag).
FINGERPRINT_SCHEME = "fp1"
_DIGITS = 16


def canonical_json(settings: Mapping[str, Any]) -> str:
    """The canonical text of ``settings``: numpy values as plain JSON, keys sorted, no spaces.

    Values JSON cannot hold (e.g. a sampler configuration) enter by their ``repr``, so only give
    settings whose ``repr`` is deterministic (dataclasses, numbers, strings).
    """
    if not isinstance(settings, Mapping):
        raise ValueError(f"settings must be a mapping of name -> value, got {type(settings).__name__}")
    return json.dumps(to_jsonable(dict(settings)), sort_keys=True, separators=(",", ":"), default=repr)


def fingerprint(settings: Mapping[str, Any]) -> str:
    """``"fp1-<16 hex digits>"``: the SHA-256 of :func:`canonical_json` of ``settings``.

    Equal settings give equal fingerprints in every process and on every machine; a fingerprint
    is also a valid file or folder name.
    """
    digest = hashlib.sha256(canonical_json(settings).encode("utf-8")).hexdigest()
    return f"{FINGERPRINT_SCHEME}-{digest[:_DIGITS]}"


def is_current_fingerprint(value: Any) -> bool:
    """Whether ``value`` is a fingerprint of :data:`FINGERPRINT_SCHEME` (not one of an older scheme)."""
    prefix = FINGERPRINT_SCHEME + "-"
    return (isinstance(value, str) and value.startswith(prefix) and len(value) == len(prefix) + _DIGITS
            and all(c in "0123456789abcdef" for c in value[len(prefix):]))
