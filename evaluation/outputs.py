"""Output directories: checked before any work, written through a staging directory.

The policy (README, "Output directories"): a command writes into ``--out``
only when the directory is new, empty, or holds nothing but files of that
command's own earlier runs; anything else is refused unless ``--force``. The
results are written into a hidden staging directory ``DIR/.partial-*`` and
moved into place only when the command succeeds; an output the new run did not
produce (e.g. ``track_series.npz`` from an earlier ``--series`` run) is removed
then, so old and new results never mix. On failure, Ctrl-C or SIGTERM the
staging directory is removed, and ``DIR`` too when this run created it.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType

from delta.errors import RobotenisError

STAGING_PREFIX = ".partial-"


class OutputDirError(RobotenisError):
    """An output directory that cannot hold the results (a file, unwritable, foreign files)."""


def ensure_output_dir(path: str | Path, outputs: Iterable[str] = (), force: bool = False,
                      command: str = "") -> Path:
    """Check that ``path`` can receive a command's ``outputs``; creates nothing.

    Refuses a path that is an existing file, a directory that is not writable,
    a missing directory whose nearest existing ancestor is not a writable
    directory, and (unless ``force``) a directory holding files other than
    ``outputs``. Writability is proved by creating and removing a probe file.

    Raises
    ------
    OutputDirError
        Naming the path and what to do.
    """
    path = Path(path)
    who = f"robotenis {command}" if command else "this command"
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"--out {str(path)!r} is an existing file, not a directory; "
                             "choose another --out")
    probe_in = path
    while not probe_in.exists():
        if probe_in.parent == probe_in:
            break
        probe_in = probe_in.parent
    if not probe_in.is_dir():
        raise OutputDirError(f"--out {str(path)!r} cannot be created: {str(probe_in)!r} is not a "
                             "directory; choose another --out")
    try:
        with tempfile.NamedTemporaryFile(dir=probe_in, prefix=".robotenis-probe-"):
            pass
    except OSError as exc:
        raise OutputDirError(f"--out {str(path)!r} is not writable ({exc.strerror or exc} in "
                             f"{str(probe_in)!r}); choose another --out") from None
    if path.is_dir() and not force:
        own = set(outputs)
        foreign = sorted(p.name for p in path.iterdir()
                         if p.name not in own and not p.name.startswith(STAGING_PREFIX))
        if foreign:
            raise OutputDirError(
                f"--out {str(path)!r} holds files {who} did not write ({', '.join(foreign[:3])}"
                f"{', ...' if len(foreign) > 3 else ''}); choose a new or empty directory, or pass "
                "--force to write beside them")
    return path


class OutputDir:
    """``with OutputDir(path, outputs) as stage:`` write into ``stage``; moved to ``path`` on success.

    The directory is checked (:func:`ensure_output_dir`) when the object is
    built, so build it before the expensive work.
    """

    def __init__(self, path: str | Path, outputs: Iterable[str], force: bool = False,
                 command: str = "") -> None:
        self.outputs = tuple(outputs)
        self.path = ensure_output_dir(path, self.outputs, force, command)
        self.written: list[Path] = []

    def __enter__(self) -> Path:
        missing = [p for p in (self.path, *self.path.parents) if not p.exists()]
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self.stage = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.path))
        except OSError as exc:
            raise OutputDirError(f"cannot create --out {str(self.path)!r}: {exc.strerror or exc}; "
                                 "choose another --out") from None
        self._created = missing  # removed again on failure, deepest first
        return self.stage

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self._commit()
            return
        shutil.rmtree(self.stage, ignore_errors=True)
        for p in self._created:
            try:
                p.rmdir()  # only if still empty
            except OSError:
                break

    def _commit(self) -> None:
        staged = {p.name for p in self.stage.iterdir()}
        for name in self.outputs:  # stale outputs of an earlier run
            old = self.path / name
            if name not in staged and (old.is_file() or old.is_symlink()):
                old.unlink()
            elif name not in staged and old.is_dir():
                shutil.rmtree(old)
        for name in sorted(staged):
            target = self.path / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            (self.stage / name).replace(target)
            self.written.append(target)
        self.stage.rmdir()
