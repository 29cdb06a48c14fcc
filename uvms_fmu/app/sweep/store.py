"""The per-case record store of a sweep: ``<out>/<name>/cases/<key>.json``, one record per case
(status, metrics, error, worker, wall time), keyed by the case's identity (:mod:`.identity`),
written atomically as each case completes; what makes a sweep resumable and a repeated one free."""

from __future__ import annotations

import datetime
import json
import os
from pathlib import Path

from uvms_fmu.app.paths import writable_folder


class Store:
    """Case records as ``<folder>/cases/<key>.json``, written atomically as they complete."""

    def __init__(self, folder: Path):
        self.folder = writable_folder(folder)
        self.cases = writable_folder(self.folder / "cases")

    def path(self, key: str) -> Path:
        return self.cases / f"{key}.json"

    def get(self, key: str) -> dict | None:
        p = self.path(key)
        try:
            return json.loads(p.read_text())
        except (OSError, ValueError):
            return None

    def put(self, rec: dict) -> None:
        rec = {**rec, "finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
        tmp = self.path(rec["key"]).with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(rec, indent=1))
        os.replace(tmp, self.path(rec["key"]))
