"""``softgrasp simulate``: a planned grasp's slip tests in a physics engine.

The command's options and its run; the engines and the tests are
:mod:`softgrasp.simulate` (imported only when the command runs, with MuJoCo or Drake).
"""

from __future__ import annotations

import argparse
import math
import sys

from .cli_options import count, number

__all__ = ["ENGINE_NAMES", "add_simulate", "run_simulate"]

# The registered engines (softgrasp.simulate.engines.ENGINES), named here so that the
# parser does not import the engines' libraries; a test keeps the two the same.
ENGINE_NAMES = ("mujoco", "mujoco-bed", "drake")


def add_simulate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "simulate",
        help="check a planned grasp's predicted resistance in a physics engine (slip tests)",
        description="Rebuild one candidate of a plan JSON in a physics engine (object, two "
        "force-driven pads) and run slip tests: grip (hold the weight at 0.9x and 1.1x the "
        "predicted min_grip_force, and the force at which it slips), torsion (torque about "
        "the closing axis against F mu (e_n1 + e_n2)), worst (a wrench along the wrench "
        "ball's weakest direction against 2 F epsilon). Engines: mujoco (one soft contact "
        "per pad with mu and mu*e_n from the plan), mujoco-bed (each pad a Winkler bed of "
        "point contacts pressed into the mesh: e_n is not read, torsion emerges from "
        "friction), drake (hydroelastic compliant pads). Needs the optional extra: pip "
        "install 'softgrasp[sim]' (MuJoCo) or 'softgrasp[drake]'.",
    )
    p.add_argument("plan", help="plan JSON written by 'softgrasp plan --json'")
    p.add_argument("--candidate", type=count(1), required=True, metavar="RANK",
                   help="rank of the candidate to simulate (1 = best)")
    p.add_argument("--test", choices=("grip", "torsion", "worst", "all", "lift"),
                   default="all", help="which slip test to run (default all), or the "
                   "lift-and-shake execution test")
    p.add_argument("--engine", choices=ENGINE_NAMES, default=None,
                   help="physics engine and contact model (default mujoco: one contact per "
                   "pad with the plan's e_n; mujoco-bed for --test lift, its only engine)")
    p.add_argument("--pieces", choices=("mesh", "probe"), default="mesh",
                   help="mujoco engine: what the pads touch, the convex hull of the mesh "
                   "under each pad (default) or a sphere tangent at the planned contact "
                   "point; the other engines press the mesh itself")
    p.add_argument("--grip-force", type=number("positive"), default=None, metavar="N",
                   help="motor force per pad for torsion and worst, N (default: twice the "
                   "plan's min_grip_force)")
    p.add_argument("--grip-multiple", type=number("positive"), default=None, metavar="K",
                   help="--test lift: squeeze per pad as K times the plan's min_grip_force "
                   "(default 2; --grip-force sets a fixed squeeze instead)")
    p.add_argument("--lift-config", metavar="TOML", default=None,
                   help="--test lift: its settings (a [lift] table or top-level keys; "
                   "see softgrasp.simulate.lift.LiftSettings for the keys and defaults)")
    p.add_argument("--json", metavar="OUT", help="write the results as JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _print_lift(data: dict, json_path: str | None) -> None:
    print(f"{data['source']}: candidate rank {data['candidate_rank']} (index "
          f"{data['candidate_index']}), lift-and-shake on {data['engine']} "
          f"({data['engine_version']}), {data['seconds']:.2f} s")
    for t in data["tests"]:
        where = f" in {t['phase']}" if t["phase"] else ""
        print(f"lift: {t['outcome']}{where} ({'success' if t['success'] else 'failure'}): "
              f"squeeze {t['grip_force']:.4g} N per pad (plan's min_grip_force "
              f"{t['min_grip_force']:.4g} N), object moved {t['max_translation_m'] * 1e3:.3g} mm"
              f" and turned {math.degrees(t['max_rotation_rad']):.3g} deg in the hand, "
              f"lifted {t['lifted_m'] * 1e3:.3g} mm")
    if json_path:
        print(f"wrote {json_path}")


def _print_report(data: dict, json_path: str | None) -> None:
    if data["tests"] and data["tests"][0]["test"] == "lift":
        _print_lift(data, json_path)
        return
    used = ", ".join(f"pad {i}: {p}" for i, p in enumerate(data["pieces_used"], start=1))
    print(f"{data['source']}: candidate rank {data['candidate_rank']} (index "
          f"{data['candidate_index']}), engine {data['engine']} ({data['engine_version']}), "
          f"pieces {data['pieces']} ({used}), {data['seconds']:.2f} s")
    for line in data["fallbacks"]:
        print(f"warning: {line}", file=sys.stderr)
    print(f"{'test':<8} {'predicted':>11} {'simulated':>11} {'ratio':>7}  unit")
    for t in data["tests"]:
        simulated = t["outcome"] if t["simulated"] is None else f"{t['simulated']:.5g}"
        ratio = "-" if t["ratio"] is None else f"{t['ratio']:.4f}"
        extra = ""
        if t["test"] == "grip":  # None: that hold was unstable
            held, slipped = ("-" if t[k] is None else t[k] for k in ("held_at_1.1",
                                                                     "slipped_at_0.9"))
            extra = f"  held at 1.1x: {held}, slipped at 0.9x: {slipped}"
        print(f"{t['test']:<8} {t['predicted']:>11.5g} {simulated:>11} {ratio:>7}  "
              f"{t['unit']}{extra}")
    if json_path:
        print(f"wrote {json_path}")


def _lift_settings(args: argparse.Namespace):
    """The lift test's settings from ``--lift-config`` and ``--grip-multiple`` (None for
    the slip tests, which take neither)."""
    if args.test != "lift":
        for option, value in (("--grip-multiple", args.grip_multiple),
                              ("--lift-config", args.lift_config)):
            if value is not None:
                raise ValueError(f"{option} belongs to --test lift, not --test {args.test}")
        return None
    from dataclasses import replace

    from .simulate.lift import LiftSettings, load_lift_settings

    settings = load_lift_settings(args.lift_config) if args.lift_config else LiftSettings()
    if args.grip_multiple is not None:
        settings = replace(settings, grip_multiple=args.grip_multiple)
    return settings


def run_simulate(args: argparse.Namespace) -> int:
    from .outputs import check_outputs, write_json

    check_outputs([(args.json, ())], args.force, inputs=[args.plan])
    settings = _lift_settings(args)
    try:
        from .simulate import simulate_plan

        report = simulate_plan(args.plan, args.candidate, test=args.test, pieces=args.pieces,
                               grip_force=args.grip_force, engine=args.engine,
                               settings=settings)
    except ImportError as exc:
        raise ValueError(str(exc)) from None
    data = report.to_dict()
    if args.json:
        write_json(data, args.json, overwrite=args.force)
    if not args.quiet:
        _print_report(data, args.json)
    unstable = report.instability_message("--grip-force")
    if unstable:  # a failed run: said even with --quiet
        print(f"softgrasp simulate: error: {unstable}", file=sys.stderr)
        return 1
    return 0
