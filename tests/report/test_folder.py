"""The report pair replaced as one unit (issue 11, item 7): a kill at any moment leaves the old pair or the new
pair, and the next write removes every leftover.

The kill tests run this file as a driver in a subprocess (``python test_folder.py CONFIG``). The driver forks one
writer per step k = 1, 2, ... The writer counts every call that changes the file system (``os.mkdir``,
``os.rename``, ``os.replace``, ``os.fsync``, ``os.unlink``, ``os.rmdir``, ``renameat2``, opening a report file and
writing each half of it) and SIGKILLs itself just before the k-th, until one writer completes. Between two
counted calls the file system does not change, so these kills leave every state a kill at any moment can leave.
After each kill the driver records the folder and its siblings (SHA-256 of every file), lets a second writer die
at the same step over the leftovers, then writes once more without a kill: that write must leave nothing but
the report folder. The end-to-end test runs ``workbench tune`` through ``main`` in the driver and kills its
file-system steps the same way: the check of the report folder before the run, then the write of the pair.
"""

import ctypes
import errno
import hashlib
import itertools
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from workbench.cli import main
from workbench.errors import OutputPathError
from workbench.report import folder as report_folder
from workbench.report import render, write_report
from workbench.report.folder import check_output_folder, clean_leftovers, replace_folder

ROOT = Path(__file__).parents[2]
APPENDIX = ROOT / "designs" / "rydberg_appendix1.toml"
LEFTOVER = re.compile(r"\.report\.(new|old)-\d+-[0-9a-f]{12}")
STEPPED = ("mkdir", "rename", "replace", "fsync", "unlink", "rmdir")


def results(run_id: str) -> dict:
    """The smallest results a report renders, tagged with ``run_id``."""
    return {"schema": "workbench.results/1", "passed": True, "sizing": None, "tuning": None, "monte_carlo": None,
            "specs": [], "scenarios": [], "reproduction": [], "series": {}, "log": [],
            "design": {"name": "demo", "title": f"Demo servo, run {run_id}", "file": None, "description": ""},
            "plant": {"kind": "ValveControlledServo", "parameters": {}, "characteristics": {},
                      "operating_point": {"position": 0.5, "load_force": 0.0}},
            "controller": {"kind": "ServoController", "structure": {}, "parameters": []},
            "loop": {"K_v": 12.0, "stable": True},
            "provenance": {"workbench": "0.1.0", "python": "3.11", "dependencies": {}, "design_sha256": "",
                           "created": "2025-01-01T00:00:00Z", "run_id": run_id}}


def run_ids(texts: dict[str, str]) -> dict[str, str]:
    """The ``provenance.run_id`` each file of a pair carries."""
    return {"results.json": json.loads(texts["results.json"])["provenance"]["run_id"],
            "index.html": re.search(r'<code id="run-id">([^<]+)</code>', texts["index.html"])[1]}


def digests(texts: dict[str, str]) -> dict[str, str]:
    return {name: hashlib.sha256(text.encode()).hexdigest() for name, text in texts.items()}


def read_folder(folder: Path) -> dict[str, str]:
    return {entry.name: entry.read_text(encoding="utf-8") for entry in folder.iterdir()}


# --- the driver (runs in a subprocess) --------------------------------------------------------------------------

def state(parent: Path) -> dict:
    """Every entry of ``parent``: a folder as {file name: SHA-256}, a file as its SHA-256."""
    def digest(path):
        return hashlib.sha256(path.read_bytes()).hexdigest()
    return {entry.name: {item.name: digest(item) for item in entry.iterdir()} if entry.is_dir() else digest(entry)
            for entry in parent.iterdir()}


def unsupported_renameat2(*arguments) -> int:
    """``renameat2`` on a filesystem without ``RENAME_EXCHANGE``: fails with EINVAL (forces the fallback)."""
    ctypes.set_errno(errno.EINVAL)
    return -1


class SteppedFile:
    """A text stream whose ``write`` counts a step before each half of the text (a kill leaves half a file)."""

    def __init__(self, stream, step):
        self._stream, self._step = stream, step

    def __enter__(self):
        return self

    def __exit__(self, *exception):
        self._stream.close()

    def write(self, text: str) -> int:
        half = len(text) // 2
        self._step("write")
        self._stream.write(text[:half])
        self._stream.flush()
        self._step("write")
        return half + self._stream.write(text[half:])

    def __getattr__(self, name):
        return getattr(self._stream, name)


def arm(kill_at: int, pipe: int) -> None:
    """In a writer: name every file-system change on ``pipe``; SIGKILL just before the ``kill_at``-th."""
    count = itertools.count(1)

    def step(name):
        os.write(pipe, f"{name}\n".encode())
        if next(count) == kill_at:
            os.kill(os.getpid(), signal.SIGKILL)

    def stepped(name, function):
        def call(*arguments, **keywords):
            step(name)
            return function(*arguments, **keywords)
        return call

    for name in STEPPED:
        setattr(os, name, stepped(name, getattr(os, name)))
    report_folder._RENAMEAT2 = stepped("renameat2", report_folder._RENAMEAT2)
    report_folder.open = lambda *arguments, **keywords: SteppedFile(stepped("open", open)(*arguments, **keywords), step)


def run_writer(kill_at: int, write) -> dict:
    """Fork a writer that runs ``write()`` armed to die at step ``kill_at``: whether it was killed, its steps."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the writer: never returns
        code = 1
        try:
            os.close(read_end)
            arm(kill_at, write_end)
            write()
            code = 0
        except BaseException as error:  # noqa: BLE001 -- reported to the driver, which fails the test
            os.write(write_end, f"error {type(error).__name__}: {error}\n".encode())
        finally:
            os._exit(code)
    os.close(write_end)
    with os.fdopen(read_end, encoding="utf-8") as stream:
        lines = stream.read().splitlines()
    status = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    return {"killed": status == -signal.SIGKILL, "status": status,
            "steps": [line for line in lines if not line.startswith("error ")],
            "errors": [line for line in lines if line.startswith("error ")]}


def drive_pair(work: Path, fallback: bool, first: bool) -> dict:
    """Kill ``write_report`` of a new pair over the old pair (or, ``first``, into no folder) at every step."""
    if fallback:
        report_folder._RENAMEAT2 = unsupported_renameat2
    pages, real_render = {}, render.render_html

    def render_once(run):  # each page is rendered once (0.15 s apiece); every write still runs write_report
        run_id = run["provenance"]["run_id"]
        if run_id not in pages:
            pages[run_id] = real_render(run)
        return pages[run_id]

    render.render_html = render_once
    names = ("old", "new", "again")
    for name in names:
        write_report(results(name), work / "references" / name, with_results=True)
    references = {name: read_folder(work / "references" / name) for name in names}
    parent, folder = work / "reports", work / "reports" / "report"
    parent.mkdir()
    if not first:
        write_report(results("old"), folder, with_results=True)
    records = []
    for kill_at in itertools.count(1):
        record = run_writer(kill_at, lambda: write_report(results("new"), folder, with_results=True))
        record["after_kill"] = state(parent)
        record["again"] = run_writer(kill_at, lambda: write_report(results("again"), folder, with_results=True))
        record["after_again"] = state(parent)
        write_report(results("old"), folder, with_results=True)  # the next write, not killed
        record["after_next_write"] = state(parent)
        if first:
            shutil.rmtree(folder)
        records.append(record)
        if not record["killed"]:
            break
    return {"references": {name: digests(texts) for name, texts in references.items()},
            "run_ids": {name: run_ids(texts) for name, texts in references.items()}, "records": records}


def drive_tune(work: Path) -> dict:
    """``workbench tune`` over an old pair: its folder check and its report write killed at every step."""
    parent, folder = work / "reports", work / "reports" / "report"
    old = read_folder(folder)
    real_check, real_replace = report_folder.check_output_folder, render.replace_folder
    output = {"references": {"old": digests(old)}, "run_ids": {"old": run_ids(old)}}

    def kill_at_every_step(write) -> list[dict]:
        records = []
        for kill_at in itertools.count(1):
            record = run_writer(kill_at, write)
            record["after_kill"] = state(parent)
            real_replace(folder, old)  # the next write, not killed
            record["after_next_write"] = state(parent)
            records.append(record)
            if not record["killed"]:
                return records

    def check_with_kills(target):
        output["check_records"] = kill_at_every_step(lambda: real_check(target))
        return real_check(target)

    def replace_with_kills(target, files):
        output["references"]["new"], output["run_ids"]["new"] = digests(files), run_ids(files)
        output["records"] = kill_at_every_step(lambda: real_replace(target, files))
        return real_replace(target, files)

    report_folder.check_output_folder, render.replace_folder = check_with_kills, replace_with_kills
    output["exit_code"] = main(["tune", str(APPENDIX), "-o", str(folder), "--quiet"])
    output["final"] = state(parent)
    return output


def run_driver(tmp_path: Path, **config) -> dict:
    """Run this file as the driver in a fresh single-threaded interpreter; its records."""
    config["work"] = str(tmp_path)
    environment = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    completed = subprocess.run([sys.executable, __file__, json.dumps(config)], cwd=ROOT, env=environment,
                               capture_output=True, text=True, timeout=120, check=False)
    assert completed.returncode == 0, completed.stderr
    return json.loads((tmp_path / "records.json").read_text(encoding="utf-8"))


# --- checks of the recorded states ------------------------------------------------------------------------------

def check_kill(after: dict, before, written, fallback: bool) -> bool:
    """``after`` a killed write of ``written`` over ``before`` (a pair or ``None``): the report is exactly one of the
    two, every other entry a staging or retired folder; ``True`` when the fallback left no report folder (its old
    pair then waits, complete, in a retired sibling)."""
    leftovers = {name: entry for name, entry in after.items() if name != "report"}
    assert all(LEFTOVER.fullmatch(name) for name in leftovers), sorted(leftovers)
    report = after.get("report")
    if report is None and before is not None:
        assert fallback, "the exchange never leaves the folder missing"
        assert before in leftovers.values()
        return True
    assert report == before or report == written, "a mix, a partial pair or a pair from nowhere"
    return False


def check_records(output: dict, fallback: bool, first: bool) -> list[str]:
    """Every kill left a consistent pair and the next write cleaned up; the steps of the completed write."""
    references, records = output["references"], output["records"]
    complete = records[-1]
    assert not complete["killed"] and complete["status"] == 0 and not complete["errors"], complete
    steps = complete["steps"]
    assert [record["steps"] for record in records[:-1]] == [steps[:k] for k in range(1, len(steps) + 1)]
    old = None if first else references["old"]
    missing = 0
    for record in records:
        missing += check_kill(record["after_kill"], old, references["new"], fallback)
        if "again" in record:
            assert not record["again"]["errors"], record["again"]
            before = record["after_kill"].get("report") or old
            check_kill(record["after_again"], before, references["again"], fallback)
        assert record["after_next_write"] == {"report": references["old"]}, record["after_next_write"]
    assert missing == (1 if fallback and not first else 0)
    return steps


def _exchange_supported(tmp_path: Path) -> bool:
    first, second = tmp_path / "probe-a", tmp_path / "probe-b"
    first.mkdir()
    second.mkdir()
    (first / "mark").touch()
    supported = report_folder.exchange(first, second)
    shutil.rmtree(first)
    shutil.rmtree(second)
    return supported


#: the counted steps of a write: the parent folder (it exists), the staging folder; each file created, written
#: in two halves and fsynced; the staging folder fsynced; then the swap, the parent fsynced, the old pair removed
STAGING = ["mkdir", "mkdir", *["open", "write", "write", "fsync"] * 2, "fsync"]
SWAP = {"exchange": ["renameat2", "fsync", "unlink", "unlink", "rmdir"],
        "fallback": ["renameat2", "rename", "rename", "fsync", "unlink", "unlink", "rmdir"],
        "first-write": ["rename", "fsync"]}


@pytest.mark.parametrize("kind", SWAP)
def test_kill_at_every_write_step_leaves_one_pair(tmp_path, kind):
    fallback, first = kind == "fallback", kind == "first-write"
    if kind == "exchange" and not _exchange_supported(tmp_path):
        pytest.skip(f"{tmp_path} has no renameat2(RENAME_EXCHANGE)")
    output = run_driver(tmp_path, mode="pair", fallback=fallback, first=first)
    assert output["run_ids"] == {name: {"results.json": name, "index.html": name} for name in ("old", "new", "again")}
    assert check_records(output, fallback, first) == STAGING + SWAP[kind]


def test_kill_at_every_file_system_step_of_tune_leaves_one_pair(tmp_path):
    if not _exchange_supported(tmp_path):
        pytest.skip(f"{tmp_path} has no renameat2(RENAME_EXCHANGE)")
    folder = tmp_path / "reports" / "report"
    write_report(results("old"), folder, with_results=True)
    output = run_driver(tmp_path, mode="tune")
    assert output["exit_code"] == 1  # the book's P design misses the stiffness spec
    new_run_id = output["run_ids"]["new"]["results.json"]
    assert re.fullmatch(r"[0-9a-f]{32}", new_run_id) and output["run_ids"]["new"]["index.html"] == new_run_id
    assert check_records(output, fallback=False, first=False) == STAGING + SWAP["exchange"]
    checks = output["check_records"]  # the probe folder of check_output_folder, before the run
    assert [(check["killed"], check["steps"]) for check in checks] == [
        (True, ["mkdir"]), (True, ["mkdir", "rmdir"]), (False, ["mkdir", "rmdir"])]
    for check in checks:
        check_kill(check["after_kill"], output["references"]["old"], output["references"]["old"], fallback=False)
        assert check["after_next_write"] == {"report": output["references"]["old"]}
    assert output["final"] == {"report": output["references"]["new"]}
    assert run_ids(read_folder(folder)) == {"results.json": new_run_id, "index.html": new_run_id}


# --- replace_folder ----------------------------------------------------------------------------------------------

def _dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def siblings(folder: Path) -> list[str]:
    return sorted(entry.name for entry in folder.parent.iterdir() if entry.name != folder.name)


@pytest.fixture(params=["exchange", "fallback"])
def swap(request, monkeypatch):
    """Each test of a replacement runs with ``renameat2(RENAME_EXCHANGE)`` and with the portable fallback."""
    if request.param == "fallback":
        monkeypatch.setattr(report_folder, "_RENAMEAT2", unsupported_renameat2)
    return request.param


def test_first_write_creates_the_folder_and_its_parents(tmp_path, swap):
    folder = tmp_path / "a" / "b" / "report"
    assert replace_folder(folder, {"index.html": "page", "results.json": "{}"}) == folder
    assert read_folder(folder) == {"index.html": "page", "results.json": "{}"}
    assert siblings(folder) == []


def test_replacement_holds_exactly_the_new_files(tmp_path, swap):
    folder = tmp_path / "report"
    replace_folder(folder, {"index.html": "old page", "results.json": "old"})
    replace_folder(folder, {"index.html": "new page ü"})
    assert read_folder(folder) == {"index.html": "new page ü"}
    assert siblings(folder) == []


def test_replacement_through_a_symlink_replaces_its_target(tmp_path, swap):
    target = tmp_path / "target"
    replace_folder(target, {"index.html": "old"})
    (tmp_path / "link").symlink_to(target)
    assert replace_folder(tmp_path / "link", {"index.html": "new"}) == target
    assert (tmp_path / "link").is_symlink() and read_folder(target) == {"index.html": "new"}


def test_exchange_swaps_two_folders(tmp_path):
    if not _exchange_supported(tmp_path):
        pytest.skip(f"{tmp_path} has no renameat2(RENAME_EXCHANGE)")
    replace_folder(tmp_path / "a", {"index.html": "a"})
    replace_folder(tmp_path / "b", {"index.html": "b"})
    assert report_folder.exchange(tmp_path / "a", tmp_path / "b")
    assert read_folder(tmp_path / "a") == {"index.html": "b"} and read_folder(tmp_path / "b") == {"index.html": "a"}
    with pytest.raises(FileNotFoundError):
        report_folder.exchange(tmp_path / "a", tmp_path / "missing")


def test_exchange_reports_an_unsupported_filesystem(tmp_path, monkeypatch):
    monkeypatch.setattr(report_folder, "_RENAMEAT2", unsupported_renameat2)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert report_folder.exchange(tmp_path / "a", tmp_path / "b") is False


def test_failure_before_the_swap_leaves_the_old_folder(tmp_path, monkeypatch, swap):
    folder = tmp_path / "report"
    replace_folder(folder, {"index.html": "old", "results.json": "old"})
    calls = itertools.count(1)
    real_fsync = os.fsync

    def failing_fsync(handle):
        if next(calls) == 2:  # the second file
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(handle)

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="No space"):
        replace_folder(folder, {"index.html": "new", "results.json": "new"})
    assert read_folder(folder) == {"index.html": "old", "results.json": "old"}
    assert siblings(folder) == []


def test_interruption_after_the_swap_keeps_the_new_folder_and_no_leftover(tmp_path, monkeypatch, swap):
    """Interrupted while the parent folder is fsynced: the swap is done, so the new files stay and the old go."""
    folder = tmp_path / "report"
    replace_folder(folder, {"index.html": "old"})
    real_sync = report_folder._sync_folder

    def interrupted(path):
        if path == tmp_path:
            raise KeyboardInterrupt
        real_sync(path)

    monkeypatch.setattr(report_folder, "_sync_folder", interrupted)
    with pytest.raises(KeyboardInterrupt):
        replace_folder(folder, {"index.html": "new"})
    assert read_folder(folder) == {"index.html": "new"}
    assert siblings(folder) == []


def test_fallback_interrupted_between_its_renames_puts_the_old_folder_back(tmp_path, monkeypatch):
    monkeypatch.setattr(report_folder, "_RENAMEAT2", unsupported_renameat2)
    folder = tmp_path / "report"
    replace_folder(folder, {"index.html": "old"})
    calls = itertools.count(1)
    real_rename = os.rename

    def interrupted(source, destination):
        if next(calls) == 2:
            raise KeyboardInterrupt
        real_rename(source, destination)

    monkeypatch.setattr(os, "rename", interrupted)
    with pytest.raises(KeyboardInterrupt):
        replace_folder(folder, {"index.html": "new"})
    assert read_folder(folder) == {"index.html": "old"}
    assert siblings(folder) == []


def test_leftovers_of_dead_writers_go_and_live_ones_stay(tmp_path):
    folder = tmp_path / "report"
    replace_folder(folder, {"index.html": "current"})
    dead, token = _dead_pid(), "0123456789ab"
    for name in (f".report.new-{dead}-{token}", f".report.old-{dead}-{token}", f".report.new-{os.getpid()}-{token}",
                 f".report.new-1-{token}", f".other.new-{dead}-{token}", ".report.new-backup"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "index.html").write_text("leftover")
    replace_folder(folder, {"index.html": "next"})
    assert read_folder(folder) == {"index.html": "next"}
    assert siblings(folder) == sorted([f".report.new-1-{token}", f".other.new-{dead}-{token}", ".report.new-backup"])


def test_a_missing_folder_gets_its_retired_copy_back(tmp_path):
    """A fallback swap killed between its renames left only the retired and the staging folder."""
    folder = tmp_path / "report"
    dead = _dead_pid()
    for kind, text in (("old", "old"), ("new", "new")):
        (tmp_path / f".report.{kind}-{dead}-0123456789ab").mkdir()
        (tmp_path / f".report.{kind}-{dead}-0123456789ab" / "index.html").write_text(text)
    clean_leftovers(folder)
    assert read_folder(folder) == {"index.html": "old"}
    assert siblings(folder) == []


def test_foreign_files_are_refused_and_left_alone(tmp_path, swap):
    folder = tmp_path / "report"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    with pytest.raises(OutputPathError, match=r"holds 1 entry besides the report \(notes.txt\)"):
        replace_folder(folder, {"index.html": "new"})
    assert read_folder(folder) == {"notes.txt": "mine"}
    assert siblings(folder) == []


def test_a_killed_page_rewrite_leaves_a_temporary_the_next_swap_removes(tmp_path, swap):
    """``workbench report`` rewrites the page in place (write_atomic); killed, it leaves ``.index.html.*.tmp``."""
    folder = tmp_path / "report"
    replace_folder(folder, {"index.html": "old", "results.json": "old"})
    (folder / ".index.html.k2j_9x0a.tmp").write_text("half a pa")
    assert check_output_folder(folder) == folder
    replace_folder(folder, {"index.html": "new", "results.json": "new"})
    assert read_folder(folder) == {"index.html": "new", "results.json": "new"}


def test_write_report_gives_both_files_one_new_run_id(tmp_path):
    unnamed = results("")
    del unnamed["provenance"]["run_id"]
    write_report(unnamed, tmp_path / "one", with_results=True)
    write_report(unnamed, tmp_path / "two", with_results=True)
    one, two = run_ids(read_folder(tmp_path / "one")), run_ids(read_folder(tmp_path / "two"))
    assert one["index.html"] == one["results.json"] and two["index.html"] == two["results.json"]
    assert re.fullmatch(r"[0-9a-f]{32}", one["results.json"]) and one != two
    assert "run_id" not in unnamed["provenance"]


# --- check_output_folder -----------------------------------------------------------------------------------------

def test_check_accepts_new_empty_and_report_folders_and_leaves_nothing(tmp_path):
    (tmp_path / "empty").mkdir()
    replace_folder(tmp_path / "report", {"index.html": "page", "results.json": "{}"})
    for name in ("new/deeper", "empty", "report"):
        assert check_output_folder(tmp_path / name) == tmp_path / name
    assert sorted(entry.name for entry in tmp_path.iterdir()) == ["empty", "report"]


def test_check_resolves_symlinks(tmp_path):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    assert check_output_folder(tmp_path / "link" / "report") == tmp_path / "real" / "report"


@pytest.mark.parametrize("where", ["folder", "parent"])
def test_check_refuses_a_file_in_the_way(tmp_path, where):
    (tmp_path / "file").write_text("x")
    target = tmp_path / "file" if where == "folder" else tmp_path / "file" / "report"
    with pytest.raises(OutputPathError, match=rf"^{tmp_path / 'file'}: is a file, not a folder; cannot write the "
                                              rf"report in {target}$"):
        check_output_folder(target)


def test_check_refuses_foreign_entries_and_names_them(tmp_path):
    folder = tmp_path / "report"
    folder.mkdir()
    for name in ("a.txt", "b", "c.png", "d.csv", "index.html"):
        (folder / name).write_text("x")
    with pytest.raises(OutputPathError, match=r"holds 4 entries besides the report \(a.txt, b, c.png, \.\.\.\); "
                                              r"the report replaces its folder as a whole: give a new or empty folder"):
        check_output_folder(folder)


def test_check_refuses_names_and_paths_too_long(tmp_path):
    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    longest = name_max - report_folder.SUFFIX_LENGTH
    assert check_output_folder(tmp_path / ("r" * longest)) == tmp_path / ("r" * longest)
    with pytest.raises(OutputPathError, match=rf"the name r{{40}}\.\.\. is {longest + 1} bytes; a report folder's "
                                              rf"name has at most {longest} here \(the filesystem allows {name_max}\)"):
        check_output_folder(tmp_path / ("r" * (longest + 1)))
    with pytest.raises(OutputPathError, match=rf"the folder name p{{40}}\.\.\. is {name_max + 1} bytes; "
                                              rf"the filesystem allows at most {name_max}$"):
        check_output_folder(tmp_path / ("p" * (name_max + 1)) / "report")
    deep = tmp_path.joinpath(*["d" * 100] * (os.pathconf(tmp_path, "PC_PATH_MAX") // 100))
    with pytest.raises(OutputPathError, match=rf"the path is {len(os.fsencode(deep))} bytes; at most \d+ here$"):
        check_output_folder(deep)


def test_check_refuses_a_place_where_no_folder_can_be_created():
    with pytest.raises(OutputPathError, match=r"^/proc/report: cannot create folders in /proc \("):
        check_output_folder("/proc/report")


@pytest.mark.skipif(os.geteuid() == 0, reason="permissions do not bind root")
@pytest.mark.parametrize("where", ["parent", "folder"])
def test_check_refuses_read_only_folders(tmp_path, where):
    folder = tmp_path / "report"
    replace_folder(folder, {"index.html": "page"})
    locked = tmp_path if where == "parent" else folder
    locked.chmod(0o555)
    try:
        message = "cannot create folders in" if where == "parent" else "is read-only"
        with pytest.raises(OutputPathError, match=message):
            check_output_folder(folder)
    finally:
        locked.chmod(0o755)


def test_tune_refuses_a_folder_with_foreign_files_before_the_run(tmp_path, monkeypatch, capsys):
    def no_run(*arguments, **keywords):
        raise AssertionError("the design ran")

    monkeypatch.setattr("workbench.run.run_design", no_run)
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["tune", str(APPENDIX), "-o", str(tmp_path), "--quiet"]) == 2
    error = capsys.readouterr().err.splitlines()
    assert error == [(f"workbench: error: {tmp_path}: holds 1 entry besides the report (notes.txt); the report "
                      "replaces its folder as a whole: give a new or empty folder")]
    assert sorted(entry.name for entry in tmp_path.iterdir()) == ["notes.txt"]


if __name__ == "__main__":  # the driver of the kill tests
    CONFIG = json.loads(sys.argv[1])
    WORK = Path(CONFIG["work"])
    if CONFIG["mode"] == "pair":
        RECORDS = drive_pair(WORK, CONFIG["fallback"], CONFIG["first"])
    else:
        RECORDS = drive_tune(WORK)
    (WORK / "records.json").write_text(json.dumps(RECORDS), encoding="utf-8")
