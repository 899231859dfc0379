"""A two-pad grasp as a MuJoCo scene: the object, two force-driven pads, one contact each.

Plain data in (:class:`GraspScene`, :class:`SimSettings`, SI units), an ``mujoco.MjModel``
out (:func:`build_model`). The scene is built so that MuJoCo's contact model is exactly
the soft contact of :mod:`softgrasp.quality`:

* each pad touches its own convex collision piece of the object through one explicit
  ``<contact><pair>`` with ``condim="4"`` and ``friction="mu mu mu*en 0 0"``; MuJoCo's
  elliptic cone for that pair is ``(ft/mu)² + (tau/(mu en))² <= p²``, i.e. our soft cone
  ``ft² + tau²/en² <= mu² p²``;
* ``multiccd`` is disabled (one contact point per pad: extra points would add tangential
  friction couples that a single soft contact does not have) and ``noslip_iterations``
  removes the creep of MuJoCo's soft constraints, so that "held" means held;
* the pads slide along the closing direction on two joints coupled by an equality
  (``q1 = q2``: a symmetric gripper on a fixed hand) and are pushed by two motors of
  ``ctrl`` newtons each. At rest the pad normal forces then satisfy ``p1 + p2 = 2 ctrl``
  while ``p1 - p2`` is whatever the load along the closing direction needs, which is the
  total-normal-force (L1) budget of the Ferrari-Canny epsilon.

Collision pieces are convex (MuJoCo collides a mesh as its convex hull): either the convex
hull of the mesh near a pad (a flat pad touches a surface at points of its convex hull,
so the first touch is exact even where the surface is not convex), or a small sphere
tangent to the pad plane at the planned contact point ("probe").
"""

from __future__ import annotations

import types
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..planner.settings import STANDARD_GRAVITY

if TYPE_CHECKING:
    import mujoco

__all__ = ["CONTACT_PIECES", "STANDARD_GRAVITY", "GraspScene", "PadSpec", "SimSettings",
           "build_model"]

CONTACT_PIECES = ("mesh", "probe")


def import_mujoco() -> types.ModuleType:
    """The ``mujoco`` module, or an ImportError that says how to get it."""
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("softgrasp.simulate needs MuJoCo: pip install 'softgrasp[sim]' "
                          f"(or pip install mujoco); import failed: {exc}") from None
    return mujoco


@dataclass(frozen=True)
class SimSettings:
    """Numerical settings of the slip tests (SI units).

    The defaults are the settings found to reproduce the soft cone to a fraction of a per
    cent (issue 8): elliptic cone, ``condim`` 4, ``noslip_iterations`` >= 3, one contact per
    pad, stiff contacts.

    Attributes
    ----------
    timestep : float
        s.
    cone : {"elliptic", "pyramidal"}
    condim : {3, 4}
        4: soft contact (torsional friction ``mu en``); 3: point contact (no torsion).
    noslip_iterations : int
    impratio : float
    solref : (2,) tuple
        Contact time constant (s) and damping ratio.
    solimp : (2,) tuple
        Contact impedance at zero and at full penetration.
    multiccd : bool
        Let MuJoCo add contact points (off: one point per pad).
    pad_mass : float
        kg per pad.
    pad_damping : float
        N·s/m on each pad slide, to settle the squeeze quickly.
    settle_time, gravity_time, hold_time, ramp_time : float
        s: squeeze without gravity, switch gravity on linearly, hold, ramp a load.
    ramp_overshoot : float
        A ramp goes from 0 (or its start) to ``ramp_overshoot`` times the prediction; a
        grasp that still holds there is reported as not slipped.
    slip_speed : float
        m/s: relative speed at the pads above which the object is slipping.
    onset_speed : float
        m/s: the slip started at the last step before detection whose speed was below this.
    runaway_speed : float
        m/s: an object moving faster (its centre's speed plus its angular speed times
        ``torque_scale``) has been flung by a blown-up simulation; a slipping object in
        these tests moves at a few m/s at most.
    onset_monotone : bool
        The slip's onset is sought only along the speeds' last rise: a bed of contacts
        chatters at up to ~1e-4 m/s while its outer nodes slip one by one before the
        whole pad does (partial slip), and that chatter is no onset.
    """

    timestep: float = 0.001
    cone: str = "elliptic"
    condim: int = 4
    noslip_iterations: int = 5
    impratio: float = 100.0
    solref: tuple = (0.005, 1.0)
    solimp: tuple = (0.95, 0.99)
    multiccd: bool = False
    pad_mass: float = 0.05
    pad_damping: float = 5.0
    settle_time: float = 0.1
    gravity_time: float = 0.1
    hold_time: float = 0.4
    ramp_time: float = 1.0
    ramp_overshoot: float = 2.0
    slip_speed: float = 1e-3
    onset_speed: float = 1e-5
    runaway_speed: float = 100.0
    onset_monotone: bool = False

    def __post_init__(self):
        if self.cone not in ("elliptic", "pyramidal"):
            raise ValueError(f"cone: must be 'elliptic' or 'pyramidal', got {self.cone!r}")
        if self.condim not in (3, 4):
            raise ValueError(f"condim: must be 3 or 4, got {self.condim!r}")
        for name in ("timestep", "impratio", "pad_mass", "settle_time", "gravity_time",
                     "hold_time", "ramp_time", "slip_speed", "onset_speed", "runaway_speed"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a positive number, got {value!r}")
        if not self.ramp_overshoot > 1:
            raise ValueError(f"ramp_overshoot: must exceed 1, got {self.ramp_overshoot!r}")
        if self.onset_speed >= self.slip_speed:
            raise ValueError(f"onset_speed: must be below slip_speed ({self.slip_speed!r}), "
                             f"got {self.onset_speed!r}")


@dataclass(frozen=True)
class PadSpec:
    """One pad of the scene (SI units).

    Attributes
    ----------
    face_center : (3,) ndarray
        Centre of the pad face where it touches the object, m.
    normal : (3,) ndarray
        Pushing direction, into the object (unit).
    across : (3,) ndarray
        The pad's width direction (unit, orthogonal to ``normal``); its height runs along
        ``-normal x across`` (the approach direction for finger 1).
    width, height, thickness : float
        Pad sides across, along the approach direction and along the normal, m.
    mu : float
        Friction coefficient.
    en : float
        Eccentricity, m: the pair's torsional coefficient is ``mu * en`` (m).
    contact_point : (3,) ndarray
        The planned contact point (centre of pressure), m; slip speeds are measured there.
    piece : (n, 3) ndarray or None
        Vertices (m, world frame) of the convex collision piece this pad touches; None for
        a probe sphere tangent to the pad plane at ``contact_point``.
    probe_radius : float
        Radius of the probe sphere, m (unused with a mesh piece).
    """

    face_center: np.ndarray
    normal: np.ndarray
    across: np.ndarray
    width: float
    height: float
    thickness: float
    mu: float
    en: float
    contact_point: np.ndarray
    piece: np.ndarray | None = None
    probe_radius: float = 0.01


@dataclass(frozen=True)
class GraspScene:
    """Object and pads of one grasp, in the object's (mesh) frame, SI units.

    Attributes
    ----------
    mass : float
        kg.
    center_of_mass : (3,) ndarray
        m.
    inertia : (3, 3) ndarray
        About the centre of mass, kg·m².
    gravity : (3,) ndarray
        Unit direction of gravity.
    pads : tuple of PadSpec
        Finger 1 (pushing along ``-closing``) then finger 2.
    torque_scale : float
        m; the length that divides torques in the wrench-ball direction.
    """

    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    pads: tuple
    torque_scale: float
    label: str = field(default="grasp")

    # Pad forces are the contacts' normal forces (one contact per pad, along the pad
    # normal); a bed of contacts on a curved surface resolves them along the pad normal.
    PAD_NORMAL_FORCES: ClassVar[bool] = False

    def compile(self, settings: SimSettings | None = None) -> mujoco.MjModel:
        """The scene as a ``mujoco.MjModel`` (:func:`build_model`)."""
        return build_model(self, settings)

    def initial_press(self, grip: float) -> float:
        """How far the pads start pressed past touching for a squeeze of ``grip`` N, m
        (0: the stiff one-contact pads start touching and settle in a few steps)."""
        return 0.0

    @property
    def closing(self) -> np.ndarray:
        """Unit vector from pad 2 to pad 1 (pad 1 pushes along ``-closing``)."""
        return -np.asarray(self.pads[0].normal, dtype=float)


def _fmt(values) -> str:
    return " ".join(f"{float(v):.12g}" for v in np.ravel(values))


def _quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return np.array([w, x, y, z])


def pad_rotation(pad: PadSpec) -> np.ndarray:
    """Columns: pad thickness axis (``-normal``, out of the object), across, height."""
    out = -np.asarray(pad.normal, dtype=float)
    across = np.asarray(pad.across, dtype=float)
    return np.column_stack([out, across, np.cross(out, across)])


def pad_body_xml(i: int, pad: PadSpec, centre: np.ndarray, rotation: np.ndarray,
                 s: SimSettings, children: str = "", attributes: str = "") -> str:
    """MJCF of pad ``i``: a box on slide joint ``slide{i}`` along its thickness axis, with
    ``children`` (more geoms) attached and ``attributes`` added to its body element."""
    half_sizes = _fmt([pad.thickness / 2, pad.width / 2, pad.height / 2])
    extra = f" {attributes}" if attributes else ""
    return (f'<body name="pad{i}" pos="{_fmt(centre)}" quat="{_fmt(_quat(rotation))}"{extra}>'
            f'<joint name="slide{i}" type="slide" axis="-1 0 0" damping="{s.pad_damping:.12g}"/>'
            f'<inertial pos="0 0 0" mass="{s.pad_mass:.12g}" diaginertia="1e-5 1e-5 1e-5"/>'
            f'<geom name="pad{i}" type="box" size="{half_sizes}" rgba="0.95 0.55 0.1 0.6"/>'
            f'{children}</body>')


def model_xml(scene: GraspScene, model: str, option: str, object_geoms: list, pads: list,
              pairs: list, assets: str = "") -> str:
    """The MJCF document every engine's scene shares: the free object at its centre of
    mass with the scene's inertia and ``object_geoms``, the ``pads`` bodies, the explicit
    contact ``pairs``, the coupled slides and their motors; ``option`` is the whole
    ``<option>`` element."""
    inertia = np.asarray(scene.inertia, dtype=float)
    full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
            inertia[1, 2]]
    return f"""
<mujoco model="{model}">
  <compiler inertiafromgeom="false" autolimits="true"/>
  {option}
  <default><geom contype="0" conaffinity="0"/></default>
  {assets}
  <worldbody>
    <body name="object" pos="{_fmt(scene.center_of_mass)}">
      <freejoint name="object"/>
      <inertial pos="0 0 0" mass="{scene.mass:.12g}" fullinertia="{_fmt(full)}"/>
      {''.join(object_geoms)}
    </body>
    {''.join(pads)}
  </worldbody>
  <contact>{''.join(pairs)}</contact>
  <equality><joint joint1="slide1" joint2="slide2" polycoef="0 1 0 0 0"/></equality>
  <actuator><motor name="grip1" joint="slide1"/><motor name="grip2" joint="slide2"/></actuator>
</mujoco>"""


def build_model(scene: GraspScene, settings: SimSettings | None = None) -> mujoco.MjModel:
    """Compile the scene into a ``mujoco.MjModel``.

    Bodies: ``object`` (free joint, body frame at the centre of mass, world-aligned),
    ``pad1``, ``pad2`` (slide joints ``slide1``, ``slide2`` along their normals, coupled
    ``q1 = q2``), motors ``grip1``, ``grip2`` (N). Gravity starts at zero; the tests set
    ``model.opt.gravity``. Only the two explicit pad-piece pairs can collide.
    """
    mujoco = import_mujoco()
    s = settings or SimSettings()
    com = np.asarray(scene.center_of_mass, dtype=float)
    assets, object_geoms, pads, pairs = [], [], [], []
    for i, pad in enumerate(scene.pads, start=1):
        n = np.asarray(pad.normal, dtype=float)
        if pad.piece is None:
            centre = np.asarray(pad.contact_point, dtype=float) + pad.probe_radius * n - com
            object_geoms.append(f'<geom name="piece{i}" type="sphere" '
                                f'size="{pad.probe_radius:.12g}" pos="{_fmt(centre)}" '
                                f'rgba="0.2 0.6 0.9 1"/>')
        else:
            vertices = np.asarray(pad.piece, dtype=float) - com
            assets.append(f'<mesh name="piece{i}" vertex="{_fmt(vertices)}" inertia="shell"/>')
            object_geoms.append(f'<geom name="piece{i}" type="mesh" mesh="piece{i}" '
                                f'rgba="0.2 0.6 0.9 1"/>')
        rotation = pad_rotation(pad)
        centre = np.asarray(pad.face_center, dtype=float) - 0.5 * pad.thickness * n
        pads.append(pad_body_xml(i, pad, centre, rotation, s))
        torsion = pad.mu * pad.en if s.condim == 4 else 0.0
        pairs.append(f'<pair geom1="pad{i}" geom2="piece{i}" condim="{s.condim}" '
                     f'friction="{pad.mu:.12g} {pad.mu:.12g} {max(torsion, 0.0):.12g} 0 0" '
                     f'solref="{_fmt(s.solref)}" solimp="{_fmt(s.solimp)}"/>')
    multiccd = "enable" if s.multiccd else "disable"
    option = (f'<option timestep="{s.timestep:.12g}" cone="{s.cone}" '
              f'impratio="{s.impratio:.12g}" noslip_iterations="{int(s.noslip_iterations)}" '
              f'gravity="0 0 0"><flag multiccd="{multiccd}"/></option>')
    xml = model_xml(scene, scene.label, option, object_geoms, pads, pairs,
                    f"<asset>{''.join(assets)}</asset>")
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ValueError(f"scene {scene.label!r}: MuJoCo could not compile it: {exc}") from None
