"""ROS names as launch_ros builds them: pushed namespaces and node names."""

from __future__ import annotations

import re

NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def prefix_namespace(base: str | None, ns: str | None) -> str | None:
    """launch_ros's rule: a relative ``ns`` goes below ``base``; the result is absolute, no trailing '/'."""
    if base is None and ns is None:
        return None
    if ns is None:
        combined = base
    elif not base or ns.startswith("/"):
        combined = ns
    else:
        combined = ("" if base == "/" else base) + "/" + ns
    if combined != "/":
        combined = combined.rstrip("/")
    return combined if combined.startswith("/") else "/" + combined


def namespace_problem(ns: str) -> str | None:
    """Why ``ns`` is not a valid absolute ROS namespace (rcl rules), or None."""
    if ns == "/":
        return None
    if not ns.startswith("/"):
        return "must be absolute"
    if ns.endswith("/"):
        return "must not end with '/'"
    for token in ns[1:].split("/"):
        if not token:
            return "must not contain '//'"
        if not _NS_TOKEN.fullmatch(token):
            return f"{token!r}: a namespace token is letters, digits and '_', not starting with a digit"
    return None
