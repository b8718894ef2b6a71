"""The boundary: what comes from a user or a file is checked here before any work starts, and a
failure is one `LfpidError` line naming the file and the field, flag, link or joint.

(URDF physics is `lfpid.urdf.check`'s, params files `lfpid.paramfile`'s; this module holds what every
command shares: names that become paths, input and output paths, numeric flags, scheduler addresses.)
"""
from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

from .errors import LfpidError

#: A name from an input file that becomes part of a path (a variant id, a robot name): letters,
#: digits, "_", "." and "-", starting with a letter or digit, so never "..", "/" or absolute.
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,127}")
#: A Dask scheduler address: protocol, host, optional port.
SCHEDULER = re.compile(r"(tcp|tls|ucx|inproc)://[A-Za-z0-9_.\-\[\]:]+?(:\d{1,5})?")


def name(value, what: str, where: str) -> str:
    """`value` if it is a plain name (`NAME`) that may become a file name, else the refusal."""
    if not isinstance(value, str) or not NAME.fullmatch(value) or ".." in value:
        raise LfpidError(f"{where}: {what} {value!r} is not a plain name (letters, digits, _ . -)")
    return value


def input_file(path, what: str) -> Path:
    """An existing regular file."""
    return _existing(path, what, Path.is_file, "a file")


def input_folder(path, what: str) -> Path:
    """An existing folder."""
    return _existing(path, what, Path.is_dir, "a folder")


def _existing(path, what: str, kind, noun: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise LfpidError(f"{what} {path} does not exist")
    if not kind(p):
        raise LfpidError(f"{what} {path} is not {noun}")
    return p


def _writable_ancestor(p: Path, flag: str) -> None:
    """The nearest existing ancestor of `p` is a folder this process may write into."""
    parent = p.parent if str(p.parent) else Path(".")
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise LfpidError(f"{flag} {p}: {parent} is not a folder")
    _probe(parent, f"{flag} {p}: {parent}")


def _probe(folder: Path, what: str) -> None:
    """Create and remove a file in `folder`: permissions alone do not tell (root passes every
    `os.access` test, yet cannot write into /proc or a read-only mount)."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".lfpid-probe-")
    except OSError as exc:
        raise LfpidError(f"{what} is not writable ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)


def output_folder(path, flag: str = "--out") -> Path:
    """A folder to write into: it exists as a folder, or could be made; nothing is created here,
    so a command refused later leaves no empty folder."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise LfpidError(f"{flag} {path} exists and is not a folder")
        _probe(p, f"{flag} {path}")
        return p
    _writable_ancestor(p, flag)
    return p


#: The longest file name POSIX file systems take (bytes), and what an atomic write adds to a name.
NAME_MAX, TEMPORARY_SUFFIX = 255, 16


def output_file(path, flag: str = "--out", inputs: tuple = ()) -> Path:
    """A file to write: not a folder (nor a name ending in a separator, which names one), not a
    device, none of the command's `inputs` (writing it would destroy what the command reads), in a
    folder that is or could be made writable."""
    p = Path(path)
    if p.is_dir() or str(path).endswith((os.sep, "/")):
        raise LfpidError(f"{flag} {path} is a folder, not a file")
    # the atomic write's temporary name adds about 16 bytes to it (`artifacts.write_bytes`)
    if len(os.fsencode(p.name)) + TEMPORARY_SUFFIX > NAME_MAX:
        raise LfpidError(f"{flag}: the file name {p.name[:40]}... is {len(os.fsencode(p.name))} bytes long; "
                         f"the file system takes at most {NAME_MAX - TEMPORARY_SUFFIX} here")
    if p.exists() and not p.is_file():
        raise LfpidError(f"{flag} {path} exists and is not a regular file")
    for given in inputs:
        if given is not None and Path(given).exists() and p.exists() and os.path.samefile(p, given):
            raise LfpidError(f"{flag} {path} is the command's own input {given}: it would be overwritten")
    _writable_ancestor(p, flag)
    return p


def at_least(value, flag: str, lowest: int | float) -> None:
    """A numeric flag of at least `lowest`."""
    if value is not None and not value >= lowest:
        raise LfpidError(f"{flag} must be at least {lowest}, not {value}")


def scheduler(address: str | None) -> str | None:
    """A well-formed Dask scheduler address, or None."""
    if address is not None and not SCHEDULER.fullmatch(address):
        raise LfpidError(f"--scheduler {address!r} is no scheduler address: give tcp://HOST:PORT")
    return address
