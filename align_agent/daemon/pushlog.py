"""``pushes.jsonl``: one record per push (DESIGN §5.6), written on the IO thread."""

from __future__ import annotations

import json
import logging
import math

log = logging.getLogger("align_agent")

MEASUREMENT_KEYS = ("index", "measured", "reason", "force_mean_n", "settle_s")


class PushLog:
    """Opened in ``log_dir``; without it (a read-only disk) the daemon flies and says so."""

    def __init__(self, log_dir, submit):
        self.submit = submit
        try:
            log_dir.mkdir(parents=True, exist_ok=True)
            self.file = open(log_dir / "pushes.jsonl", "a", buffering=1)
        except OSError as e:  # no logs is reported (and counted by the tlog), never a reason not to fly
            log.error("logging disabled: %s", e)
            self.file = None

    def write(self, record, delta: float, measurement: dict | None) -> None:
        """The machine's push ``record`` with the push's δ and, when it measured during this
        push, the measurement's result."""
        rec = record.as_dict()
        rec["delta"] = delta if math.isfinite(delta) else None
        lm = measurement
        if lm is not None and lm.get("t_aligned") is not None and lm["t_aligned"] >= rec["t_push"]:
            rec["measurement"] = {k: lm.get(k) for k in MEASUREMENT_KEYS}
        if self.file is not None:
            self.submit(self.file.write, json.dumps(rec) + "\n")

    def close(self) -> None:
        if self.file is not None:
            self.submit(self.file.close)  # after the records queued before it


__all__ = ["PushLog"]
