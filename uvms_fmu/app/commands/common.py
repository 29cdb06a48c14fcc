"""What every ``uvms`` command shares: signal handling, option types, the scenario options
and the output folders (uvms_fmu.app.cli builds the parser from the command modules)."""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import signal
from pathlib import Path

from uvms_fmu.app import paths
from uvms_fmu.errors import OutputPathError

DEFAULT_OUT = Path("results")
EXIT_CODES = {"SIGINT": 130, "SIGTERM": 143}


class Stop(BaseException):
    """Raised by the signal handler outside the master's step loop."""

    def __init__(self, name: str):
        super().__init__(name)
        self.name = name


class Signals:
    """SIGINT/SIGTERM -> flag while a run is in progress (polled by the master between macro
    steps), -> :class:`Stop` elsewhere."""

    def __init__(self):
        self.received = None
        self.deferred = 0

    def install(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum, frame):
        self.received = signal.Signals(signum).name
        if not self.deferred:
            raise Stop(self.received)

    def poll(self):
        return self.received

    @contextlib.contextmanager
    def defer(self):
        self.deferred += 1
        try:
            yield
        finally:
            self.deferred -= 1
        if self.received and not self.deferred:
            raise Stop(self.received)


SIGNALS = Signals()


def positive_float(option):
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{text} s must be a positive, finite number of seconds")
        return v

    conv.__name__ = option
    return conv


def step_or_auto(text):
    """--step: a positive number of seconds or 'auto' (the error-controlled step)."""
    return "auto" if text == "auto" else positive_float("--step")(text)


def positive_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v} must be >= 1")
    return v


def precision(text):
    if text == "full":
        return "full"
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not 'full' or a number of significant digits 1..17") from None
    if not 1 <= v <= 17:
        raise argparse.ArgumentTypeError(f"{v} significant digits: must be 1..17 or 'full'")
    return v


def patterns(text):
    # commas inside [...] belong to a structured name (vehicle.added_mass[1,2]), not the list
    pats = [p.strip() for p in re.split(r",(?![^\[]*\])", text)]
    if not all(pats):
        raise argparse.ArgumentTypeError(
            f"{text!r}: empty pattern (PATTERN[,PATTERN...], e.g. 'vehicle.nu.*,arm.tau.*')"
        )
    return pats


def assignment(text):
    """``--param KEY=VALUE`` (the value read as TOML); a malformed one is a usage error."""
    from uvms_fmu.app.scenario import parse_assignment
    from uvms_fmu.errors import ScenarioError

    try:
        return parse_assignment(text)
    except ScenarioError as e:
        raise argparse.ArgumentTypeError(f"{e.field}: {e.problem}") from None


def num(x, decimals: int = 4) -> str:
    """A number for a table: ``decimals`` decimals, no negative zero (``-0.0000`` -> ``0.0000``),
    ``nan`` for a missing value."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "nan"
    s = f"{x:.{decimals}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s


def scenario_from_args(path, args):
    """The scenario file with the command line's --stop-time, --set and --param applied."""
    from uvms_fmu.app import scenario

    scn = scenario.load_scenario(path)
    params = dict(getattr(args, "param", None) or ())
    return scenario.with_overrides(
        scn,
        stop_time=getattr(args, "stop_time", None),
        parameter_set=getattr(args, "set", None),
        params=params,
        system=getattr(args, "system", None),
    )


def out_folder(base: str, sub: str) -> Path:
    """``base/sub``, created; :class:`OutputPathError` naming ``--out`` if impossible."""
    b = Path(base)
    if b.exists() and not b.is_dir():
        raise OutputPathError(f"--out {base}: exists and is not a folder (--out names the results folder)")
    return paths.writable_folder(b / sub, f"--out {base}")


def remove_empty(folders) -> None:
    """Remove the folders this run created (innermost first) that are still empty."""
    for d in reversed(folders):
        with contextlib.suppress(OSError):
            d.rmdir()  # only an empty folder


def scenario_opts(sp, stop_time=True):

    from uvms_fmu.physics.params import PARAMETER_SETS

    if stop_time:
        sp.add_argument(
            "--stop-time",
            type=positive_float("--stop-time"),
            metavar="T",
            help="stop time in s (default: the scenario's); the macro step must divide it",
        )
    sp.add_argument(
        "--system",
        metavar="SYSTEM",
        help="run the scenario in this system instead of its own: a package system (uvms, uvms_dp, uvms_armctl, "
        "uvms_contact) or a system file (a system TOML of docs/systems.md, an SSD, an .ssp), relative to the "
        "current folder",
    )
    sp.add_argument(
        "--set", choices=tuple(PARAMETER_SETS), help="parameter set (default: the scenario's; docs/parameters.md)"
    )
    sp.add_argument(
        "--param",
        type=assignment,
        action="append",
        metavar="KEY=VALUE",
        help="override one parameter (repeatable): a physics key a scenario's [parameters] may set, e.g. "
        "orion7r.mass_air=60 or environment.current_ned=[0.2,0,0] (uvms params lists them with units), "
        "or an FMU parameter instance.variable, e.g. vehicle.n_substeps=2; the value is read as TOML",
    )


def run_opts(sp):

    from uvms_fmu.app.scenario import COUPLINGS
    from uvms_fmu.cosim.master import ORDERINGS
    from uvms_fmu.cosim.results import DEFAULT_PRECISION

    sp.add_argument(
        "--out", default=str(DEFAULT_OUT), help="results folder (default: results/); one sub-folder per scenario"
    )
    sp.add_argument(
        "--step",
        type=step_or_auto,
        help="macro step in s, positive and dividing the stop time, or 'auto' (error-controlled, with --tolerance; rows every 10 ms) (default: the scenario's)",
    )
    sp.add_argument(
        "--tolerance",
        type=float,
        metavar="RAD",
        help="with --step auto: the bound on the roll, pitch and yaw error over the run, rad, in (0, 0.1] (default: the scenario's)",
    )
    scenario_opts(sp)
    sp.add_argument("--ordering", choices=ORDERINGS, help="master ordering (default: the scenario's)")
    sp.add_argument(
        "--coupling",
        choices=tuple(COUPLINGS),
        help="vehicle-arm coupling variant (default: the scenario's; docs/coupling.md)",
    )
    sp.add_argument(
        "--reference",
        action="store_true",
        help="also compute the monolithic reference: drawn dotted black, and the difference co-simulation minus reference in two more panels",
    )
    sp.add_argument("--no-plot", action="store_true", help="write the CSV only")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.add_argument(
        "--record",
        type=patterns,
        action="append",
        metavar="PATTERN[,PATTERN]",
        help="glob patterns over 'instance.variable' Real variables to record, e.g. 'vehicle.nu.*,arm.tau.*' (repeatable); "
        "the summary columns (vehicle position_ned and euler, arm q) are always recorded. Default: those plus each "
        "component's record list (fmus/*/component.toml: arm qd, tau, ee_position, coupling.mount_power and "
        "tau_manipulator in the thesis system; thrust and DP commands with the DP controller)",
    )
    sp.add_argument(
        "--record-every",
        type=positive_int,
        default=1,
        metavar="N",
        help="record every N-th macro step (default 1; t = 0 and the last point always)",
    )
    sp.add_argument(
        "--format",
        choices=("csv", "npz"),
        default="csv",
        help="results file: csv (default) or npz (exact and compact: one float64 array per column and metadata.json, "
        "np.load(f)['vehicle.euler.pitch']; uvms_fmu.cosim.results.read_results)",
    )
    sp.add_argument(
        "--precision",
        type=precision,
        default=DEFAULT_PRECISION,
        metavar="DIGITS|full",
        help=f"CSV significant digits 1..17 (default {DEFAULT_PRECISION}, as Results.save: %%.17g round-trips every "
        "float64; fewer shorten the file, 10 is about 1e-10 relative); 'full' = 17",
    )
