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

Without a key (a node started by hand, or by ``ros2 launch`` without the
variable) nothing is signed or checked and the node says so at start-up.
"""

from __future__ import annotations

import hashlib
import hmac
import os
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
    """A node's view of authentication: the run key, or none (unauthenticated run)."""

    def __init__(self, key: RunKey | None) -> None:
        self.key = key

    @property
    def enabled(self) -> bool:
        return self.key is not None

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
