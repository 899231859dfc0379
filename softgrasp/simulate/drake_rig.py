"""The Drake rig of a planned grasp: build the diagram, squeeze, load, step and read it.

The model (pads, pieces, stiffness, contact settings) is described in
:mod:`softgrasp.simulate.drake_model`. A run that blows up (Drake's solver fails, a
non-finite state, the object flung faster than ``runaway_speed``, a pushing pad that
touches nothing) stops and says why in ``instability``; it is never read as a hold.

SI units throughout.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .drake_model import DrakeSettings, import_pydrake, obj_text, pad_models, surface_integrals
from .rebuild import PlannedGrasp

__all__ = ["DrakeRig", "DrakeState"]


@dataclass(frozen=True)
class DrakeState:
    """What the rig reads after a step (SI units).

    Attributes
    ----------
    wrench : (6,) ndarray
        Total contact wrench on the object, ``[f, tau]``, torque about its centre of mass.
    normal_forces : (2,) ndarray
        Each pad's push on the object along its normal, N.
    surfaces : (2,) ndarray of int
        Contact surfaces per pad.
    speed : float
        The largest sliding speed at a pad, m/s (see :meth:`DrakeRig.slip_speed`).
    velocity : (6,) ndarray
        The object's twist ``[v, omega]``: its centre's velocity (m/s) and its angular
        velocity (rad/s); ``wrench @ velocity`` is the contacts' power, W.
    """

    wrench: np.ndarray
    normal_forces: np.ndarray
    surfaces: np.ndarray
    speed: float
    velocity: np.ndarray


class DrakeRig:
    """The Drake diagram of one planned grasp, with helpers to squeeze, load and watch it.

    Parameters
    ----------
    grasp : PlannedGrasp
        Built by :func:`softgrasp.simulate.grasp_from_plan` or ``grasp_from_candidate``
        (it carries the object's mesh and the gripper).
    force : float
        N: the pad force that presses each pad to the planned depth (sets ``k``).
    settings : DrakeSettings, optional
    """

    def __init__(self, grasp: PlannedGrasp, force: float, settings: DrakeSettings | None = None):
        self.drake = import_pydrake()
        self.grasp = grasp
        self.settings = settings or DrakeSettings()
        self.pads = pad_models(grasp, force, self.settings)
        self.points = np.array([p.contact_point for p in self.pads])
        self.normals = np.array([p.normal for p in self.pads])
        self.edge = np.array([0.5 * min(p.width, p.height) for p in self.pads])
        self.instability = ""
        self._build()
        self.context = None
        self.steps = 0

    def _build(self) -> None:
        d, s, scene = self.drake, self.settings, self.grasp.scene
        builder = d.DiagramBuilder()
        config = d.MultibodyPlantConfig(time_step=s.time_step, contact_model="hydroelastic",
                                        discrete_contact_approximation="lagged",
                                        contact_surface_representation="polygon",
                                        stiction_tolerance=s.stiction_tolerance)
        plant, scene_graph = d.AddMultibodyPlant(config, builder)
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        inertia = np.asarray(scene.inertia, dtype=float)
        self.body = plant.AddRigidBody("object", d.SpatialInertia.MakeFromCentralInertia(
            scene.mass, np.zeros(3), d.RotationalInertia(
                inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
                inertia[1, 2])))
        friction = d.CoulombFriction(scene.pads[0].mu, scene.pads[0].mu)
        pieces, pad_geometries, self.joints = [], [], []
        for i, pad in enumerate(self.pads, start=1):
            rigid = d.ProximityProperties()
            d.AddRigidHydroelasticProperties(rigid)
            rigid.AddProperty("material", "coulomb_friction", friction)
            shape = d.Mesh(d.InMemoryMesh(mesh_file=d.MemoryFile(
                obj_text(pad.vertices, pad.faces), ".obj", f"piece{i}")))
            pieces.append(plant.RegisterCollisionGeometry(self.body, d.RigidTransform(), shape,
                                                          f"piece{i}", rigid))
            rest = plant.AddFrame(d.FixedOffsetFrame(f"rest{i}", plant.world_frame(),
                                                     d.RigidTransform(d.RotationMatrix(
                                                         pad.rotation()), pad.face - 0.5
                                                         * pad.thickness * pad.normal)))
            body = plant.AddRigidBody(f"pad{i}", d.SpatialInertia.SolidBoxWithMass(
                s.pad_mass, pad.thickness, pad.box_width, pad.box_height))
            compliant = d.ProximityProperties()
            d.AddCompliantHydroelasticProperties(pad.field_depth, pad.modulus, compliant)
            compliant.AddProperty("material", "coulomb_friction", friction)
            compliant.AddProperty("material", "hunt_crossley_dissipation", s.dissipation)
            compliant.AddProperty("hydroelastic", "margin", 0.0)
            pad_geometries.append(plant.RegisterCollisionGeometry(
                body, d.RigidTransform(), d.Box(pad.thickness, pad.box_width, pad.box_height),
                f"pad{i}", compliant))
            # The joint's axis is the box's -x: into the object.
            joint = plant.AddJoint(d.PrismaticJoint(f"slide{i}", rest, body.body_frame(),
                                                    [-1.0, 0.0, 0.0], damping=s.pad_damping))
            plant.AddJointActuator(f"grip{i}", joint)
            self.joints.append(joint)
        plant.AddCouplerConstraint(self.joints[0], self.joints[1], 1.0)
        plant.SetDefaultFloatingBaseBodyPose(self.body, d.RigidTransform(
            np.asarray(scene.center_of_mass, dtype=float)))
        plant.Finalize()
        exclude = d.CollisionFilterDeclaration()
        for i, j in ((0, 1), (1, 0)):
            exclude.ExcludeBetween(d.GeometrySet(pieces[i]), d.GeometrySet(pad_geometries[j]))
        scene_graph.collision_filter_manager().Apply(exclude)
        self.plant, self.diagram = plant, builder.Build()
        self.pad_of = {g: k for k, g in enumerate(pad_geometries)}
        self.pieces = set(pieces)

    # --- state ------------------------------------------------------------------------
    def reset(self, grip: float) -> None:
        """Fresh state (pads at the planned depth, object at rest), motors at ``grip`` N,
        no load; squeeze for ``settle_time``."""
        d = self.drake
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.simulator = d.Simulator(self.diagram, self.context)
        self.instability, self.steps = "", 0
        self.set_grip(grip)
        self.set_load(np.zeros(6))
        self.simulator.Initialize()
        self.run(self.settings.settle_time)
        if not self.instability:
            self.instability = self.lost_contact("while squeezing")

    def set_grip(self, grip: float) -> None:
        """Both motors at ``grip`` N."""
        self.grip = float(grip)
        self.plant.get_actuation_input_port().FixValue(self.plant_context,
                                                       np.full(2, self.grip))

    def set_load(self, wrench: np.ndarray) -> None:
        """External wrench ``[f, tau]`` on the object (N, N·m about its centre of mass)."""
        d = self.drake
        w = np.asarray(wrench, dtype=float)
        applied = d.ExternallyAppliedSpatialForce()
        applied.body_index = self.body.index()
        applied.p_BoBq_B = np.zeros(3)
        applied.F_Bq_W = d.SpatialForce(w[3:], w[:3])
        self.plant.get_applied_spatial_force_input_port().FixValue(self.plant_context,
                                                                   [applied])

    def step(self) -> bool:
        """One time step; False once the run is unstable (``instability`` says why)."""
        if self.instability:
            return False
        self.steps += 1
        try:
            self.simulator.AdvanceTo(self.steps * self.settings.time_step)
        except RuntimeError as exc:  # the contact solver failed to converge, for one
            self.instability = (f"Drake stopped with {self.grip:.4g} N per pad: "
                                f"{str(exc).splitlines()[0]}")
            return False
        self.instability = self.diagnose()
        return not self.instability

    def run(self, duration: float, load: Callable[[float], Any] | None = None) -> float:
        """Step for ``duration`` s calling ``load(fraction)`` before each step; returns the
        largest sliding speed seen (m/s)."""
        steps = max(1, int(round(duration / self.settings.time_step)))
        fastest = 0.0
        for k in range(steps):
            if load is not None:
                load((k + 1) / steps)
            if not self.step():
                break
            fastest = max(fastest, self.slip_speed())
        return fastest

    def diagnose(self) -> str:
        """Why the state is unsound ("" when it is not)."""
        q = self.plant.GetPositions(self.plant_context)
        v = self.plant.GetVelocities(self.plant_context)
        velocity = self.plant.EvalBodySpatialVelocityInWorld(self.plant_context, self.body)
        speed = (float(np.linalg.norm(velocity.translational()))
                 + float(np.linalg.norm(velocity.rotational())) * self.grasp.scene.torque_scale)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and
                speed <= self.settings.runaway_speed):
            return (f"the object moved at {speed:.3g} m/s (runaway_speed "
                    f"{self.settings.runaway_speed:g} m/s), with {self.grip:.4g} N per pad")
        return ""

    def lost_contact(self, when: str) -> str:
        """Why a pad pushing with a positive force touches nothing ("" when both touch)."""
        if not self.grip > 0:
            return ""
        counts = self.read().surfaces
        if counts.all():
            return ""
        pad = int(np.flatnonzero(counts == 0)[0])
        travel = abs(self.joints[pad].get_translation(self.plant_context))
        moved = float(np.linalg.norm(self.center() - self.grasp.scene.center_of_mass))
        return (f"pad {pad + 1} lost contact with the object {when} with {self.grip:.4g} N "
                f"per pad (it moved {travel:.3g} m, the object {moved:.3g} m: pressed out "
                f"sideways, as on a patch cut by the pad's edge, or pushed through)")

    # --- readings ---------------------------------------------------------------------
    def center(self) -> np.ndarray:
        """The object's centre of mass now, m."""
        return np.asarray(self.plant.EvalBodyPoseInWorld(self.plant_context, self.body)
                          .translation())

    def slip_speed(self) -> float:
        """Largest sliding speed of the object relative to a pad (m/s): tangential at the
        planned contact point plus the spin about the pad normal times half the pad's
        smaller side, as in the MuJoCo rig."""
        velocity = self.plant.EvalBodySpatialVelocityInWorld(self.plant_context, self.body)
        angular = np.asarray(velocity.rotational())
        pad_velocity = np.array([j.get_translation_rate(self.plant_context)
                                 for j in self.joints])[:, None] * self.normals
        relative = (np.asarray(velocity.translational()) + np.cross(
            angular, self.points - self.center()) - pad_velocity)
        normal_part = np.sum(relative * self.normals, axis=1)
        tangential = np.linalg.norm(relative - normal_part[:, None] * self.normals, axis=1)
        return float(np.max(tangential + np.abs(self.normals @ angular) * self.edge))

    def _contacts(self):
        results = self.plant.get_contact_results_output_port().Eval(self.plant_context)
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            ids = (surface.id_M(), surface.id_N())
            pad = next(self.pad_of[g] for g in ids if g in self.pad_of)
            yield pad, surface, info, 1.0 if surface.id_M() in self.pieces else -1.0

    def read(self) -> DrakeState:
        """The contact wrench on the object and the pads' normal forces now."""
        wrench, forces, counts = np.zeros(6), np.zeros(2), np.zeros(2, dtype=int)
        center = self.center()
        for pad, surface, info, sign in self._contacts():
            spatial = info.F_Ac_W()
            force = sign * np.asarray(spatial.translational())
            torque = sign * np.asarray(spatial.rotational()) + np.cross(
                np.asarray(surface.centroid()) - center, force)
            wrench += np.r_[force, torque]
            forces[pad] += force @ self.normals[pad]
            counts[pad] += 1
        velocity = self.plant.EvalBodySpatialVelocityInWorld(self.plant_context, self.body)
        return DrakeState(wrench, forces, counts, self.slip_speed(),
                          np.r_[velocity.translational(), velocity.rotational()])

    def surfaces(self) -> list:
        """Per pad, :func:`surface_integrals` of its contact surface now (None without)."""
        out: list = [None, None]
        for pad, surface, _, _ in self._contacts():
            out[pad] = surface_integrals(surface, self.normals[pad])
        return out

    def travel(self) -> np.ndarray:
        """How far each pad has moved into the object from the planned depth, m."""
        return np.array([j.get_translation(self.plant_context) for j in self.joints])
