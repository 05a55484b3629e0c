"""Per-run message authentication: only the run's own nodes can change its physics.

Fast DDS from PyPI has no DDS-Security plugins, so the run authenticates at
the application level. ``lss run`` creates a random key for the run
(:meth:`RunKey.generate`, written to a file readable by the user only) and
hands the file's path to every process it starts through the environment
variable :data:`KEY_FILE_ENV`, outside DDS. Every message that can change
what is integrated (measurements, commands, acks, plant steps, the assembly
state) and every request that changes the run (append, start/pause/stop,
law switches) carries a MAC: the first :data:`MAC_BYTES` bytes of
HMAC-SHA256 under the run key over the message's type name and its CDR
bytes but the MAC field (which bytes exactly: ``lss_ros.message_layouts``).
A receiver recomputes it and rejects (and counts) what does not match; a
peer without the key cannot make a valid message, and a replayed one is
stale (the step is part of the MAC).

A request has no step, so each carries a random ``nonce`` and the caller's
wall clock ``issued_ns``, both under the MAC; a server keeps a
:class:`ReplayGuard` that refuses a nonce it has seen and a request issued
more than :data:`REQUEST_WINDOW_S` from its own clock. A request captured on
the wire and sent again is refused; so is one held back and sent a minute
later, to this server or to a restarted one.

**Bound to the run, the channel and the direction.** ``lss run`` also picks
a random run id (:func:`new_run_id`, 128 bits, written to ``DIR/run.id`` and
handed on as :data:`RUN_ID_ENV`), and every MAC is made with the run's key
``HMAC-SHA256(key, "lss run " + run_id)`` (:meth:`RunKey.for_run`): with a
key used again (``lss run --key FILE``), nothing an earlier run signed
verifies in a later one. And the bytes a MAC covers start with a tag naming
the channel and the direction (:func:`channel_tag`: a topic, a service's
request, a service's answer, the last bound to the request's nonce), so a
message signed for one topic or service is refused at another.

Without a key (a node started by hand, or by ``ros2 launch`` without the
variable) nothing is signed or checked and the node says so at start-up.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
import stat
from pathlib import Path

from lss_core.errors import InputError

#: Environment variable that holds the path of the run's key file.
KEY_FILE_ENV = "LSS_RUN_KEY_FILE"
#: Bytes of the HMAC-SHA256 kept in a message (128 bits).
MAC_BYTES = 16
KEY_BYTES = 32
#: Largest key file read: a key is 64 hex digits and a newline.
MAX_KEY_FILE_BYTES = 1024
#: SHA-256's block size, bytes (the HMAC key pads).
_SHA256_BLOCK = 64
#: The MAC field of an unsigned message.
NO_MAC = bytes(MAC_BYTES)
#: A request issued further than this from the server's wall clock is refused, s (machines of one run
#: keep their clocks within this of each other: NTP does far better).
REQUEST_WINDOW_S = 60.0
#: Nonces a :class:`ReplayGuard` remembers at most (requests are rare: loads, swaps, appends, pauses).
MAX_REMEMBERED_NONCES = 100_000
#: Environment variable that holds the run's id (:func:`new_run_id`), next to :data:`KEY_FILE_ENV`.
RUN_ID_ENV = "LSS_RUN_ID"
#: The file of a run directory that holds its id (``lss run`` writes it next to ``run.key``).
RUN_ID_FILE = "run.id"
#: Hex digits of a run id (128 random bits).
RUN_ID_HEX = 32
#: The directions of a channel a MAC is bound to (:func:`channel_tag`).
TOPIC, REQUEST, ANSWER = "topic", "request", "answer"
DIRECTIONS = (TOPIC, REQUEST, ANSWER)
_RUN_ID = re.compile(rf"[0-9a-f]{{{RUN_ID_HEX}}}")


def new_run_id() -> str:
    """A new run id: :data:`RUN_ID_HEX` lowercase hex digits (128 random bits)."""
    return secrets.token_hex(RUN_ID_HEX // 2)


def check_run_id(text, where: str = "run id") -> str:
    """``text`` if it is a run id (:data:`RUN_ID_HEX` lowercase hex digits), else ValueError naming ``where``."""
    if not isinstance(text, str) or not _RUN_ID.fullmatch(text):
        shown = repr(text)[:60]
        raise ValueError(f"{where}: {shown} is not a run id ({RUN_ID_HEX} lowercase hex digits)")
    return text


def write_run_id(path, run_id: str) -> Path:
    """Write ``run_id`` to ``path`` (one line; not a secret: mode 0644). A symbolic link is refused, not followed."""
    path = Path(path)
    check_run_id(run_id)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o644)
    except OSError as exc:
        if path.is_symlink():
            raise InputError(path, "(file)", str(path), "is a symbolic link: refused, not followed") from None
        raise InputError(path, "(file)", str(path), f"cannot be written: {exc.strerror or exc}") from None
    with os.fdopen(fd, "w", encoding="ascii") as out:
        out.write(run_id + "\n")
    return path


def read_run_id(path) -> str:
    """The run id in the file ``path`` (written by :func:`write_run_id`); InputError naming the file otherwise."""
    path = Path(path)
    try:
        info = path.stat()
    except OSError as exc:
        raise InputError(path, "(file)", str(path), f"cannot be read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_KEY_FILE_BYTES:
        raise InputError(path, "(file)", str(path), "is not a run id file (one line of 32 hex digits)")
    try:
        return check_run_id(path.read_text(encoding="ascii").strip(), str(path))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(path, "(file)", str(path), f"not a run id file ({exc})") from None


def run_id_from_environment(environ=None) -> str | None:
    """The run id in ``$LSS_RUN_ID``, or None when it is unset or empty (ValueError if it is no run id)."""
    text = (environ if environ is not None else os.environ).get(RUN_ID_ENV, "")
    return check_run_id(text, f"${RUN_ID_ENV}") if text else None


def channel_tag(direction: str, channel: str, nonce: int = 0) -> bytes:
    """The bytes a MAC covers first: the scheme, the direction and the channel, and for an answer its request's nonce.

    ``direction``: :data:`TOPIC` (a message on the topic ``channel``), :data:`REQUEST` (a request to the
    service ``channel``) or :data:`ANSWER` (its server's answer to the request with ``nonce``). The
    tag cannot be taken for the start of an unbound message's bytes (those start with a CDR string
    length, and ``b"lss1"`` would be one of 829 MB).
    """
    if direction not in DIRECTIONS:
        raise ValueError(f"direction {direction!r} is not one of {DIRECTIONS}")
    tag = b"lss1\0" + direction.encode("ascii") + b"\0" + channel.encode("utf-8") + b"\0"
    if direction == ANSWER:
        tag += int(nonce).to_bytes(8, "little")
    return tag


class RunKey:
    """The secret of one run; signs and checks MACs."""

    def __init__(self, key: bytes) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a run key has {KEY_BYTES} bytes, not {len(key)}")
        self._key = bytes(key)
        # HMAC's keyed inner and outer SHA-256 states, computed once (RFC 2104): a MAC is then two copies
        # and two small updates, 0.7 µs instead of 1.6 µs for hmac.digest (the lockstep path makes ~80 a step).
        padded = self._key.ljust(_SHA256_BLOCK, b"\0")
        self._inner = hashlib.sha256(bytes(b ^ 0x36 for b in padded))
        self._outer = hashlib.sha256(bytes(b ^ 0x5C for b in padded))

    @classmethod
    def generate(cls) -> RunKey:
        return cls(secrets.token_bytes(KEY_BYTES))

    @classmethod
    def from_file(cls, path) -> RunKey:
        """Read a key file written by :meth:`write` (hex text, one line).

        Refused (InputError naming the file): a path that is not a regular file (a FIFO would
        block, ``/dev/zero`` never ends), a file larger than :data:`MAX_KEY_FILE_BYTES`, one that
        group or others may read or write (the key is the run's only secret), and any content
        that is not one key in hex.
        """
        path = Path(path)
        try:
            info = path.stat()
        except OSError as exc:
            raise InputError(path, "(file)", str(path), f"cannot be read: {exc.strerror or exc}") from None
        if not stat.S_ISREG(info.st_mode):
            raise InputError(path, "(file)", str(path), "is not a regular file: a run key is one line of hex text")
        if info.st_size > MAX_KEY_FILE_BYTES:
            raise InputError(path, "(file)", str(path), f"has {info.st_size} bytes: not a run key file")
        if info.st_mode & 0o077:
            raise InputError(
                path,
                "(file)",
                str(path),
                f"may be read or written by others (mode {stat.S_IMODE(info.st_mode):03o}): chmod 600 it",
            )
        try:
            key = bytes.fromhex(path.read_text(encoding="ascii").strip())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise InputError(path, "(file)", str(path), f"not a readable run key file ({exc})") from None
        return cls(key)

    @classmethod
    def from_environment(cls, environ=None) -> RunKey | None:
        """The key named by ``$LSS_RUN_KEY_FILE``, or None when the variable is unset or empty."""
        path = (environ if environ is not None else os.environ).get(KEY_FILE_ENV, "")
        return cls.from_file(path) if path else None

    def write(self, path) -> Path:
        """Write the key as hex to ``path``, readable and writable by the owner only (mode 0600).

        A symbolic link at ``path`` is refused, not followed (its target would be overwritten
        with the key); so is anything else that cannot be written (InputError naming the file).
        """
        path = Path(path)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
        except OSError as exc:
            if path.is_symlink():
                raise InputError(path, "(file)", str(path), "is a symbolic link: refused, not followed") from None
            raise InputError(path, "(file)", str(path), f"cannot be written: {exc.strerror or exc}") from None
        with os.fdopen(fd, "w", encoding="ascii") as out:
            out.write(self._key.hex() + "\n")
        os.chmod(path, 0o600)
        return path

    def for_run(self, run_id: str) -> RunKey:
        """The key of the run ``run_id`` made from this one: ``HMAC-SHA256(key, "lss run " + run_id)``.

        Every MAC of a run is made with it, so what one run signed never verifies in another that
        uses the same key file (``lss run --key FILE``, an external host's copy).
        """
        check_run_id(run_id)
        return RunKey(hmac.digest(self._key, b"lss run " + run_id.encode("ascii"), "sha256"))

    def prefixed(self, prefix: bytes) -> RunKey:
        """This key with ``prefix`` hashed in first: its ``mac_of(b)`` is ``mac_of(prefix + b)`` of this key.

        The keyed state after the prefix is computed once (a channel's tag, :func:`channel_tag`): a
        MAC bound to a channel then costs what an unbound one does. Not for :meth:`write`.
        """
        key = object.__new__(RunKey)
        key._key = self._key
        key._inner = self._inner.copy()
        key._inner.update(prefix)
        key._outer = self._outer
        return key

    def mac_of(self, encoded: bytes) -> bytes:
        """The MAC of the bytes ``encoded`` (:data:`MAC_BYTES` bytes)."""
        inner = self._inner.copy()
        inner.update(encoded)
        outer = self._outer.copy()
        outer.update(inner.digest())
        return outer.digest()[:MAC_BYTES]

    def verify_of(self, mac, encoded: bytes) -> bool:
        """Whether ``mac`` (bytes or a sequence of ints) is the MAC of the bytes ``encoded``."""
        try:
            given = bytes(mac)
        except (TypeError, ValueError):
            return False
        return len(given) == MAC_BYTES and hmac.compare_digest(given, self.mac_of(encoded))


class Signer:
    """A node's view of authentication: the run key, or none (unauthenticated run).

    ``key``: the key file's key (:attr:`base`); ``run_id``: the run's id, if known. :attr:`key` is the
    key every MAC is made with: the run's (:meth:`RunKey.for_run`) once the run id is known, else the
    file's key itself (nodes started by hand without ``$LSS_RUN_ID``: bound to no run). An external
    host learns its run's id from the first load it takes (:meth:`join_run`). Every node of one
    process shares one Signer (``lss_ros.message_auth.node_signer``), so they join together.
    """

    def __init__(self, key: RunKey | None, run_id: str | None = None) -> None:
        self.base = key
        self.key = key
        self.run_id: str | None = None
        self._channels: dict = {}
        self._base_channels: dict = {}
        #: Called with the run id when the signer joins a run (readers that kept what they could not check yet).
        self.on_join: list = []
        if key is not None and run_id is not None:
            self.join_run(run_id)

    @property
    def enabled(self) -> bool:
        return self.key is not None

    def join_run(self, run_id: str) -> None:
        """Sign and check as the run ``run_id`` from now on (ValueError: not a run id)."""
        check_run_id(run_id)
        if self.base is None:
            return
        self.run_id = run_id
        self.key = self.base.for_run(run_id)
        self._channels = {}
        for callback in list(self.on_join):
            callback(run_id)

    def channel_key(self, direction: str, channel: str) -> RunKey | None:
        """:attr:`key` bound to ``channel`` and ``direction`` (:func:`channel_tag`, cached); None unauthenticated."""
        if self.key is None:
            return None
        found = self._channels.get((direction, channel))
        if found is None:
            found = self._channels[(direction, channel)] = self.key.prefixed(channel_tag(direction, channel))
        return found

    def base_channel_key(self, direction: str, channel: str) -> RunKey | None:
        """:attr:`base` (the key file's key, bound to no run) bound to ``channel`` and ``direction`` (cached);
        None without a key. What a host signs its announcement with before it knows the run."""
        if self.base is None:
            return None
        found = self._base_channels.get((direction, channel))
        if found is None:
            found = self._base_channels[(direction, channel)] = self.base.prefixed(channel_tag(direction, channel))
        return found

    def describe(self) -> str:
        """Which run this signer signs for, in words."""
        if self.key is None:
            return "unauthenticated (no run key)"
        if self.run_id is None:
            return f"the key file's key, bound to no run (no ${RUN_ID_ENV})"
        return f"run {self.run_id}"

    def mac_of(self, encoded: bytes) -> bytes:
        return self.key.mac_of(encoded) if self.key is not None else NO_MAC

    def verify_of(self, mac, encoded: bytes) -> bool:
        return True if self.key is None else self.key.verify_of(mac, encoded)


def new_nonce() -> int:
    """A random request nonce (64 bits, never 0: 0 is an unsigned request's)."""
    return secrets.randbits(64) or 1


class ReplayGuard:
    """Refuses requests seen before or issued outside the window (one per server process).

    ``check`` is called once per request whose MAC is valid. A nonce is
    remembered until its request falls out of the window (after that the
    window refuses it anyway); with :data:`MAX_REMEMBERED_NONCES` inside the
    window, further requests are refused until some leave it.
    """

    def __init__(self, window_s: float = REQUEST_WINDOW_S, max_nonces: int = MAX_REMEMBERED_NONCES) -> None:
        self.window_ns = int(window_s * 1e9)
        self.max_nonces = max_nonces
        self._seen: dict[int, int] = {}  # nonce -> issued_ns, in arrival order

    def check(self, nonce: int, issued_ns: int, now_ns: int) -> str | None:
        """None if the request is fresh (and remember it), else why it is refused."""
        if nonce == 0:
            return "refused: the request has no nonce"
        skew = (issued_ns - now_ns) / 1e9
        if abs(issued_ns - now_ns) > self.window_ns:
            return (
                f"refused: the request was issued {skew:+.1f} s from this machine's clock "
                f"(accepted within +-{self.window_ns / 1e9:g} s)"
            )
        if nonce in self._seen:
            return "refused: a replayed request (its nonce was seen before)"
        self._forget(now_ns)
        if len(self._seen) >= self.max_nonces:
            # Forgetting a nonce still inside the window would let its request be replayed: refuse instead
            # (only the run's own nodes can get here: the MAC was valid).
            return f"refused: more than {self.max_nonces} requests within {self.window_ns / 1e9:g} s"
        self._seen[nonce] = issued_ns
        return None

    def _forget(self, now_ns: int) -> None:
        for n in [n for n, t in self._seen.items() if now_ns - t > self.window_ns]:
            del self._seen[n]
