"""The parallel two-finger gripper with flat soft pads, and its bodies in a grasp pose.

A :class:`Gripper` holds lengths in **metres** (the internal unit). A TOML file
(``softgrasp plan --gripper FILE``) gives them in the plan's units (``--units``; mm for the
built-in objects), unless the file names its own with a top-level ``units = "mm"`` key::

    units = "mm"            # optional; default: the plan's --units
    max_opening = 85        # largest distance between the two pad faces
    pad_width = 22          # pad side across the finger (perpendicular to approach and closing)
    pad_height = 38         # pad side along the finger (the approach direction)
    pad_thickness = 6       # soft layer; must exceed press_depth
    finger_thickness = 8    # rigid finger body behind the pad, along the closing direction
    finger_length = 60      # fingertip to palm, along the approach direction
    palm_width = 120        # along the closing direction (holds both fingers fully open)
    palm_depth = 40         # across the fingers
    palm_height = 40        # along the approach direction
    press_depth = 2         # optional, default 2 mm: pads press this far past touching
    mu = 0.5                # optional, default 0.5: friction coefficient (no unit)
    min_contact_radius = 5  # optional, default 5 mm: sharper contacts are "too_sharp"

Every geometric field except the three marked optional must be present; a missing,
unknown, non-numeric, zero or negative field is a :class:`GripperError` naming it.

Presets: the package ships gripper files for common parallel grippers in
``softgrasp/grippers/`` (``robotiq_2f85``, ``franka_hand``; :func:`gripper_presets` lists
them, ``softgrasp grippers`` prints them). Wherever a gripper file is asked for
(``--gripper``, a sweep config's ``gripper``), a preset's name works too
(:func:`find_gripper`); an existing file of that name wins over a preset. Presets give
their lengths in mm (their own ``units`` key) whatever the plan's units.
The default gripper resembles a common 85 mm-stroke industrial two-finger gripper (the
size class of a Robotiq 2F-85); its numbers are round values of that class, not a
vendor's specification.

Geometry of a grasp pose (see :func:`gripper_boxes`). ``closing`` is a unit vector;
finger 1 sits on the ``+closing`` side of the grasp centre and pushes along
``-closing``, finger 2 the opposite. ``approach`` is the direction in which the hand
moves onto the object (from the palm toward the fingertips). Each pad is centred on its
contact along ``approach`` and across; the fingertip is ``pad_height / 2`` beyond the pad
centre, the finger runs back ``finger_length`` to the palm, and the palm box lies behind
the finger roots, centred between the fingers.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._vectors import cross3
from .parameters import check_parameters, parameter
from .units import factor, si_factor, unit_of, unit_scale

__all__ = ["DEFAULT_GRIPPER", "PRESET_FOLDER", "Gripper", "GripperError", "find_gripper",
           "gripper_boxes", "gripper_presets", "load_gripper", "resolve_gripper"]


class GripperError(ValueError):
    """A gripper description that cannot be used; the message names the field."""


# Fields that a TOML file may leave out (their defaults are the dataclass's).
_OPTIONAL = ("press_depth", "mu", "min_contact_radius")


def _length(default: float, doc: str):
    """A positive length of the gripper, m (sweepable as ``gripper.<name>``)."""
    return parameter(default, unit="length", minimum=0.0, strict=True, sweep="gripper", doc=doc)


@dataclass(frozen=True)
class Gripper:
    """A parallel gripper with flat rectangular soft pads. Lengths in metres.

    Attributes
    ----------
    max_opening : float
        Largest distance between the two pad faces, m.
    pad_width : float
        Pad side across the finger (along ``approach x closing``), m.
    pad_height : float
        Pad side along the finger (the approach direction), m.
    pad_thickness : float
        Thickness of the soft pad layer, m; larger than ``press_depth``.
    finger_thickness : float
        Rigid finger body behind each pad, along the closing direction, m. The finger body
        is as wide as the pad.
    finger_length : float
        Fingertip to palm along the approach direction, m; at least ``pad_height``.
    palm_width, palm_depth, palm_height : float
        Palm box along the closing direction, across the fingers and along the approach
        direction, m. ``palm_width`` must hold both fingers fully open:
        ``max_opening + 2 (pad_thickness + finger_thickness)``.
    press_depth : float, default 0.002
        How far the pads move toward the object after touching it (the paper's 2 mm), m.
    mu : float, default 0.5
        Friction coefficient between pad and object (no unit).
    min_contact_radius : float, default 0.005
        Smallest radius of curvature at the contact point the pad can grasp, m: a
        candidate whose largest principal curvature at either contact exceeds
        ``1 / min_contact_radius`` is ``"too_sharp"`` (paper Sec. III and V).
    """

    max_opening: float = _length(0.085, "largest distance between the pad faces")
    pad_width: float = _length(0.022, "pad side across the finger")
    pad_height: float = _length(0.038, "pad side along the finger")
    pad_thickness: float = _length(0.006, "soft layer; exceeds press_depth")
    finger_thickness: float = _length(0.008, "rigid finger behind each pad")
    finger_length: float = _length(0.060, "fingertip to palm")
    palm_width: float = _length(0.120, "palm along the closing direction")
    palm_depth: float = _length(0.040, "palm across the fingers")
    palm_height: float = _length(0.040, "palm along the approach direction")
    press_depth: float = _length(0.002, "press past touching")
    mu: float = parameter(0.5, minimum=0.0, sweep="gripper",
                          doc="friction coefficient between pad and object")
    min_contact_radius: float = _length(0.005, "sharper contacts are too_sharp")

    def __post_init__(self):
        check_parameters(self, GripperError, label="gripper field '{name}'")
        if self.pad_thickness <= self.press_depth:
            raise GripperError(
                f"gripper field 'pad_thickness': must exceed press_depth "
                f"({self.press_depth!r} m), got {self.pad_thickness!r} m"
            )
        if self.finger_length < self.pad_height:
            raise GripperError(
                f"gripper field 'finger_length': must be at least pad_height "
                f"({self.pad_height!r} m), got {self.finger_length!r} m"
            )
        needed = self.max_opening + 2 * (self.pad_thickness + self.finger_thickness)
        if self.palm_width < needed * (1 - 1e-12):
            raise GripperError(
                f"gripper field 'palm_width': must hold both fingers fully open, at least "
                f"max_opening + 2 (pad_thickness + finger_thickness) = {needed!r} m, "
                f"got {self.palm_width!r} m"
            )

    def replace(self, **changes: float) -> Gripper:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self, metres_per_unit: float = 1.0) -> dict:
        """Fields as plain floats, lengths in units of ``metres_per_unit`` metres."""
        return {f.name: getattr(self, f.name) * factor(unit_of(f), metres_per_unit)
                for f in dataclasses.fields(self)}


DEFAULT_GRIPPER = Gripper()
"""The documented default: an 85 mm-stroke two-finger gripper with 22 x 38 mm pads."""


def load_gripper(path: str | os.PathLike, units: str = "m") -> Gripper:
    """Read a gripper from a TOML file whose lengths are in ``units`` (see module docs).

    Parameters
    ----------
    path : str or os.PathLike
    units : {'m', 'cm', 'mm'}
        Units of the file's lengths (the plan's ``--units``); a top-level ``units`` key in
        the file overrides it.

    Raises
    ------
    GripperError
        The file is missing or not TOML, or a field is missing, unknown, not a number,
        zero or negative (the message names the file and the field).
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise GripperError(f"{path}: no such gripper file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise GripperError(f"{path}: not a valid TOML file ({exc})") from None
    return gripper_from_dict(data, units, source=path)


PRESET_FOLDER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "grippers")
"""Where the preset gripper files are (package data: ``softgrasp/grippers/*.toml``)."""


def gripper_presets() -> dict[str, str]:
    """The built-in gripper files: ``{name: path}``, sorted by name (the file's stem)."""
    try:
        names = sorted(n for n in os.listdir(PRESET_FOLDER) if n.endswith(".toml"))
    except FileNotFoundError:
        return {}
    return {n[: -len(".toml")]: os.path.join(PRESET_FOLDER, n) for n in names}


def find_gripper(spec: str | os.PathLike, option: str = "--gripper") -> str:
    """The gripper file ``spec`` names: an existing file, else a preset's file.

    Raises
    ------
    GripperError
        ``spec`` is neither a file nor a preset name (one line naming ``option``, the value
        and the presets).
    """
    text = os.fspath(spec)
    if os.path.isfile(text):
        return text
    presets = gripper_presets()
    if text in presets:
        return presets[text]
    if os.path.isdir(text):
        raise GripperError(f"{option}: {text!r} is a folder, not a gripper TOML file")
    raise GripperError(f"{option}: {text!r} is neither a gripper file nor a preset; presets: "
                       f"{', '.join(presets) or '(none installed)'}")


def resolve_gripper(spec: str | os.PathLike | None, units: str = "m",
                    option: str = "--gripper") -> Gripper:
    """The gripper a file path or a preset name gives (:data:`DEFAULT_GRIPPER` for None);
    the file's lengths in ``units`` unless it names its own (presets do)."""
    if spec is None:
        return DEFAULT_GRIPPER
    return load_gripper(find_gripper(spec, option), units)


def gripper_from_dict(data: dict, units: str = "m", source: str = "gripper") -> Gripper:
    """Build a :class:`Gripper` from a mapping with lengths in ``units`` (see module docs)."""
    data = dict(data)
    units = data.pop("units", units)
    try:
        scale = unit_scale(units)
    except ValueError as exc:
        raise GripperError(f"{source}: field 'units': {exc}") from None
    fields = {f.name: f for f in dataclasses.fields(Gripper)}
    names = list(fields)
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise GripperError(f"{source}: unknown gripper field {unknown[0]!r}; "
                           f"valid fields: {', '.join(names)}")
    values = {}
    for name, value in data.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise GripperError(f"{source}: gripper field {name!r}: must be a number, "
                               f"got {value!r}")
        if value < 0:
            raise GripperError(f"{source}: gripper field {name!r}: must not be negative, "
                               f"got {value!r}")
        values[name] = float(value) * si_factor(unit_of(fields[name]), scale)
    missing = [n for n in names if n not in data and n not in _OPTIONAL]
    if missing:
        raise GripperError(f"{source}: missing gripper field {missing[0]!r} "
                           f"(lengths in {units})")
    try:
        return Gripper(**values)
    except GripperError as exc:
        raise GripperError(f"{source}: {exc}") from None


def gripper_boxes(gripper: Gripper, position: ArrayLike, approach: ArrayLike,
                  closing: ArrayLike, faces: Any) -> list:
    """The gripper's bodies as boxes in a grasp pose, in metres.

    Parameters
    ----------
    gripper : Gripper
    position : (3,) array_like
        Grasp centre: the point between the pads, m. Pads are centred on it along
        ``approach`` and across.
    approach, closing : (3,) array_like
        Orthogonal unit vectors (see the module docstring).
    faces : (2,) array_like
        Signed distances along ``closing`` from ``position`` to the pad faces of finger 1
        (usually positive) and finger 2 (usually negative), m.

    Returns
    -------
    list of (name, extents (3,), transform (4, 4))
        Boxes ``"pad1"``, ``"pad2"``, ``"finger1"``, ``"finger2"``, ``"palm"``; each box
        is centred at the transform's origin with sides ``extents`` along the transform's
        columns ``(closing, across, approach)``, ``across = approach x closing``.
    """
    g = gripper
    position = np.asarray(position, dtype=float)
    a = np.asarray(approach, dtype=float)
    c = np.asarray(closing, dtype=float)
    w = cross3(a, c)
    rotation = np.column_stack([c, w, a])
    tip = 0.5 * g.pad_height  # along approach, from the pad centre
    root = tip - g.finger_length
    boxes = []
    for i, face in enumerate(np.asarray(faces, dtype=float), start=1):
        outward = 1.0 if i == 1 else -1.0  # finger 1 lies on the +closing side
        pad_mid = face + outward * 0.5 * g.pad_thickness
        body_mid = face + outward * (g.pad_thickness + 0.5 * g.finger_thickness)
        boxes.append((f"pad{i}", np.array([g.pad_thickness, g.pad_width, g.pad_height]),
                      _transform(rotation, position + pad_mid * c)))
        boxes.append((f"finger{i}",
                      np.array([g.finger_thickness, g.pad_width, g.finger_length]),
                      _transform(rotation, position + body_mid * c
                                 + 0.5 * (tip + root) * a)))
    middle = 0.5 * float(np.sum(faces))
    boxes.append(("palm", np.array([g.palm_width, g.palm_depth, g.palm_height]),
                  _transform(rotation, position + middle * c
                             + (root - 0.5 * g.palm_height) * a)))
    order = {"pad1": 0, "pad2": 1, "finger1": 2, "finger2": 3, "palm": 4}
    return sorted(boxes, key=lambda box: order[box[0]])


def _transform(rotation: np.ndarray, origin: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = origin
    return out
