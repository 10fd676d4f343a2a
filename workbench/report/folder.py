"""Report folders replaced as one unit: ``index.html`` and ``results.json`` never come from two runs.

:func:`replace_folder` writes the new files into a staging folder beside the report folder
(``.NAME.new-PID-TOKEN``, fsynced), then swaps the two folders.

Guarantee. On Linux, with a filesystem that supports ``renameat2(RENAME_EXCHANGE)`` (ext4, xfs,
btrfs, tmpfs), the swap is that one system call: at every instant the path ``NAME`` is a folder
holding either the complete old files or the complete new ones, so a ``kill -9`` at any moment
leaves the old pair or the new pair, never a mix. A first write is one ``rename(2)`` of the
staging folder. Elsewhere the portable fallback renames ``NAME`` aside to ``.NAME.old-PID-TOKEN``
and the staging folder to ``NAME``: still never a mix, but a kill between the two renames leaves
no ``NAME`` until the next write, which puts the old folder back before anything else.

Leftovers. Staging and retired folders are dot-named siblings, never ``NAME`` itself, so they are
never mistaken for a report. The next write to the same folder removes those whose process
(``PID``) is gone; a live writer's staging is left alone.

The report folder belongs to the report: besides ``index.html`` and ``results.json`` it may hold
nothing but a temporary file of an in-place page write (``workbench report``) killed midway, because
the swap replaces the folder as a whole (:func:`check_output_folder` refuses a folder with other
entries before a run starts).
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import secrets
import shutil
import sys
from pathlib import Path

from workbench.errors import OutputPathError

#: the entries a report folder may hold
REPORT_FILES = ("index.html", "results.json")
#: characters the staging suffix adds to the folder's name: ".", ".new-", a PID (<= 10 digits), "-", 12 hex
SUFFIX_LENGTH = 1 + 5 + 10 + 1 + 12
_LEFTOVER = re.compile(r"\.(?P<name>.+)\.(?P<kind>new|old)-(?P<pid>\d+)-[0-9a-f]{12}$")
#: a temporary file of :func:`workbench.files.write_atomic` (``workbench report`` rewrites the page in place)
_PAGE_TEMPORARY = re.compile(r"\.(index\.html|results\.json)\.[0-9a-z_]+\.tmp$")
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _renameat2():
    """libc's ``renameat2`` with its argument types, or ``None`` (not Linux, or a C library without it)."""
    if not sys.platform.startswith("linux"):
        return None
    function = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if function is not None:
        function.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
        function.restype = ctypes.c_int
    return function


_RENAMEAT2 = _renameat2()


def exchange(first: Path, second: Path) -> bool:
    """Swap two existing paths atomically (``renameat2(RENAME_EXCHANGE)``); ``False`` where that is unsupported."""
    if _RENAMEAT2 is None:
        return False
    if _RENAMEAT2(_AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(second))


def _sync_folder(folder: Path) -> None:
    handle = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(handle)
    finally:
        os.close(handle)


def _write(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8") as stream:
        stream.write(text)
        stream.flush()
        os.fsync(stream.fileno())


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def _sibling(folder: Path, kind: str) -> Path:
    return folder.parent / f".{folder.name}.{kind}-{os.getpid()}-{secrets.token_hex(6)}"


def clean_leftovers(folder: Path) -> None:
    """Remove the staging and retired siblings of ``folder`` left by killed (or interrupted) writes: those of
    processes that are gone and this process's own; if ``folder`` itself is missing after a killed fallback swap,
    its retired copy is put back first."""
    if not folder.parent.is_dir():
        return
    for entry in sorted(folder.parent.iterdir()):
        match = _LEFTOVER.match(entry.name)
        pid = int(match["pid"]) if match else 0
        if match is None or match["name"] != folder.name or (pid != os.getpid() and _alive(pid)):
            continue
        if match["kind"] == "old" and not folder.exists():
            os.rename(entry, folder)
        else:
            shutil.rmtree(entry, ignore_errors=True)


def _foreign(folder: Path) -> list[str]:
    """Entries of ``folder`` that are not the report's: a killed in-place page write's temporary file is the
    report's (the swap removes it with the old folder)."""
    return sorted(entry.name for entry in folder.iterdir()
                  if entry.name not in REPORT_FILES and not _PAGE_TEMPORARY.match(entry.name))


def check_output_folder(folder) -> Path:
    """Refuse, before a run, a report folder that cannot be written; returns its real path.

    Raises
    ------
    OutputPathError
        A file where the folder (or one of its parents) should be, a folder holding entries other than
        :data:`REPORT_FILES`, a name longer than the filesystem allows (with the staging suffix), a path
        longer than ``PATH_MAX``, a read-only folder, or a parent where a folder cannot be created
        (read-only, no permission).
    """
    folder = Path(os.path.realpath(folder))
    existing = folder
    while not os.path.exists(existing):  # False, not an error, for a name or path too long
        existing = existing.parent
    if not existing.is_dir():
        raise OutputPathError(f"{existing}: is a file, not a folder; cannot write the report in {folder}")
    name_max = os.pathconf(existing, "PC_NAME_MAX")
    path_max = os.pathconf(existing, "PC_PATH_MAX")
    too_long = [part for part in folder.parent.parts if len(os.fsencode(part)) > name_max]
    if too_long:
        raise OutputPathError(f"{folder}: the folder name {too_long[0][:40]}... is {len(os.fsencode(too_long[0]))} "
                              f"bytes; the filesystem allows at most {name_max}")
    if len(os.fsencode(folder.name)) + SUFFIX_LENGTH > name_max:
        raise OutputPathError(f"{folder}: the name {folder.name[:40]}... is {len(os.fsencode(folder.name))} bytes; "
                              f"a report folder's name has at most {name_max - SUFFIX_LENGTH} here (the filesystem "
                              f"allows {name_max})")
    if len(os.fsencode(folder)) + SUFFIX_LENGTH + 20 > path_max:
        raise OutputPathError(f"{folder}: the path is {len(os.fsencode(folder))} bytes; at most "
                              f"{path_max - SUFFIX_LENGTH - 20} here")
    if existing == folder:
        try:
            foreign = _foreign(folder)
        except OSError as error:
            raise OutputPathError(f"{folder}: cannot list the folder ({error.strerror})") from error
        if foreign:
            raise OutputPathError(f"{folder}: holds {len(foreign)} {'entry' if len(foreign) == 1 else 'entries'} "
                                  f"besides the report ({', '.join(foreign[:3])}{', ...' if len(foreign) > 3 else ''}); "
                                  "the report replaces its folder as a whole: give a new or empty folder")
        if not os.access(folder, os.W_OK | os.X_OK, effective_ids=True):
            raise OutputPathError(f"{folder}: is read-only; the report replaces the files in it")
        existing = folder.parent
    probe = existing / _sibling(folder, "new").name
    try:
        probe.mkdir()
        probe.rmdir()
    except OSError as error:
        raise OutputPathError(f"{folder}: cannot create folders in {existing} ({error.strerror})") from error
    return folder


def replace_folder(folder, files: dict[str, str]) -> Path:
    """Make ``folder`` hold exactly ``files`` (name → UTF-8 text), replacing its previous content as one unit.

    See the module docstring for the guarantee. On a failure before the swap the staging folder is
    removed and ``folder`` is untouched; the previous content is removed only after the swap.

    Returns
    -------
    pathlib.Path
        The real path of ``folder``.
    """
    folder = Path(os.path.realpath(folder))
    folder.parent.mkdir(parents=True, exist_ok=True)
    clean_leftovers(folder)
    if folder.exists() and (not folder.is_dir() or _foreign(folder)):
        check_output_folder(folder)  # raises the precise OutputPathError
    staging, retired = _sibling(folder, "new"), _sibling(folder, "old")
    staging.mkdir()
    try:
        for name, text in files.items():
            _write(staging / name, text)
        _sync_folder(staging)
        if not folder.exists():
            os.rename(staging, folder)
        elif exchange(staging, folder):
            staging, retired = retired, staging  # the old files are now at the staging name
        else:
            os.rename(folder, retired)
            os.rename(staging, folder)
        _sync_folder(folder.parent)
    except BaseException:
        if retired.exists() and not folder.exists():
            os.rename(retired, folder)  # the fallback stopped between its two renames: the old folder goes back
        shutil.rmtree(staging, ignore_errors=True)
        shutil.rmtree(retired, ignore_errors=True)  # the swap was done: the old files go
        raise
    shutil.rmtree(retired, ignore_errors=True)
    return folder
