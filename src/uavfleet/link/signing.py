"""MAVLink 2 message signing: the shared secret key and turning signing on for a link.

A key file holds 32 bytes, raw or as 64 hexadecimal digits (whitespace ignored). It must
not be readable by the group or by others (like an SSH private key): a file with any of
the mode bits ``0o077`` set is refused.

With signing on, every outgoing message is signed and every incoming message must carry a
valid signature: unsigned or wrongly signed messages are dropped by the parser, counted in
:class:`SigningStats`, and never reach the caller. Timestamps follow the MAVLink 2 signing
rules (10 µs units since 2015-01-01 UTC from the wall clock, a stream only moves forward,
a new stream at most 60 s old, optionally kept across restarts): see :class:`Signer`.

Why :class:`Signer` replaces pymavlink's own check (2.4.50, a bug to report upstream): the
generated ``MAVLink.check_signature`` stores a stream's timestamp *before* it compares the
signature, so one packet with a wrong key, the stream's (link id, system, component) and
a far-future timestamp makes the receiver refuse every later genuine packet of that stream
as old. The signing guide says a timestamp may only advance after a valid signature. Our
check verifies first (``hmac.compare_digest``), then applies the timestamp rules, then
stores. Related: ``mavudp`` in ``udpin`` mode answers every address that ever sent it a
datagram; the links here lock onto the authenticated peer instead.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
import os
import stat
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavfleet.errors import InputError

KEY_BYTES = 32


class KeyFileError(InputError):
    """A signing key file that is missing, malformed or readable by others."""


def parse_key(data: bytes, source: str = "key") -> bytes:
    """32 raw bytes, or 64 hex digits (surrounding whitespace ignored) → the 32-byte key."""
    text = data.strip()
    if len(text) == 2 * KEY_BYTES:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(data) == KEY_BYTES:
        return bytes(data)
    raise KeyFileError(
        f"{source}: a signing key must be {KEY_BYTES} raw bytes or {2 * KEY_BYTES} hex digits, "
        f"got {len(data)} bytes"
    )


def load_key(path: str | os.PathLike[str]) -> bytes:
    """Read a signing key file, refusing one that the group or others can read."""
    p = Path(path)
    name = p.name
    try:
        st = p.stat()
    except OSError as exc:
        raise KeyFileError(f"key file {name}: cannot read it ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyFileError(f"key file {name}: not a regular file")
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        raise KeyFileError(
            f"key file {name}: permissions {mode:04o} let others read the key; "
            f"make it private with  chmod 600 {name}"
        )
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise KeyFileError(f"key file {name}: cannot read it ({exc.strerror})") from None
    return parse_key(data, f"key file {name}")


def write_key(path: str | os.PathLike[str], key: bytes) -> None:
    """Write ``key`` as hex to a new file created with mode 0600 (never wider)."""
    if len(key) != KEY_BYTES:
        raise KeyFileError(f"a signing key must be {KEY_BYTES} bytes, got {len(key)}")
    fd = os.open(os.fspath(path), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(key.hex() + "\n")


@dataclass
class SigningStats:
    """What the signing layer of one link rejected: counts per message name and per
    reason (``unsigned``, ``bad_signature``, ``replayed``: not newer than the stream's last
    timestamp, ``stale``: a new stream more than the acceptance window old)."""

    rejected: int = 0
    rejected_by_type: dict[str, int] = field(default_factory=dict)
    rejected_by_reason: dict[str, int] = field(default_factory=dict)

    def note(self, msg_name: str, reason: str = "unsigned") -> None:
        self.rejected += 1
        self.rejected_by_type[msg_name] = self.rejected_by_type.get(msg_name, 0) + 1
        self.rejected_by_reason[reason] = self.rejected_by_reason.get(reason, 0) + 1


EPOCH_2015_UNIX_S = 1420070400
"""2015-01-01 00:00:00 UTC as a Unix time: the MAVLink 2 signing epoch."""

TICKS_PER_S = 100_000
"""Signing timestamps count 10 µs units."""

NEW_STREAM_WINDOW_S = 60.0
"""A stream never seen before is accepted only if its timestamp is at most this much (s)
behind the local timestamp (the MAVLink 2 signing rule)."""

_STATE_VERSION = 1


def wall_timestamp(unix_s: float) -> int:
    """Unix time (s) → MAVLink 2 signing timestamp (10 µs units since 2015-01-01 UTC)."""
    return max(0, int((unix_s - EPOCH_2015_UNIX_S) * TICKS_PER_S))


def key_fingerprint(key: bytes) -> str:
    """A short public name for a key (the first 8 bytes of its SHA-256, hex)."""
    return hashlib.sha256(b"uavfleet-signing-key" + key).hexdigest()[:16]


Stream = tuple[int, int, int]
"""A signed stream: (link id, source system, source component)."""


class Signer:
    """MAVLink 2 signing for one connection, checking what pymavlink 2.4.50 gets wrong.

    pymavlink stores an incoming stream's timestamp *before* it checks the signature, so one
    packet signed with a wrong key and stamped in the future makes it reject every genuine
    packet of that stream afterwards. This replaces the parser's check: the signature first
    (constant-time compare), then the timestamp rules of the MAVLink 2 signing spec (a known
    stream must move forward; a new stream may be at most ``window_s`` behind the local
    timestamp), and only then is anything stored.

    The local timestamp follows the wall clock (``wall``: Unix seconds) and never goes back;
    with ``state_path`` it and every stream's last timestamp are kept in a small JSON file
    (written at most once a second and at :meth:`save`), so a restarted vehicle refuses what
    it accepted before it stopped, even inside the window.
    """

    def __init__(
        self,
        conn: Any,
        key: bytes,
        link_id: int = 0,
        *,
        state_path: str | os.PathLike[str] | None = None,
        wall: Callable[[], float] = time.time,
        window_s: float = NEW_STREAM_WINDOW_S,
    ) -> None:
        if len(key) != KEY_BYTES:
            raise KeyFileError(f"a signing key must be {KEY_BYTES} bytes, got {len(key)}")
        if not 0 <= link_id <= 255:
            raise KeyFileError(f"signing link id must be 0..255, got {link_id}")
        from uavfleet.link._mav import mavlink

        self.conn = conn
        self.key = bytes(key)
        self.stats = SigningStats()
        self.streams: dict[Stream, int] = {}
        self.state_path = Path(state_path) if state_path is not None else None
        self.state_error: str | None = None
        self._wall = wall
        self._window = int(window_s * TICKS_PER_S)
        self._reason = "unsigned"
        self._saved_wall = -math.inf
        self._dirty = False
        stored = self._load()
        names = mavlink().mavlink_map

        def reject(_mav: Any, msg_id: int) -> bool:
            cls = names.get(msg_id)
            self.stats.note(cls.msgname if cls is not None else f"id{msg_id}", self._reason)
            self._reason = "unsigned"
            return False

        conn.setup_signing(
            self.key,
            sign_outgoing=True,
            allow_unsigned_callback=reject,
            initial_timestamp=max(stored, wall_timestamp(wall())),
            link_id=link_id,
        )
        conn.mav.check_signature = self.check_signature

    # -- the check ------------------------------------------------------------------------

    def now(self) -> int:
        """The local timestamp: the wall clock's, never below what was sent or accepted."""
        sig = self.conn.mav.signing
        sig.timestamp = max(int(sig.timestamp), wall_timestamp(self._wall()))
        return int(sig.timestamp)

    def check_signature(self, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        """The parser's signature check: True to accept ``msgbuf`` (a whole signed packet)."""
        sig = bytes(msgbuf[-6:])
        expected = hashlib.sha256(self.key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(sig, expected):
            self._reason = "bad_signature"
            return False
        link_id = int(msgbuf[-13])
        stamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        stream = (link_id, int(src_system), int(src_component))
        last = self.streams.get(stream)
        if last is not None:
            if stamp <= last:
                self._reason = "replayed"
                return False
        elif stamp + self._window < self.now():
            self._reason = "stale"
            return False
        # verified: only now may the stream and the local timestamp move
        self.streams[stream] = stamp
        sig_state = self.conn.mav.signing
        sig_state.timestamp = max(int(sig_state.timestamp), stamp)
        self._dirty = True
        self._maybe_save()
        return True

    # -- persistence ----------------------------------------------------------------------

    def _load(self) -> int:
        if self.state_path is None or not self.state_path.exists():
            return 0
        try:
            data = json.loads(self.state_path.read_text())
            if data.get("version") != _STATE_VERSION or data.get("key") != key_fingerprint(
                self.key
            ):
                return 0  # another key's state says nothing about this one
            for name, stamp in data.get("streams", {}).items():
                a, b, c = (int(x) for x in name.split(":"))
                self.streams[(a, b, c)] = int(stamp)
            return int(data.get("timestamp", 0))
        except (OSError, ValueError, TypeError, AttributeError) as exc:
            raise KeyFileError(
                f"signing state {self.state_path.name}: unreadable ({exc}); "
                "remove it only if no old packets can be replayed"
            ) from None

    def _maybe_save(self) -> None:
        if self.state_path is not None and time.monotonic() - self._saved_wall >= 1.0:
            self.save()

    def save(self) -> None:
        """Write the local timestamp and the streams' last timestamps to ``state_path``
        (atomically; a failure is kept in :attr:`state_error`, not raised)."""
        if self.state_path is None or (not self._dirty and self.state_path.exists()):
            return
        from uavfleet.io.files import atomic_write_text

        data = {
            "version": _STATE_VERSION,
            "key": key_fingerprint(self.key),
            "timestamp": self.now(),
            "streams": {f"{a}:{b}:{c}": t for (a, b, c), t in sorted(self.streams.items())},
        }
        try:
            atomic_write_text(self.state_path, json.dumps(data, indent=1) + "\n")
            self._dirty = False
            self.state_error = None
        except (OSError, InputError) as exc:
            self.state_error = f"{self.state_path.name}: {exc}"
        self._saved_wall = time.monotonic()


def enable_signing(
    conn: Any,
    key: bytes,
    link_id: int = 0,
    *,
    state_path: str | os.PathLike[str] | None = None,
    wall: Callable[[], float] = time.time,
) -> SigningStats:
    """Turn on MAVLink 2 signing on a pymavlink connection with ``key`` (see :class:`Signer`).

    Outgoing messages are signed; an incoming message without a valid signature is
    rejected (the parser turns it into ``BAD_DATA``) and counted in the returned stats.
    ``link_id`` tells apart the links that share one key (0..255). The :class:`Signer` is
    kept as ``conn.uavfleet_signer``.
    """
    signer = Signer(conn, key, link_id, state_path=state_path, wall=wall)
    conn.uavfleet_signer = signer
    return signer.stats
