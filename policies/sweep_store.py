"""A sweep folder's records on disk: where a cell's result and run live, how a result is
written (atomically, its paths relative to the folder) and when a stored one stands for a
cell of the plan (``policies/sweep.py`` runs the cells, ``sweep_report.py`` reads them)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

Spec = dict[str, Any]
Result = dict[str, Any]

NOT_CONFIG = ("out", "run_dir", "resume", "progress", "device", "threads")
"""Args fields that do not change what a cell computes: a finished cell still counts as
done when only these differ (another --out path, another device)."""


LATER_FIELDS = {"speed": "air"}
"""Args and eval-world fields added after records were written, at the value those records
ran with (a record without one ran so)."""


def config_of(d: dict) -> dict:
    """What must match for a stored result to stand for a spec (or vice versa)."""
    ev = d["eval"]
    if isinstance(ev, dict) and isinstance(ev.get("world"), dict):
        ev = {**ev, "world": {**LATER_FIELDS, **ev["world"]}}
    args = {**LATER_FIELDS, **d["args"]}
    return {"algo": d["algo"], "eval": ev, "mission_hash": d.get("mission_hash"),
            "args": {k: v for k, v in args.items() if k not in NOT_CONFIG}}


def result_path(spec: Spec) -> Path:
    return Path(spec["out_dir"]) / "cells" / f"{spec['cell']}.json"


def run_dir_of(r: dict, out: Path) -> Path:
    """A cell's run folder: ``runs/<cell>`` of the sweep folder ``out`` (where
    ``sweep.make_spec`` puts it), not the path stored in its record — so a sweep folder moved
    or cloned elsewhere reads the same."""
    return Path(out) / "runs" / r["cell"]


_PATH_FIELDS = (("args", "out"), ("args", "run_dir"), ("train", "out"), ("train", "run_dir"))


def portable(res: Result, out: Path | str) -> Result:
    """``res`` with the paths it records of its files relative to the sweep folder ``out``
    (absolute ones would tie the folder to the machine and the path it ran in)."""
    base = Path(out).resolve()
    res = dict(res)
    for part, key in _PATH_FIELDS:
        d = res.get(part)
        if not isinstance(d, dict) or not isinstance(d.get(key), str):
            continue
        p = Path(d[key])
        if p.is_absolute() and p.is_relative_to(base):
            res[part] = d = dict(d)
            d[key] = p.relative_to(base).as_posix()
    return res


def write_json(path: Path, obj: Any) -> None:
    """Atomically: a temp file beside it, then a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    tmp.replace(path)


def record(spec: Spec, res: Result) -> None:
    """Store a finished cell's result (``cells/<cell>.json``) and drop its ``resume.pt``
    (the replay buffer: hundreds of MB, only needed to continue a killed cell)."""
    if res.get("status") != "ok":
        return
    write_json(result_path(spec), portable(res, spec["out_dir"]))
    (Path(spec["args"]["run_dir"]) / "resume.pt").unlink(missing_ok=True)


def stored_result(spec: Spec) -> Result | None:
    """The finished result of this cell, if one is stored; a stored result of another
    configuration raises ``ValueError`` with the first field that differs."""
    p = result_path(spec)
    try:
        res = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    if res.get("status") != "ok":
        return None
    have, want = config_of(res), config_of(spec)
    if have != want and {**have, "eval": None} == {**want, "eval": None} \
            and Path(spec["args"]["out"]).is_file():
        return {**res, "stale_eval": True}  # trained alike, evaluated otherwise: evaluate again
    if have != want:
        ha, wa = have.pop("args"), want.pop("args")
        diff = [f"{k}={ha.get(k)!r} (now {wa.get(k)!r})" for k in sorted(set(ha) | set(wa))
                if ha.get(k) != wa.get(k)]
        diff += [f"{k}={have[k]!r} (now {want[k]!r})" for k in want if have.get(k) != want[k]]
        raise ValueError(f"{p} was run with {', '.join(diff[:3])}")
    return res


# -- one cell ------------------------------------------------------------------------------
