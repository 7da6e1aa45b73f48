"""The output file of ``detect --batch``: never destroys an input, always a valid prefix.

Guarantees (README "Bad input"):

* ``--out`` that is (after symlinks, or a hard link) the manifest, an ontology file or
  any image / camera_info the manifest names is refused before anything is written;
* an existing output is refused unless ``resume`` (continue it) or ``force`` (replace it);
* each record is one ``write()`` of one complete line, in manifest order: after a kill
  the file is the first k records of the uninterrupted run, plus at most one torn last
  line;
* ``resume`` checks that the k complete lines are records of the manifest's first k
  lines (same ``image``), cuts a torn last line, and appends the rest.  The result is
  byte-identical to an uninterrupted run (with ``--no-timing``).
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from ..errors import InputError
from .._files import LIMITS, MB, read_capped, same_file
from ._manifest import iter_manifest

__all__ = ["BatchOutput"]


class BatchOutput:
    """``open()`` -> number of records already done; ``write(record)``; ``close()``."""

    def __init__(self, path, manifest, *, resume: bool = False, force: bool = False,
                 inputs=()):
        self.path = os.fspath(path)
        self.manifest = os.fspath(manifest)
        self.resume = resume
        self.force = force
        self.inputs = [os.fspath(p) for p in inputs]
        self.done = 0            # records kept from an earlier run
        self.errors = 0          # ... of which error records
        self.written = 0         # records written by this run
        self._fd: int | None = None

    # ----------------------------------------------------------------------------------
    def _refuse_inputs(self, st) -> None:
        """The output must not be the manifest or any input (symlinks and hard links
        followed)."""
        if same_file(st, self.manifest):
            raise InputError(f"--out is the manifest {self.manifest}; refusing to overwrite "
                             "it", source=self.path)
        for p in self.inputs:
            if same_file(st, p):
                raise InputError(f"--out is an input ({p}); refusing to overwrite it",
                                 source=self.path)
        base = Path(self.manifest).resolve().parent
        for n, line in iter_manifest(self.manifest):
            for key in ("image", "camera_info"):
                v = line.get(key) if isinstance(line, dict) else None
                if isinstance(v, str) and "\x00" not in v and same_file(st, base / v):
                    raise InputError(f"--out is the {key} of {self.manifest}:{n}; refusing "
                                     "to overwrite it", source=self.path)

    def _valid_prefix(self) -> int:
        """Check the existing output against the manifest; returns the byte length of its
        valid prefix (complete lines that are records of the manifest's first lines)."""
        with open(self.path, "rb") as f:
            data = read_capped(f, os.fstat(f.fileno()).st_size, LIMITS["output"])
        if len(data) > LIMITS["output"]:
            raise InputError(f"output too large to resume (over {LIMITS['output'] / MB:g} MB)",
                             source=self.path)
        end = data.rfind(b"\n") + 1                     # a torn last line is cut
        lines = data[:end].split(b"\n")[:-1] if end else []
        manifest = iter_manifest(self.manifest)
        for k, raw in enumerate(lines, 1):
            try:
                rec = json.loads(raw)
            except (ValueError, RecursionError):
                rec = None
            if not isinstance(rec, dict) or "image" not in rec:
                raise InputError(f"line {k} is not a bpcsp output record; not resuming "
                                 "(--force replaces the file)", source=self.path)
            entry = next(manifest, None)
            if entry is None:
                raise InputError(f"has more lines ({len(lines)}) than the manifest "
                                 f"{self.manifest}; not resuming (--force replaces the file)",
                                 source=self.path)
            n, line = entry
            want = line.get("image") if isinstance(line, dict) else None
            want = want if isinstance(want, str) else None
            if rec["image"] != want:
                raise InputError(f"line {k} is for image {rec['image']!r} but "
                                 f"{self.manifest}:{n} is {want!r}; not the output of this "
                                 "manifest (--force replaces the file)", source=self.path)
            self.errors += "error" in rec
        self.done = len(lines)
        return end

    # ----------------------------------------------------------------------------------
    def open(self) -> int:
        """Check and open the output; returns how many manifest lines are already done."""
        exists = os.path.lexists(self.path)
        st = None
        if exists:
            try:
                st = os.stat(self.path)
            except OSError:
                st = None                                # a dangling symlink: a new file
        if st is not None:
            if not stat.S_ISREG(st.st_mode):
                raise InputError("--out is not a regular file", source=self.path)
            self._refuse_inputs(st)
            if not (self.resume or self.force):
                raise InputError("output exists; --resume continues it, --force replaces it",
                                 source=self.path)
        keep = self._valid_prefix() if (st is not None and self.resume) else None
        flags = os.O_WRONLY | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
        try:
            self._fd = os.open(self.path, flags, 0o644)
            if keep is None:
                os.ftruncate(self._fd, 0)
            else:
                os.ftruncate(self._fd, keep)             # cut a torn last line
            os.lseek(self._fd, 0, os.SEEK_END)
        except OSError as exc:
            self.close()
            raise InputError(f"cannot write output ({exc.strerror or exc})",
                             source=self.path) from None
        return self.done

    def write(self, record: dict) -> None:
        """Append one record as one complete line (a single write, no buffering)."""
        data = (json.dumps(record) + "\n").encode()
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self.written += 1
        self.errors += "error" in record

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()
