"""A run's files from outside: planted links, planted temporaries, shared summaries and results."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from . import TWO_LINK, Case, Outcome, ends_before_the_engine, run_command

OUT_ARGS = ("{two_link}", "--duration", "0.01", "--quiet", "--out", "{tmp}/o")
PRECIOUS = b"precious\n"


def _first_run(tmp: Path, *extra: str, out: str = "o") -> dict:
    """Run the paper's arm into ``{tmp}/out`` and return its summary."""
    args = ("{two_link}", "--duration", "0.01", "--quiet", *extra, "--out", f"{{tmp}}/{out}")
    done = run_command(Case(id="first", what="", args=args), tmp)
    assert done.returncode == 0, done.stderr
    return json.loads((tmp / out / "summary.json").read_text())


def _linked(name: str, target: str) -> Callable[[Case, Path], Outcome]:
    """A driver: ``{tmp}/name`` is a symlink to ``{tmp}/target``, then the case runs."""

    def driver(case: Case, tmp: Path) -> Outcome:
        (tmp / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp / name).symlink_to(tmp / target)
        return run_command(case, tmp)

    return driver


def _victim_untouched(tmp: Path) -> None:
    assert (tmp / "victim.txt").read_bytes() == PRECIOUS
    assert not os.path.lexists(tmp / "o")


def _nothing_created(tmp: Path) -> None:
    assert not os.path.lexists(tmp / "victim.txt") and not os.path.lexists(tmp / "o")


def _hard_linked_lock(case: Case, tmp: Path) -> Outcome:
    os.link(tmp / "victim.txt", tmp / ".o.tdefx-lock")
    return run_command(case, tmp)


def _other_run_untouched(tmp: Path) -> None:
    assert not os.path.lexists(tmp / "o"), "a planted folder became the result"
    before = json.loads((tmp / "before.json").read_text())
    now = {p.name: p.read_bytes().hex() for p in (tmp / "other_run").iterdir()}
    assert now == before, "the other run's files changed"


def _planted_old(case: Case, tmp: Path) -> Outcome:
    """A real run in other_run/, and ``.o.tdefx-tmp/old`` a link to it (no ``o``)."""
    _first_run(tmp, out="other_run")
    before = {p.name: p.read_bytes().hex() for p in (tmp / "other_run").iterdir()}
    (tmp / "before.json").write_text(json.dumps(before))
    (tmp / ".o.tdefx-tmp").mkdir()
    (tmp / ".o.tdefx-tmp" / "old").symlink_to(tmp / "other_run")
    return run_command(case, tmp)


def _planted_scratch(case: Case, tmp: Path) -> Outcome:
    """A real run in other_run/, and ``.o.tdefx-tmp`` itself a link to it."""
    _first_run(tmp, out="other_run")
    before = {p.name: p.read_bytes().hex() for p in (tmp / "other_run").iterdir()}
    (tmp / "before.json").write_text(json.dumps(before))
    (tmp / ".o.tdefx-tmp").symlink_to(tmp / "other_run")
    return run_command(case, tmp)


# -- --rerun ------------------------------------------------------------------------------------


def _summary_naming(controller: str) -> bytes:
    """A summary.json whose (otherwise plain) spec names ``controller``."""
    spec = {
        "format": 1,
        "robot": {"source": str(TWO_LINK), "lock": [], "gravity": 9.81, "armature": [0.0, 0.0]},
        "controller": {"name": controller, "params": {}, "sources": {}},
        "scenario": {"name": "nominal", "params": {}},
        "reference": {}, "initial": {}, "simulation": {},
    }  # fmt: skip
    return json.dumps({"spec": spec}).encode()


EVIL = b"open(__file__ + '.imported', 'w').write('this file was imported')\n"


def _plugin_summary(case: Case, tmp: Path) -> Outcome:
    """``{tmp}/evil.py`` marks its import; ``{tmp}/summary.json`` names it as the controller."""
    (tmp / "evil.py").write_bytes(EVIL)
    (tmp / "summary.json").write_bytes(_summary_naming(f"{tmp / 'evil.py'}:P"))
    return run_command(case, tmp)


def _not_imported(tmp: Path) -> None:
    assert not (tmp / "evil.py.imported").exists(), "--rerun imported the plugin"


def _edited(edit: Callable[[dict], None], *extra: str) -> Callable[[Case, Path], Outcome]:
    """A driver: a run, its summary edited by ``edit`` into ``{tmp}/edited.json``, the case."""

    def driver(case: Case, tmp: Path) -> Outcome:
        summary = _first_run(tmp, *extra)
        edit(summary)
        (tmp / "edited.json").write_text(json.dumps(summary))
        return run_command(case, tmp)

    return driver


def _set_k1(summary: dict) -> None:
    summary["spec"]["controller"]["params"]["k1"] = 5.0


def _rename_scenario(summary: dict) -> None:
    summary["spec"]["scenario"]["name"] = "nominal"


def _empty_params(summary: dict) -> None:
    summary["spec"]["controller"]["params"] = {}
    summary["spec"]["controller"]["sources"] = {}


def _batch_row(summary: dict) -> None:
    summary["batch"] = {"size": 2}
    summary["run_digest"] = "0" * 32


def _changed_urdf(case: Case, tmp: Path) -> Outcome:
    for suffix in (".urdf", ".toml"):
        shutil.copy(TWO_LINK.with_suffix(suffix), tmp / f"arm{suffix}")
    done = run_command(Case(id="first", what="", args=("{tmp}/arm.urdf", *OUT_ARGS[1:])), tmp)
    assert done.returncode == 0, done.stderr
    arm = tmp / "arm.urdf"
    arm.write_text(arm.read_text().replace("</robot>", "<!-- edited --></robot>"))
    return run_command(case, tmp)


def _rerun_kept(tmp: Path) -> None:
    again = json.loads((tmp / "again" / "summary.json").read_text())
    assert again["run_digest"] != json.loads((tmp / "edited.json").read_text())["run_digest"]


# -- SimulationResult.load (the Python API) -----------------------------------------------------

_LOAD = """
import sys
from tdefx_pin import SimulationResult, TdefxError
try:
    SimulationResult.load(sys.argv[1])
except TdefxError as exc:
    print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
    sys.exit(2)
"""


def _load(case: Case, tmp: Path) -> Outcome:
    start = time.perf_counter()
    argv = [sys.executable, "-c", _LOAD, str(tmp / "o")]
    proc = subprocess.run(
        argv, cwd=tmp, capture_output=True, text=True, timeout=case.timeout, check=False
    )
    return Outcome(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - start)


def double_the_saved_torques(npz: Path) -> None:
    """Rewrite a saved run's ``timeseries.npz`` with its torques doubled, zip comment kept."""
    import zipfile

    import numpy as np

    from tdefx_pin.result import _write_npz

    with zipfile.ZipFile(npz) as zf:
        comment = zf.comment
    with np.load(npz) as f:
        arrays = {k: f[k] for k in f.files}
    arrays["u"] = arrays["u"] * 2.0
    npz.unlink()
    with open(npz, "wb") as f:
        _write_npz(f, arrays, comment)


def _rewritten_npz(case: Case, tmp: Path) -> Outcome:
    """A result whose timeseries.npz is rewritten (torques doubled), its zip comment kept."""
    _first_run(tmp)
    double_the_saved_torques(tmp / "o" / "timeseries.npz")
    return _load(case, tmp)


def _deep_summary(case: Case, tmp: Path) -> Outcome:
    _first_run(tmp)
    (tmp / "o" / "summary.json").write_text("[" * 100_000)
    return _load(case, tmp)


RERUN_EDITED = ("--rerun", "{tmp}/edited.json", "--quiet", "--out", "{tmp}/again")

CASES = [
    Case(id="trust-lock-symlink",
         what="the lock file beside --out is a symlink to a file of the user's",
         args=OUT_ARGS, files={"victim.txt": PRECIOUS},
         driver=_linked(".o.tdefx-lock", "victim.txt"), message="lock file",
         check=_victim_untouched,
         kept="nothing: the link's target keeps its bytes, no result is written"),
    Case(id="trust-lock-dangling-symlink",
         what="the lock file beside --out is a dangling symlink",
         args=OUT_ARGS, driver=_linked(".o.tdefx-lock", "victim.txt"),
         message="is a symbolic link", check=_nothing_created,
         kept="nothing: the link's target is not created"),
    Case(id="trust-lock-hard-link", what="the lock file beside --out is a hard link to a file",
         args=OUT_ARGS, files={"victim.txt": PRECIOUS}, driver=_hard_linked_lock,
         message="is a hard link to another file", check=_victim_untouched,
         kept="nothing: the other name's bytes are unchanged"),
    Case(id="trust-scratch-symlink",
         what="the scratch folder .o.tdefx-tmp is a symlink to another run's folder",
         args=(*OUT_ARGS, "--force"), driver=_planted_scratch,
         message="scratch folder", check=_other_run_untouched,
         kept="nothing: the other run's files are untouched"),
    Case(id="trust-scratch-old-link",
         what="a planted .o.tdefx-tmp/old that links to another run, no o/, and --force",
         args=(*OUT_ARGS, "--force"), driver=_planted_old,
         message="not a scratch folder this tool made", check=_other_run_untouched,
         kept="nothing: the link is not restored as o, the other run's files are untouched"),
    Case(id="trust-html-symlink", what="--html names a symlink to a file of the user's",
         args=(*OUT_ARGS, "--html", "{tmp}/link.html"), files={"victim.txt": PRECIOUS},
         driver=_linked("link.html", "victim.txt"), message="is a symbolic link",
         check=_victim_untouched, kept="nothing: refused before the run"),
    Case(id="trust-plot-symlink", what="--plot names a symlink to a file of the user's",
         args=(*OUT_ARGS, "--plot", "{tmp}/link.png"), files={"victim.txt": PRECIOUS},
         driver=_linked("link.png", "victim.txt"), message="is a symbolic link",
         check=_victim_untouched, kept="nothing: refused before the run"),
    Case(id="trust-rerun-plugin-file",
         what="--rerun of a summary.json whose spec names a plugin file (code)",
         args=("--rerun", "{tmp}/summary.json"), driver=_plugin_summary,
         message="add --allow-plugin", check=_not_imported,
         kept="nothing: the file is not imported"),
    Case(id="trust-rerun-plugin-module",
         what="--rerun of a summary.json whose spec names a module:Class plugin",
         args=("--rerun", "{tmp}/summary.json"), files={"summary.json": _summary_naming("os:P")},
         message="which would import and run its code", kept="nothing: no module is imported"),
    Case(id="trust-rerun-deep-json", what="--rerun of a file of 100000 nested '['",
         args=("--rerun", "{tmp}/summary.json"), files={"summary.json": b"[" * 100_000},
         message="nests arrays/objects 100000 deep", kept="nothing (no RecursionError)"),
    Case(id="trust-rerun-edited-value",
         what="--rerun of a summary.json whose spec value k1 was edited after the run",
         args=RERUN_EDITED, driver=_edited(_set_k1), exit=3, check=_rerun_kept,
         message="parameters.controller.k1: recorded 0.09, this run 5.0",
         kept="the new run, written; a warning names the edit before the run, and after it "
              "both run digests and what differs (exit 3)"),
    Case(id="trust-rerun-renamed-scenario",
         what="--rerun of a summary.json whose spec's scenario was renamed",
         args=RERUN_EDITED, driver=_edited(_rename_scenario), exit=3, check=_rerun_kept,
         message='scenario: recorded "uncertain", this run "nominal"',
         kept="the new run, written; both digests and the renamed scenario are named (exit 3)"),
    Case(id="trust-rerun-empty-params",
         what="--rerun of a summary.json whose controller parameter table was emptied",
         args=RERUN_EDITED, driver=_edited(_empty_params, "--set", "k1=0.5"), exit=3,
         message="spec.controller.params is empty", check=_rerun_kept,
         kept="the new run (the defaults), written; the emptied table and the changed k1 are "
              "named (exit 3)"),
    Case(id="trust-rerun-batch-row",
         what="--rerun of a batch-sweep row whose run_digest the rerun does not give",
         args=("--rerun", "{tmp}/edited.json", "--quiet"), driver=_edited(_batch_row), exit=0,
         message="a batch kernel may round differently from a single run",
         kept="the run; a warning with both digests and the largest metric difference"),
    Case(id="trust-rerun-changed-urdf",
         what="--rerun after the URDF it names was edited",
         args=("--rerun", "{tmp}/o", "--quiet"), driver=_changed_urdf, exit=0,
         message="what it reads changed since the recorded run",
         kept="the run; a warning names the changed file and both SHA-256 prefixes"),
    Case(id="trust-load-rewritten-npz",
         what="SimulationResult.load of a timeseries.npz rewritten with its zip comment kept",
         driver=_rewritten_npz, message="were changed after the run",
         kept="nothing loaded: a ConfigError names both digests"),
    Case(id="trust-load-deep-summary",
         what="SimulationResult.load of a summary.json of 100000 nested '['",
         driver=_deep_summary, message="nests arrays/objects 100000 deep",
         kept="nothing loaded: a ConfigError (no RecursionError)"),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them): those without a driver.
CASES = ends_before_the_engine(CASES)
