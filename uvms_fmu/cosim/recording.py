"""Recording of a run's communication points and the error text of a failed FMI call.

:class:`Recorder` keeps the rows in one preallocated array (memory checked before the run) or
hands them to a :class:`uvms_fmu.cosim.results.ResultWriter` in chunks; :func:`fmu_error`
turns an FMI error status into the :class:`~uvms_fmu.errors.CoSimulationError` the user sees.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np

from uvms_fmu.errors import CoSimulationError, InitializationError, ResourceLimitError
from uvms_fmu.cosim.instances import STATUS
from uvms_fmu.cosim.ops import Fail
from uvms_fmu.cosim.results import Results, csv_header

__all__ = ["Recorder", "to_csv", "fmu_error", "available_memory"]


def available_memory() -> Optional[int]:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), or ``None``."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def to_csv(results: np.ndarray, path: Union[str, Path]) -> Path:
    """Write a results array (structured, ``'time'`` first) as CSV with a header row."""
    path = Path(path)
    names = results.dtype.names or ()
    data = np.column_stack([results[n] for n in names]) if len(results) else np.zeros((0, len(names)))
    np.savetxt(path, data, delimiter=",", header=csv_header(names), comments="", fmt="%.17g")
    return path


def as_structured(rec: np.ndarray, n: int, names: Sequence[str]) -> Results:
    """The first ``n`` rows of the buffer as :class:`~uvms_fmu.cosim.results.Results`."""
    return Results.from_matrix(names, rec[:n])


class Recorder:
    """Rows ``[time, columns...]`` of one run, taken from a value array at slots ``col_idx``.

    Args:
        names: column names after ``'time'``.
        n_rows: rows the run will record (memory check, sink hint).
        sink: a ResultWriter or ``None`` (keep the rows in memory).
        what: the run's description for the memory error.
    """

    def __init__(self, names: Sequence[str], col_idx: np.ndarray, n_rows: int, sink: Any = None, what: str = "the run"):
        self.names = ["time"] + list(names)
        self.col_idx = col_idx
        self.sink = sink
        ncol = len(self.names)
        if sink is None:
            need = n_rows * ncol * 8
            avail = available_memory()
            if avail is not None and need > avail:
                raise ResourceLimitError(
                    f"{what}: the in-memory result "
                    f"({n_rows} rows x {ncol} columns x 8 B = {need / 2**30:.3g} GiB) exceeds "
                    f"the available memory ({avail / 2**30:.3g} GiB); record fewer points "
                    "(record_every) or stream to a file (sink=uvms_fmu.cosim.results.ResultWriter)"
                )
            self.buf = np.full((n_rows, ncol), np.nan)
        else:
            from uvms_fmu.cosim.results import CHUNK_ROWS

            self.buf = np.full((min(CHUNK_ROWS, n_rows), ncol), np.nan)
            sink.open(self.names, expected_rows=n_rows)
        self.cap = len(self.buf)
        self.fill = 0  # rows of buf that are complete
        self.flushed = 0  # rows handed to the sink

    def add(self, t: float, values: np.ndarray) -> None:
        """Record the row of time ``t`` from the value array ``values``."""
        if self.fill == self.cap:
            self.flush()
        row = self.buf[self.fill]
        row[0] = t
        np.take(values, self.col_idx, out=row[1:], mode="clip")
        self.fill += 1

    def add_rows(self, times: np.ndarray, rows: np.ndarray) -> None:
        """Record the rows ``rows`` (one per time of ``times``, the recorded columns in
        :attr:`col_idx` order) at once."""
        k, n = 0, len(times)
        while k < n:
            if self.fill == self.cap:
                self.flush()
            m = min(n - k, self.cap - self.fill)
            block = self.buf[self.fill : self.fill + m]
            block[:, 0] = times[k : k + m]
            block[:, 1:] = rows[k : k + m]
            self.fill += m
            k += m

    def flush(self) -> None:
        if self.sink is not None and self.fill:
            self.sink.write(self.buf[: self.fill])
            self.flushed += self.fill
            self.fill = 0

    def so_far(self) -> np.ndarray:
        """The rows recorded so far (with a sink: its decimated preview)."""
        if self.sink is None:
            return as_structured(self.buf, self.fill, self.names)
        return self.sink.preview() if getattr(self.sink, "names", None) else as_structured(self.buf, 0, self.names)

    def fail(self, text: str, t_done: Optional[float], results: np.ndarray, output_csv=None) -> None:
        """After a failure: mark the sink partial with ``text`` and the time reached, or write
        ``results`` (the rows so far) to ``output_csv``."""
        if self.sink is not None:
            self.sink.abort(text, t_done)
        elif output_csv is not None:
            to_csv(results, output_csv)

    def finish(self, output_csv=None) -> Any:
        """Commit the sink and return it, or the structured array (also to ``output_csv``)."""
        if self.sink is not None:
            self.sink.commit()
            return self.sink
        results = as_structured(self.buf, self.fill, self.names)
        if output_csv is not None:
            to_csv(results, output_csv)
        return results


def fmu_error(info: Any, f: Fail, phase: str, messages: Sequence[tuple], results: np.ndarray) -> CoSimulationError:
    """The error of FMI call failure ``f`` of component ``info`` (a ComponentInfo): the
    instance, the function and status, when, the variable named in the FMU's last log message,
    that message, and the rows recorded so far."""
    msgs = [m for (st, _, m) in messages if st >= 1]
    variable = None
    for m in reversed(msgs):
        for cand in re.findall(r"'([A-Za-z_][\w.\[\]]*)'", m):
            if cand in info.vars:
                variable = cand
                break
        if variable:
            break
    label = STATUS[f.status] if 0 <= f.status < 6 else str(f.status)
    where = "during initialisation" if phase != "step" else f"in the step from t = {f.t:.9g} s"
    text = f"FMU instance {info.name!r} ({info.path.name}): {f.function} returned {label} {where}"
    if variable:
        text += f"; variable {variable!r}"
    if msgs:
        text += "; FMU log: " + " | ".join(ln.strip() for ln in msgs[-1].splitlines() if ln.strip())
    text += f"; {len(results)} communication points recorded"
    cls = InitializationError if phase != "step" else CoSimulationError
    return cls(
        text,
        instance=info.name,
        variable=variable,
        time=f.t,
        function=f.function,
        status=f.status,
        log=msgs,
        results=results,
    )
