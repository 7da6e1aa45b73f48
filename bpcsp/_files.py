"""Reading a file as what it claims to be: a regular file, within a size cap for its kind.

Every loader (camera_info, model, ontology, URDF, manifest, image) goes through
:func:`open_regular`: FIFOs, devices, directories and symlink loops are refused with
"not a regular file" before a byte is read (the file is opened with ``O_NONBLOCK``, so
a FIFO never blocks), and a file larger than its kind's cap is refused before it is
parsed.  Messages name the file.
"""

from __future__ import annotations

import errno
import os
import stat

from .errors import InputError

__all__ = ["LIMITS", "MAX_PIXELS", "MAX_LINE_BYTES", "open_regular", "read_bytes", "read_capped",
           "read_text", "iter_lines", "same_file"]

MB = 1 << 20

#: Size cap per kind of file, bytes (checked with fstat before reading).
LIMITS = {"camera_info": 1 * MB, "model": 1 * MB, "ontology": 1 * MB, "yaml": 1 * MB,
          "urdf": 10 * MB, "manifest": 1024 * MB, "ground_truth": 16 * MB, "image": 256 * MB, "output": 1024 * MB}
#: Largest image decoded (width x height), checked on the header before decoding.
MAX_PIXELS = 64_000_000
#: Longest manifest / output line, bytes.
MAX_LINE_BYTES = 1 * MB

_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISDIR, "a directory"),
          (stat.S_ISSOCK, "a socket"))


def _what(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a plain file"


def open_regular(path, kind: str, *, what: str | None = None):
    """Open ``path`` for binary reading if it is a regular file within ``LIMITS[kind]``.

    Returns ``(file object, size)``.  Never blocks (``O_NONBLOCK``), never follows a
    symlink loop; errors are :class:`InputError` naming the file.
    """
    source = os.fspath(path)
    what = what or "file"
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) \
        | getattr(os, "O_NOCTTY", 0)
    if "\x00" in source:
        raise InputError("not a valid path (contains a NUL byte)", source=repr(source))
    try:
        fd = os.open(source, flags)
    except OSError as exc:
        if exc.errno == errno.ENOENT and kind == "image":
            raise InputError("no such image file", source=source) from None
        if exc.errno == errno.ELOOP:
            raise InputError("not a regular file (a symlink loop)", source=source) from None
        if exc.errno == errno.EISDIR:
            raise InputError("not a regular file (a directory)", source=source) from None
        if exc.errno == errno.ENXIO:     # a FIFO opened with O_NONBLOCK, no writer, some OSes
            raise InputError("not a regular file (a FIFO or socket)", source=source) from None
        raise InputError(f"cannot read {what} ({exc.strerror or exc})",
                         source=source) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"not a regular file ({_what(st.st_mode)})", source=source)
        cap = LIMITS.get(kind, LIMITS["yaml"])
        if st.st_size > cap:
            raise InputError(f"{what} too large ({st.st_size / MB:.1f} MB; the limit is "
                             f"{cap / MB:g} MB)", source=source)
        os.set_blocking(fd, True)
        f = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    return f, st.st_size


def read_capped(f, size: int, cap: int) -> bytes:
    """At most ``cap + 1`` bytes of ``f`` whose fstat size was ``size``.

    ``read(n)`` allocates n bytes up front, so this asks for the size (+1), not the cap
    (a 1 GB buffer for a 100-byte manifest failed under a memory limit); a file that
    grew since fstat is read on, up to the cap."""
    want = min(size, cap) + 1
    data = f.read(want)
    if len(data) == want and want <= cap:
        data += f.read(cap + 1 - len(data))
    return data


def read_bytes(path, kind: str, *, what: str | None = None) -> bytes:
    """The whole file (a regular file within its kind's cap)."""
    f, size = open_regular(path, kind, what=what)
    cap = LIMITS.get(kind, LIMITS["yaml"])
    with f:
        try:
            data = read_capped(f, size, cap)
        except OSError as exc:
            raise InputError(f"cannot read file ({exc.strerror or exc})",
                             source=os.fspath(path)) from None
    if len(data) > cap:
        raise InputError(f"file too large (the limit is {cap / MB:g} MB)",
                         source=os.fspath(path))
    return data


def decode_utf8(data: bytes, source: str) -> str:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(f"not UTF-8 text (line {line}: byte 0x{data[exc.start]:02x} at "
                         f"offset {exc.start})", source=source) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise InputError(f"not a text file (a NUL byte on line {line})", source=source)
    return text


def read_text(path, kind: str, *, what: str | None = None) -> str:
    """The whole file as UTF-8 text (a regular file within its kind's cap)."""
    return decode_utf8(read_bytes(path, kind, what=what), os.fspath(path))


def iter_lines(path, kind: str = "manifest", *, what: str | None = None):
    """``(line number, bytes)`` for each line, read one at a time.

    A line longer than :data:`MAX_LINE_BYTES` is yielded as ``None`` (the rest of it
    is skipped) so the caller can report it and go on.
    """
    f, _size = open_regular(path, kind, what=what)
    with f:
        n = 0
        while True:
            raw = f.readline(MAX_LINE_BYTES + 1)
            if not raw:
                return
            n += 1
            if len(raw) > MAX_LINE_BYTES and not raw.endswith(b"\n"):
                while raw and not raw.endswith(b"\n"):
                    raw = f.readline(MAX_LINE_BYTES)
                yield n, None
                continue
            yield n, raw


def same_file(a_stat, path) -> bool:
    """Whether ``path`` (following symlinks) is the file ``a_stat`` describes."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return False
    return (st.st_dev, st.st_ino) == (a_stat.st_dev, a_stat.st_ino)
