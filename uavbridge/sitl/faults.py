"""Handler faults: counted, printed once per kind with its traceback, then summarized at
most every ``SUMMARY_S`` — a bug in one handler must never stop N vehicles flying."""

from __future__ import annotations

import sys
import time
import traceback
from collections import Counter

SUMMARY_S = 10.0


class FaultLog:
    def __init__(self, counters: Counter) -> None:
        self.counters = counters
        self._seen: dict[str, float] = {}   # kind → wall time of its last printed line
        self._since: Counter = Counter()    # kind → faults not printed since then

    def record(self, what: str, e: BaseException) -> None:
        """Call from an ``except`` block: ``what`` names the kind ("handling PARAM_SET")."""
        self.counters["handler_error"] += 1
        now = time.monotonic()
        last = self._seen.get(what)
        if last is None:
            self._seen[what] = now
            print(f"sitl: error {what}: {e!r} (counted; later ones summarized)", file=sys.stderr)
            traceback.print_exc()
        elif now - last >= SUMMARY_S:
            n = self._since.pop(what, 0) + 1
            self._seen[what] = now
            print(f"sitl: error {what}: {n} more ({e!r})", file=sys.stderr)
        else:
            self._since[what] += 1
