"""Physics check of predicted grasp resistance: slip tests in MuJoCo (optional extra ``sim``).

Pipeline stage: after the planner. It rebuilds a planned grasp in MuJoCo with the
planned soft contacts (``mu``, ``en``) and measures the load at which the object slips:

- :mod:`softgrasp.simulate.scene`: :class:`GraspScene` / :class:`PadSpec` (plain data) and
  :func:`build_model` (the MJCF of two force-driven pads and the object);
- :mod:`softgrasp.simulate.slip`: :func:`ramp_test` and :func:`hold_test`, slip detected
  from relative velocities at the pads;
- :mod:`softgrasp.simulate.rebuild`: :func:`grasp_from_candidate` (a candidate and its
  surface -> the scene), :func:`grasp_from_plan` (the same from a plan JSON);
- :mod:`softgrasp.simulate.plan_check`: :func:`run_tests` (a rebuilt grasp -> ``grip``,
  ``torsion`` and ``worst`` tests, each predicted / simulated / ratio) and the predictions;
- :mod:`softgrasp.simulate.bed` and :mod:`softgrasp.simulate.bed_check`: the ``mujoco-bed``
  engine, each pad a Winkler bed of compliant point contacts whose ``e_n`` emerges;
- :mod:`softgrasp.simulate.engines`: the engines (``mujoco``, ``mujoco-bed``, ``drake``)
  and :func:`simulate_plan` (plan + candidate rank + engine -> report).

SI units throughout (m, N, N·m). ``mujoco`` is imported only when a model is built, so
this package imports without it.
"""

from softgrasp.simulate.bed import BedSettings
from softgrasp.simulate.engines import (
    ENGINES,
    Engine,
    SimulationReport,
    get_engine,
    register_engine,
    simulate_plan,
)
from softgrasp.simulate.plan_check import TESTS, SlipTest, predictions, run_tests
from softgrasp.simulate.rebuild import (
    PlanFieldError,
    PlannedGrasp,
    grasp_from_candidate,
    grasp_from_plan,
)
from softgrasp.simulate.scene import (
    CONTACT_PIECES,
    GraspScene,
    PadSpec,
    SimSettings,
    build_model,
)
from softgrasp.simulate.slip import HoldResult, RampResult, SlipRig, hold_test, ramp_test

__all__ = [
    "CONTACT_PIECES",
    "ENGINES",
    "TESTS",
    "BedSettings",
    "Engine",
    "GraspScene",
    "HoldResult",
    "PadSpec",
    "PlanFieldError",
    "PlannedGrasp",
    "RampResult",
    "SimSettings",
    "SimulationReport",
    "SlipRig",
    "SlipTest",
    "build_model",
    "get_engine",
    "grasp_from_candidate",
    "grasp_from_plan",
    "hold_test",
    "predictions",
    "ramp_test",
    "register_engine",
    "run_tests",
    "simulate_plan",
]
