"""The ``softgrasp`` command line.

Each subcommand is a pair of functions: ``add_<name>(subparsers)`` declares its options
and ``run_<name>(args)`` does the work; :data:`COMMANDS` lists them. User mistakes
(``ValueError``) are reported as one line on stderr with exit status 2, never as a
traceback; a ``simulate`` whose simulation was unstable says so in one line, exit status 1.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence

from . import __version__
from .cli_grippers import add_grippers, run_grippers
from .cli_options import (
    INPUT_HELP,
    add_cloud_options,
    add_units,
    area_si,
    count,
    load_input,
    number,
    parse_support,
)
from .cli_show import add_show, run_show
from .cli_simulate import add_simulate, run_simulate
from .units import readable_units


def add_decompose(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "decompose",
        help="split a mesh into quadric surface regions",
        description="Decompose a triangle mesh or a point cloud into quadric regions "
        "(ellipsoids, elliptic cylinders, planes, ...) by greedy merging of face (or point) "
        "clusters in ascending fit error.",
    )
    p.add_argument("input", help=INPUT_HELP)
    add_units(p)
    p.add_argument(
        "--threshold",
        type=number("positive"),
        default=None,
        help="largest fit error of a merge: mean squared distance in the input's units squared "
        "(default: (0.005 x half the bounding-box diagonal)^2)",
    )
    p.add_argument("--json", metavar="OUT", help="write the segments as JSON")
    p.add_argument("--figure", metavar="PNG", help="write a figure of the regions")
    p.add_argument("--colored-mesh", metavar="PLY",
                   help="write the mesh (or the cloud's points) coloured by region")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    add_cloud_options(p)


COLORED_MESH_SUFFIXES = (".ply", ".obj", ".off", ".glb")
"""Formats that keep a mesh's face colours (STL does not)."""


def run_decompose(args: argparse.Namespace) -> int:
    from .outputs import FIGURE_SUFFIXES, check_outputs, write_json
    from .report import segmentation_to_dict
    from .segmentation import decompose
    from .surface import CLOUD_SUFFIXES, is_cloud_file

    colored = CLOUD_SUFFIXES if is_cloud_file(args.input) else COLORED_MESH_SUFFIXES
    outputs = [p for p in (args.json, args.figure, args.colored_mesh) if p]
    # Before the work, so a mistake costs nothing.
    check_outputs([(args.json, ()), (args.figure, FIGURE_SUFFIXES),
                   (args.colored_mesh, colored)], args.force, inputs=[args.input])
    surface = load_input(args)
    result = decompose(surface, threshold=area_si(args.threshold, surface.scale),
                       progress=not args.quiet)
    if args.json:
        write_json(segmentation_to_dict(result), args.json, overwrite=args.force)
    if args.figure:
        from .viz import plot_segmentation

        plot_segmentation(result, args.figure)
    if args.colored_mesh:
        from .viz import export_colored

        export_colored(result, args.colored_mesh)
    if not args.quiet:
        _print_segments(result)
        for path in outputs:
            print(f"wrote {path}")
    return 0


def _print_segments(result, limit: int = 12) -> None:
    surface = result.surface
    u, to_shown = readable_units(surface.units)
    k = to_shown / surface.scale  # metres to the printed unit
    print(f"{surface.describe()}; threshold {result.threshold * k * k:.4g} {u}^2 "
          f"(RMS {math.sqrt(result.threshold) * k:.3g} {u})")
    print(f"{len(result.segments)} regions; lengths in {u}")
    print(f"{'id':>4} {'type':<26} {surface.element_name:>7} {'area':>10} "
          f"{'rms err':>9}  semi-axes")
    for s in result.segments[:limit]:
        semi = ", ".join("-" if not math.isfinite(v) else f"{v * k:#.3g}" for v in s.semi_axes)
        print(f"{s.id:>4} {s.type:<26} {s.element_count:>7} {s.area * k * k:>10.4g} "
              f"{s.rms_error * k:>9.3g}  {semi}")
    if len(result.segments) > limit:
        print(f"   ... {len(result.segments) - limit} more in the JSON")


def add_plan(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "plan",
        help="plan parallel-gripper grasps with soft flat pads",
        description="Decompose a mesh into quadric regions, generate 24 grasp postures on "
        "every ellipsoid and elliptic cylinder, reject those that are too wide, too sharp, "
        "colliding or without contact, evaluate the rest with soft-contact grasp quality and "
        "rank them by epsilon. A point cloud is planned on its points (or on a reconstructed "
        "mesh); candidates whose pads touch mostly unseen surface are flagged.",
    )
    p.add_argument("input", help=INPUT_HELP)
    add_units(p)
    p.add_argument("--gripper", metavar="FILE|NAME",
                   help="gripper TOML file (lengths in --units unless it names its own) or "
                   "preset name ('softgrasp grippers' lists them; default: an 85 mm "
                   "two-finger gripper, see softgrasp.gripper)")
    p.add_argument("--mu", type=number("non-negative"), default=None,
                   help="friction coefficient (default: the gripper's, 0.5)")
    p.add_argument("--depth", type=number("positive"), default=None,
                   help="press depth in the input's units (default: the gripper's, 2 mm)")
    p.add_argument("--threshold", type=number("positive"), default=None,
                   help="decomposition threshold, mean squared distance in the input's units "
                   "squared (as for decompose)")
    p.add_argument("--density", type=number("positive"), default=1000.0,
                   help="object density in kg/m^3 for the weight to hold (default: water)")
    p.add_argument("--mass", type=number("positive"), default=None, metavar="KG",
                   help="the object's mass in kg, when known (default: density x the "
                   "volume of its solid)")
    p.add_argument("--com", type=number(), nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="the object's centre of mass in the input's units and frame, when "
                   "known (default: the solid's centroid)")
    p.add_argument("--bodies", choices=("main", "all"), default="main",
                   help="which of the mesh's bodies make the mass: 'main' (default: those "
                   "touching the largest; stray ones are reported) or 'all'")
    p.add_argument("--gravity", type=number(), nargs=3, default=(0.0, 0.0, -1.0),
                   metavar=("X", "Y", "Z"),
                   help="direction of gravity in the object's frame (default: 0 0 -1)")
    p.add_argument("--support", default="auto", metavar="auto|none|'NX NY NZ D'",
                   help="the table the object rests on, which no gripper body may pass "
                   "below: 'auto' (default: the plane under the object's lowest point along "
                   "gravity), 'none' (the paper's setting), or the plane nx x + ny y + nz z + "
                   "d = 0 with n pointing up and d in the input's units")
    p.add_argument("--contact-model", choices=("mesh", "quadric"), default="mesh",
                   help="where the quality takes each contact's point and e_n from: 'mesh' "
                   "(default: the Winkler patch on the surface) or 'quadric' (the paper's "
                   "closed forms, Eq. 16/19, on the fitted quadric; numerical where that "
                   "patch does not fit on the pad). Statuses are judged on the surface in "
                   "both; see docs/contact_models.md")
    p.add_argument("--top", type=count(1), default=5, metavar="K",
                   help="print the K best grasps and draw the best min(K, 3) in --figure "
                   "(the JSON always lists every candidate; default 5)")
    p.add_argument("--json", metavar="OUT", help="write the plan as JSON")
    p.add_argument("--figure", metavar="PNG", help="write a figure of the best grasps")
    p.add_argument("--poses", metavar="CSV",
                   help="write the ranked grasp poses, one per row (position, quaternion "
                   "x y z w of the gripper frame: closing, approach x closing, approach)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    add_cloud_options(p, reconstruct=True)


def run_plan(args: argparse.Namespace) -> int:
    import numpy as np

    from .gripper import DEFAULT_GRIPPER, find_gripper, load_gripper
    from .outputs import FIGURE_SUFFIXES, check_outputs, write_json
    from .plan_json import plan_to_dict
    from .planner import PlanSettings, plan
    from .poses import POSE_SUFFIXES, write_poses_csv

    if not any(args.gravity):
        raise ValueError("--gravity: must not be zero, got 0 0 0")
    outputs = [p for p in (args.json, args.figure, args.poses) if p]
    gripper_file = None if args.gripper is None else find_gripper(args.gripper)
    check_outputs([(args.json, ()), (args.figure, FIGURE_SUFFIXES),
                   (args.poses, POSE_SUFFIXES)], args.force,
                  inputs=[args.input, gripper_file])
    surface = load_input(args)
    gripper = (DEFAULT_GRIPPER if gripper_file is None
               else load_gripper(gripper_file, surface.units))
    for option, field, value in (("--mu", "mu", args.mu), ("--depth", "press_depth",
                                                            args.depth)):
        if value is not None:  # the gripper's own checks, said of the option given
            si = value if field == "mu" else value * surface.scale
            try:
                gripper = gripper.replace(**{field: si})
            except ValueError as exc:
                raise ValueError(f"{option} {value:g}: {exc}") from None
    com = None if args.com is None else np.asarray(args.com, dtype=float) * surface.scale
    settings = PlanSettings(density=args.density, gravity=args.gravity, mass=args.mass,
                            center_of_mass=com, bodies=args.bodies,
                            support=parse_support(args.support, surface.scale),
                            contact_model=args.contact_model)
    result = plan(surface, gripper=gripper,
                  threshold=area_si(args.threshold, surface.scale), settings=settings,
                  progress=not args.quiet)
    data = plan_to_dict(result)
    if args.json:
        write_json(data, args.json, overwrite=args.force)
    if args.poses:
        write_poses_csv(data, args.poses)
    if args.figure:
        from .plan_figures import plot_plan

        plot_plan(result, args.figure, top=min(args.top, 3))
    if not args.quiet:
        _print_plan(data, args.top)
        for path in outputs:
            print(f"wrote {path}")
    return 0


def _print_plan(data: dict, top: int) -> None:
    u, to_shown = readable_units(data["units"])
    print(f"{data['source']}: {data['message']}")
    for warning in data.get("warnings", []):
        print(f"warning: {warning}", file=sys.stderr)
    ranked = [c for c in data["candidates"] if c["rank"] is not None]
    ranked.sort(key=lambda c: c["rank"])
    if not ranked:
        for hint in _hints(data):
            print(f"  try: {hint}")
        return
    print(f"best {min(top, len(ranked))} of {len(ranked)} ok grasps (lengths in {u}, "
          f"forces in N; torque scale {data['object']['torque_scale'] * to_shown:#.4g} {u})")
    print(f"{'rank':>4} {'cand':>4} {'region':>6} {'surface':<17} {'epsilon':>8} "
          f"{'ciocarlie':>9} {'fc':>7} {'F_min':>7} {'opening':>8}  approach / closing")
    for c in ranked[:top]:
        q = c["quality"]
        force = "-" if q["min_grip_force"] is None else f"{q['min_grip_force']:.3g}"
        direction = " ".join(f"{v:+.2f}" for v in c["approach"]) + " / " + " ".join(
            f"{v:+.2f}" for v in c["closing"])
        # A quality is null in the JSON when unknown (solver error, polyhedral hull failed).
        eps, cio, fc = ("-" if q[key] is None else f"{q[key]:.4f}"
                        for key in ("epsilon", "epsilon_ciocarlie", "epsilon_fc"))
        print(f"{c['rank']:>4} {c['index']:>4} {c['segment_id']:>6} {c['surface']:<17} "
              f"{eps:>8} {cio:>9} {fc:>7} "
              f"{force:>7} {c['opening'] * to_shown:>#8.4g}  {direction}")


def _hints(data: dict) -> list:
    """What to try when nothing was planned, from the counts by status."""
    counts, g = data["counts"], data["gripper"]
    u, to_shown = readable_units(data["units"])
    hints = []
    if not data["candidates"]:
        hints.append("--threshold T (mean squared distance, input units^2) with a larger T for "
                     "coarser regions; and check --units")
    if counts.get("too_wide"):
        hints.append(f"a gripper that opens wider (--gripper FILE or a preset, see "
                     f"'softgrasp grippers'; this one opens "
                     f"{g['max_opening'] * to_shown:.3g} {u})")
    support = sum("support" in c["collision_parts"] for c in data["candidates"])
    if support:
        hints.append(f"--support none: {support} candidates pass below the support plane "
                     "(the table under the object)")
    if counts.get("collision", 0) > support:
        hints.append("a gripper with longer or thinner fingers (--gripper FILE): fingers or "
                     "palm meet the object")
    if counts.get("too_sharp"):
        hints.append(f"a smaller min_contact_radius in the gripper file (now "
                     f"{g['min_contact_radius'] * to_shown:.3g} {u})")
    if counts.get("no_contact"):
        hints.append("check the mesh: pads placed on fitted regions meet no surface (open or "
                     "broken geometry?)")
    return hints


def add_view(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "view",
        help="render the point cloud one depth camera sees of a mesh",
        description="Cast one ray per pixel of a pinhole camera at a mesh (open3d) and write "
        "the first hits, with Gaussian depth noise along the rays, as a point cloud in the "
        "input's units. The camera is given by its position, or by azimuth, elevation and "
        "distance around the mesh's bounding-box centre.",
    )
    p.add_argument("input", help="mesh file or built-in object name")
    add_units(p)
    p.add_argument("--out", required=True, metavar="CLOUD",
                   help="output cloud (.ply, .pcd, .xyz or .pts)")
    p.add_argument("--camera", type=number(), nargs=3, metavar=("X", "Y", "Z"),
                   help="camera position in the input's units (overrides the angles)")
    p.add_argument("--target", type=number(), nargs=3, metavar=("X", "Y", "Z"),
                   help="point looked at (default: the bounding-box centre)")
    p.add_argument("--azimuth", type=number(), default=30.0,
                   help="degrees about +z from +x (default 30)")
    p.add_argument("--elevation", type=number(), default=25.0,
                   help="degrees above the xy-plane (default 25)")
    p.add_argument("--distance", type=number("positive"), default=None,
                   help="camera distance in the input's units (default: 3 half-diagonals)")
    p.add_argument("--noise", type=number("non-negative"), default=0.0,
                   help="depth noise standard deviation in the input's units (default 0)")
    p.add_argument("--seed", type=count(0), default=0, help="seed of the noise (default 0)")
    p.add_argument("--resolution", type=count(2), nargs=2, default=(320, 240),
                   metavar=("W", "H"), help="image size in pixels (default 320 240)")
    p.add_argument("--normals", action="store_true",
                   help="also write the true surface normals (a camera measures none)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def run_view(args: argparse.Namespace) -> int:
    from .outputs import check_outputs
    from .surface import CLOUD_SUFFIXES, load_mesh
    from .surface.views import render_view

    check_outputs([(args.out, CLOUD_SUFFIXES)], args.force, inputs=[args.input])
    mesh = load_mesh(args.input, args.units)
    s = mesh.scale

    def metres(value):
        return None if value is None else (value * s if isinstance(value, float)
                                           else [v * s for v in value])

    view = render_view(mesh, camera=metres(args.camera), target=metres(args.target),
                       azimuth=args.azimuth, elevation=args.elevation,
                       distance=metres(args.distance), noise=metres(args.noise),
                       seed=args.seed, resolution=tuple(args.resolution))
    view.save(args.out, with_normals=args.normals)
    if not args.quiet:
        k = 1.0 / view.scale
        camera = ", ".join(f"{v * k:.4g}" for v in view.camera)
        print(f"{view.source}: {len(view.points)} points seen from ({camera}) {view.units}, "
              f"depth noise {args.noise:g} {view.units}, seed {view.seed}")
        print(f"wrote {args.out}")
    return 0


def add_objects(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sub.add_parser("objects", help="list the built-in objects")


def run_objects(args: argparse.Namespace) -> int:
    from .objects import builtin_names

    for name in builtin_names():
        print(name)
    return 0


def add_sweep(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "sweep",
        help="plan every object at every point of a parameter grid (resumable)",
        description="Run the planner over a grid of parameters given in a TOML config "
        "(objects, units, [fixed], [grid] of dotted names such as \"gripper.mu\"; see "
        "softgrasp.sweep.config) and write DIR/results.csv (one row per candidate; also "
        "results.parquet when pyarrow is installed), points.csv, failures.csv and "
        "manifest.json. Points already stored in DIR are "
        "skipped, so an interrupted sweep resumes where it stopped.",
    )
    p.add_argument("config", nargs="?", help="sweep config TOML file")
    p.add_argument("--out", metavar="DIR", help="sweep folder (created, or resumed)")
    p.add_argument("--executor", choices=("serial", "process", "dask"), default="serial",
                   help="where the points run: this process, a local process pool, or Dask "
                   "distributed (a LocalCluster unless --scheduler; default serial)")
    p.add_argument("--workers", type=count(1), default=None, metavar="N",
                   help="worker processes for process and dask (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="connect to a running Dask scheduler (implies --executor dask)")
    p.add_argument("--scheduler-timeout", type=number("positive"), default=None, metavar="SECONDS",
                   help="give up when the scheduler has not answered within this time "
                   "(default 20 s)")
    p.add_argument("--retry-failed", action="store_true",
                   help="run again the points stored as failures")
    p.add_argument("--force", action="store_true",
                   help="write into DIR even if it holds results files no sweep wrote")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the config, print the points to run, run nothing")
    p.add_argument("--list-parameters", action="store_true",
                   help="print every parameter's dotted name, unit and default, and exit")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def run_sweep(args: argparse.Namespace) -> int:
    from .sweep import PARAMETERS, expand_points, load_config, stored_points
    from .sweep import run_sweep as sweep

    if args.list_parameters:
        _print_parameters(PARAMETERS)
        return 0
    if not args.config:
        raise ValueError("CONFIG: a sweep config TOML file is required")
    executor = "dask" if args.scheduler and args.executor == "serial" else args.executor
    config = load_config(args.config)
    if args.dry_run:
        tasks = expand_points(config)
        stored = stored_points(args.out) if args.out else {}  # reads, never writes
        todo = sum(t.point_id not in stored for t in tasks)
        print(f"{args.config}: {len(config.objects)} objects x "
              f"{config.n_points // len(config.objects)} parameter points = "
              f"{config.n_points} points; varied: {', '.join(config.varied) or 'nothing'}; "
              f"{todo} to run")
        return 0
    if not args.out:
        raise ValueError("--out: the sweep folder is required")
    summary = sweep(config, args.out, executor=executor, workers=args.workers,
                    scheduler=args.scheduler, progress=not args.quiet,
                    retry_failed=args.retry_failed, force=args.force,
                    **({} if args.scheduler_timeout is None
                       else {"scheduler_timeout": args.scheduler_timeout}))
    for part, moved_to, reason in summary.set_aside:  # data moved: said even with --quiet
        print(f"warning: {reason}; moved {part} to {moved_to} and ran its point again",
              file=sys.stderr)
    for note in summary.notes:
        print(f"note: {note}", file=sys.stderr)
    if not args.quiet:
        print(f"{summary.out}: {summary.done} points done and {summary.failed} failed in "
              f"{summary.seconds:.1f} s, {summary.skipped} already stored; "
              f"results.csv has {summary.rows} rows, failures.csv {summary.failures}")
    if summary.interrupted:
        print(f"interrupted: run the same command again to resume ({summary.out})",
              file=sys.stderr)
        return 130
    return 0


def _print_parameters(parameters) -> None:
    print(f"{'parameter':<30} {'unit':<8} description (lengths in the config's units)")
    for name, p in parameters.items():
        unit = {"length": "units", "area": "units^2"}.get(p.unit, p.unit)
        print(f"{name:<30} {unit:<8} {p.description}")


COMMANDS = {
    "decompose": (add_decompose, run_decompose),
    "grippers": (add_grippers, run_grippers),
    "objects": (add_objects, run_objects),
    "plan": (add_plan, run_plan),
    "show": (add_show, run_show),
    "simulate": (add_simulate, run_simulate),
    "sweep": (add_sweep, run_sweep),
    "view": (add_view, run_view),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="softgrasp",
        description="Grasp planning for parallel grippers with soft flat pads.",
    )
    parser.add_argument("--version", action="version", version=f"softgrasp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add, _ in COMMANDS.values():
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error argparse has already printed
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return COMMANDS[args.command][1](args)
    except ValueError as exc:
        print(f"softgrasp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, a folder made read-only meanwhile: one line
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"softgrasp {args.command}: error: {where}{exc.strerror or exc}",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
