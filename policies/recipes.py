"""Training recipes (``policies/recipes.yaml``): per mission and algorithm, the ``Args``
fields that make ``uavbridge train --mission M --algo A`` reproduce the shipped policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from uavbridge.errors import UserError

RECIPES_FILE = Path(__file__).resolve().parent / "recipes.yaml"


def recipe(mission: str, algo: str, fields: list[str]) -> dict[str, Any]:
    """The recipe of ``algo`` on the mission named ``mission`` ({} when there is none);
    a field the algorithm's ``Args`` lacks is an error naming the file."""
    table = yaml.safe_load(RECIPES_FILE.read_text()) or {}
    r = (table.get(mission) or {}).get(algo) or {}
    bad = [k for k in r if k not in fields]
    if bad:
        raise UserError(f"{RECIPES_FILE}: {mission}.{algo}: unknown field "
                        f"{', '.join(bad)}")
    return dict(r)
