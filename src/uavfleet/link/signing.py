"""MAVLink 2 message signing: the shared secret key and turning signing on for a link.

A key file holds 32 bytes, raw or as 64 hexadecimal digits (whitespace ignored). It must
not be readable by the group or by others (like an SSH private key): a file with any of
the mode bits ``0o077`` set is refused.

With signing on, every outgoing message is signed and every incoming message must carry a
valid signature: unsigned or wrongly signed messages are dropped by the parser, counted in
:class:`SigningStats`, and never reach the caller.
"""

from __future__ import annotations

import os
import stat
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
    """What the signing layer of one link rejected: counts per message name."""

    rejected: int = 0
    rejected_by_type: dict[str, int] = field(default_factory=dict)

    def note(self, msg_name: str) -> None:
        self.rejected += 1
        self.rejected_by_type[msg_name] = self.rejected_by_type.get(msg_name, 0) + 1


def enable_signing(conn: Any, key: bytes, link_id: int = 0) -> SigningStats:
    """Turn on MAVLink 2 signing on a pymavlink connection with ``key``.

    Outgoing messages are signed; an incoming message without a valid signature is
    rejected (the parser turns it into ``BAD_DATA``) and counted in the returned stats.
    ``link_id`` tells apart the links that share one key (0..255).
    """
    if len(key) != KEY_BYTES:
        raise KeyFileError(f"a signing key must be {KEY_BYTES} bytes, got {len(key)}")
    stats = SigningStats()
    from uavfleet.link._mav import mavlink

    names = mavlink().mavlink_map

    def reject(_mav: Any, msg_id: int) -> bool:
        cls = names.get(msg_id)
        stats.note(cls.msgname if cls is not None else f"id{msg_id}")
        return False

    conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=reject, link_id=link_id)
    return stats
