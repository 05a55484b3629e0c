"""Canonical JSON and its SHA-256: the identity of a case's plan and of a derived type's definition."""

from __future__ import annotations

import hashlib
import json


def canonical_json(data) -> str:
    """The canonical JSON text of ``data``: sorted keys, no spaces, floats as repr (exact round trip)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False)


def sha256_of(data) -> str:
    """SHA-256 (hex, 64 digits) of :func:`canonical_json` of ``data``."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()
