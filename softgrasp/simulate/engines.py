"""Physics engines for the slip tests, and :func:`simulate_plan` (plan + rank -> report).

An engine maps a rebuilt grasp (:class:`~softgrasp.simulate.rebuild.PlannedGrasp`) to its
slip tests: ``run(grasp, tests, grip_force, settings) -> list[SlipTest]``. Three are
registered (:data:`ENGINES`):

``mujoco``
    One contact per pad with the plan's soft cone: torsional friction ``mu e_n`` read
    from the plan (:mod:`softgrasp.simulate.plan_check`). Checks everything downstream of
    the contact model; ``--pieces`` chooses what the pads touch.
``mujoco-bed``
    Each pad a Winkler bed of many compliant point contacts pressed into the mesh
    (:mod:`softgrasp.simulate.bed_check`): ``e_n`` is not read, torsion emerges.
``drake``
    Drake's hydroelastic contact (``softgrasp.simulate.drake_engine``, the optional extra
    ``drake``), loaded only when asked for.

An engine that needs an optional package is registered lazily (:func:`optional_runner`):
asking for it without the package raises one ``ImportError`` that names the ``pip``
line. An engine may list, in any test's ``details["fallbacks"]``, lines on anything it
used in place of what was asked for; the report gathers them.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from .plan_check import SlipTest, _plain, _tests, run_tests
from .rebuild import PlannedGrasp, grasp_from_plan

if TYPE_CHECKING:
    import trimesh

    from ..planner import PlanResult
    from ..surface import Surface

__all__ = ["ENGINES", "Engine", "SimulationReport", "get_engine", "optional_runner",
           "register_engine", "simulate_plan"]

Runner = Callable[[PlannedGrasp, tuple, float, Any], list]


@dataclass(frozen=True)
class Engine:
    """One physics engine of ``softgrasp simulate --engine``.

    Attributes
    ----------
    name : str
    description : str
        One line for the command's help.
    load : callable
        ``load() -> run``: imports what the engine needs and returns its runner
        ``run(grasp, tests, grip_force, settings) -> list[SlipTest]``; raises
        ``ImportError`` (saying what to install) when it cannot.
    uses_pieces : bool
        The engine honours ``pieces`` (``"mesh"`` or ``"probe"`` collision pieces); an
        engine that presses the object's mesh itself accepts only ``"mesh"``.
    version : callable
        ``version() -> str``: the engine's name and version for the report.
    """

    name: str
    description: str
    load: Callable[[], Runner]
    uses_pieces: bool
    version: Callable[[], str]


ENGINES: dict[str, Engine] = {}


def register_engine(entry: Engine) -> Engine:
    """Add (or replace) an engine of :data:`ENGINES`."""
    ENGINES[entry.name] = entry
    return entry


def get_engine(name: str) -> Engine:
    """The registered engine ``name`` (ValueError naming the choices otherwise)."""
    if name not in ENGINES:
        raise ValueError(f"engine: must be one of {tuple(ENGINES)}, got {name!r}")
    return ENGINES[name]


def optional_runner(engine_name: str, module: str, function: str, package: str,
                    extra: str) -> Callable[[], Runner]:
    """A loader for an engine in ``module.function`` that needs ``package`` (installed
    with ``pip install 'softgrasp[extra]'``), imported only when the engine is used."""
    hint = f"pip install 'softgrasp[{extra}]'"

    def load() -> Runner:
        if importlib.util.find_spec(module) is None:
            raise ImportError(f"--engine {engine_name} is not available in this softgrasp "
                              f"(no module {module}); {hint} with a softgrasp that has it")
        if importlib.util.find_spec(package) is None:
            raise ImportError(f"--engine {engine_name} needs {package}, which is not "
                              f"installed: {hint}")
        return getattr(importlib.import_module(module), function)

    return load


def _mujoco_version() -> str:
    from .scene import import_mujoco

    return f"MuJoCo {import_mujoco().__version__}"


def _package_version(package: str, label: str) -> Callable[[], str]:
    def version() -> str:
        from importlib.metadata import PackageNotFoundError
        from importlib.metadata import version as installed

        try:
            return f"{label} {installed(package)}"
        except PackageNotFoundError:
            return label

    return version


def _load_mujoco() -> Runner:
    from .scene import import_mujoco

    import_mujoco()
    return run_tests


def _load_bed() -> Runner:
    from .scene import import_mujoco

    import_mujoco()
    from .bed_check import run_bed_tests

    return run_bed_tests


register_engine(Engine("mujoco", "one soft contact per pad, torsional friction mu*e_n from "
                       "the plan", _load_mujoco, True, _mujoco_version))
register_engine(Engine("mujoco-bed", "each pad a Winkler bed of point contacts pressed into "
                       "the mesh; e_n emerges", _load_bed, False, _mujoco_version))
register_engine(Engine("drake", "Drake hydroelastic compliant pads (optional extra 'drake')",
                       optional_runner("drake", "softgrasp.simulate.drake_engine",
                                       "run_drake_tests", "pydrake", "drake"),
                       False, _package_version("drake", "Drake")))


@dataclass(frozen=True)
class SimulationReport:
    """All slip tests of one candidate.

    Attributes
    ----------
    source, units : str
        The plan's object and units.
    rank, index : int
        The candidate's rank and its index in the plan.
    pieces : str
        The collision pieces asked for: ``"mesh"`` or ``"probe"``.
    tests : list of SlipTest
    settings : dataclass
        The engine's settings (``SimSettings`` for ``mujoco``, ``BedSettings`` for
        ``mujoco-bed``).
    mujoco_version : str or None
        MuJoCo's version when the engine is MuJoCo.
    seconds : float
        Wall time of the tests.
    engine : str
        The engine that ran them.
    pieces_used : tuple of str
        Per pad, what it touched: ``"mesh"`` or ``"probe"`` (an engine that presses the
        mesh itself: ``"mesh"``).
    fallbacks : tuple of str
        One line for everything used in place of what was asked for (a pad whose mesh
        pieces fell back to a probe sphere, and why).
    engine_version : str
    """

    source: str
    units: str
    rank: int
    index: int
    pieces: str
    tests: list
    settings: Any
    mujoco_version: str | None
    seconds: float
    engine: str = "mujoco"
    pieces_used: tuple = ()
    fallbacks: tuple = ()
    engine_version: str = ""

    @property
    def unstable(self) -> tuple:
        """The tests whose simulation was unstable."""
        return tuple(t for t in self.tests if t.instability)

    def instability_message(self, grip_option: str = "grip_force") -> str:
        """One line on the unstable tests ("" when none was), with what to change.

        ``grip_option`` names the setting of the torsion and worst tests' grip force
        (``--grip-force`` on the command line).
        """
        bad = self.unstable
        if not bad:
            return ""
        user = [t for t in bad if t.test != "grip"]
        force = user[0].grip_force if user else bad[0].predicted
        which = (f"{grip_option} {force:g} N" if user
                 else f"the plan's min_grip_force ({force:g} N)")
        timestep = _timestep(self.settings)
        step = f"the time step {timestep:g} s" if timestep else "the time step"
        # MuJoCo zeroes a larger control outright; below it, stiff pads tunnel or diverge.
        why = ("is above MuJoCo's limit of 1e10 N" if force > 1e10 else
               f"is too large for {step}")
        return (f"simulation unstable in {', '.join(t.test for t in bad)} (no result, not "
                f"a hold): {bad[0].instability}; {which} {why}")

    def to_dict(self) -> dict:
        """The JSON of ``softgrasp simulate`` (a contract: ``tests`` is a list of objects
        with ``test``, ``predicted``, ``simulated``, ``ratio`` and, for ``grip``,
        ``held_at_1.1`` and ``slipped_at_0.9``; ``outcome`` is ``"unstable"`` when any
        test's is, else ``"ok"``; ``engine``, ``pieces_used`` and ``fallbacks`` say what
        was simulated)."""
        return {
            "outcome": "unstable" if self.unstable else "ok",
            "source": self.source, "units": self.units, "candidate_rank": self.rank,
            "candidate_index": self.index, "engine": self.engine, "pieces": self.pieces,
            "pieces_used": list(self.pieces_used), "fallbacks": list(self.fallbacks),
            "quantities": {"grip": "N (pad normal force: the larger of the two, or their "
                                   "mean, as the plan's min_grip_force is defined; see "
                                   "details.min_grip_force_is)",
                           "torsion": "N*m (torque about the closing axis)",
                           "worst": "N (wrench magnitude along the wrench ball's weakest "
                                    "direction, torques divided by torque_scale)",
                           "ratio": "simulated / predicted"},
            "tests": [t.to_dict() for t in self.tests],
            "settings": _plain(asdict(self.settings)) if _is_dataclass(self.settings)
            else None,
            "mujoco_version": self.mujoco_version,
            "engine_version": self.engine_version,
            "seconds": round(self.seconds, 4),
        }


def _is_dataclass(value) -> bool:
    from dataclasses import is_dataclass

    return is_dataclass(value) and not isinstance(value, type)


def _timestep(settings) -> float | None:
    """The time step of an engine's settings (nested ``sim`` for the bed), if it has one."""
    for owner in (settings, getattr(settings, "sim", None)):
        value = getattr(owner, "timestep", None)
        if isinstance(value, (int, float)):
            return float(value)
    return None


def _default_settings(name: str, settings):
    if settings is not None:
        return settings
    if name == "mujoco":
        from .scene import SimSettings

        return SimSettings()
    if name == "mujoco-bed":
        from .bed import BedSettings

        return BedSettings()
    return None


def _fallbacks(grasp: PlannedGrasp, tests: list, uses_pieces: bool) -> tuple:
    lines = list(grasp.fallbacks) if uses_pieces else []
    for t in tests:
        lines.extend(str(line) for line in t.details.get("fallbacks", ()))
    return tuple(dict.fromkeys(lines))


def _grip_force(value, grasp: PlannedGrasp) -> float:
    """The torsion and worst tests' motor force per pad, N (default twice the plan's
    ``min_grip_force``)."""
    if value is None:
        return 2.0 * grasp.min_grip_force
    return _checked_force(value)


def _checked_force(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0):
        raise ValueError(f"grip_force: must be a positive number of newtons, got {value!r}")
    return float(value)


def simulate_plan(
    plan: str | os.PathLike | dict | PlanResult, candidate: int,
    test: str | Iterable[str] = "all", pieces: str = "mesh",
    grip_force: float | None = None, settings: Any = None,
    mesh: Surface | trimesh.Trimesh | str | os.PathLike | None = None,
    engine: str | None = None,
) -> SimulationReport:
    """Rebuild a planned grasp in a physics engine and run its slip tests.

    Parameters
    ----------
    plan : path, dict or PlanResult
        The JSON of ``softgrasp plan`` (or its dict / the result it came from).
    candidate : int
        Rank of the candidate (1 = best).
    test : {"grip", "torsion", "worst", "all", "lift"} or sequence of them
        ``"lift"`` (alone) is the lift-and-shake execution test
        (:mod:`softgrasp.simulate.lift`) on the ``mujoco-bed`` pads.
    pieces : {"mesh", "probe"}
        Collision pieces of the ``mujoco`` engine (:mod:`softgrasp.simulate.rebuild`);
        the other engines press the mesh itself and take only ``"mesh"``.
    grip_force : float, optional
        Motor force per pad for ``torsion`` and ``worst``, N (default: twice the plan's
        ``min_grip_force``); for ``lift`` a fixed squeeze instead of the settings'.
    settings : optional
        The engine's settings (``SimSettings``; ``BedSettings`` for ``mujoco-bed``;
        ``LiftSettings`` for ``lift``).
    mesh : optional
        The object, instead of reloading the plan's ``source``.
    engine : {"mujoco", "mujoco-bed", "drake"}, optional
        See :data:`ENGINES` (default ``mujoco``; ``mujoco-bed`` for ``lift``, the only
        engine it runs on).

    Returns
    -------
    SimulationReport

    Raises
    ------
    ImportError
        The engine's package is not installed (the message says what to install).
    ValueError
        Bad input (named).
    """
    if _is_lift(test):
        return _simulate_lift(plan, candidate, pieces, grip_force, settings, mesh, engine)
    engine = engine or "mujoco"
    entry = get_engine(engine)
    run = entry.load()
    names = _tests(test)
    if not entry.uses_pieces and pieces != "mesh":
        raise ValueError(f"pieces: --engine {engine} presses the pads into the mesh "
                         f"itself; 'probe' pieces belong to --engine mujoco")
    start = time.perf_counter()
    grasp = grasp_from_plan(plan, candidate, pieces if entry.uses_pieces else "probe", mesh)
    tests: list[SlipTest] = run(grasp, names, _grip_force(grip_force, grasp), settings)
    for t in tests:
        if grasp.notes and entry.uses_pieces:
            t.details["notes"] = list(grasp.notes)
    mujoco_version = None
    if engine.startswith("mujoco"):
        mujoco_version = _mujoco_version().split(" ", 1)[1]
    pieces_used = grasp.pieces_used if entry.uses_pieces else ("mesh",) * len(grasp.contacts)
    return SimulationReport(grasp.source, grasp.units, grasp.rank, grasp.index, pieces,
                            tests, _default_settings(engine, settings), mujoco_version,
                            time.perf_counter() - start, engine, tuple(pieces_used),
                            _fallbacks(grasp, tests, entry.uses_pieces), entry.version())


def _is_lift(test) -> bool:
    names = (test,) if isinstance(test, str) or test is None else tuple(test)
    if "lift" not in names:
        return False
    if names != ("lift",):
        raise ValueError(f"test: the lift test runs alone, got {names!r}")
    return True


def _simulate_lift(plan, candidate: int, pieces: str, grip_force, settings, mesh,
                   engine: str | None) -> SimulationReport:
    """:func:`simulate_plan` for the lift-and-shake test (on the bed pads only)."""
    from .lift import LiftSettings, run_lift_test

    if engine not in (None, "mujoco-bed"):
        raise ValueError(f"engine: the lift test runs on --engine mujoco-bed (pads as "
                         f"Winkler beds pressed into the mesh, no e_n read), got {engine!r}")
    if pieces != "mesh":
        raise ValueError("pieces: the lift test presses the pads into the mesh itself; "
                         "'probe' pieces belong to the slip tests of --engine mujoco")
    if grip_force is not None:
        grip_force = _checked_force(grip_force)
    settings = settings if settings is not None else LiftSettings()
    entry = get_engine("mujoco-bed")
    entry.load()
    start = time.perf_counter()
    grasp = grasp_from_plan(plan, candidate, "probe", mesh)
    tests = run_lift_test(grasp, ("lift",), grip_force, settings)
    return SimulationReport(grasp.source, grasp.units, grasp.rank, grasp.index, "mesh",
                            tests, settings, _mujoco_version().split(" ", 1)[1],
                            time.perf_counter() - start, entry.name,
                            ("mesh",) * len(grasp.contacts), _fallbacks(grasp, tests, False),
                            entry.version())
