"""Contacts and their wrench maps: the plain data every quality metric starts from.

A :class:`Contact` is a point (or the centre of a soft patch) on the object, the direction in
which the finger pushes (``normal``, pointing INTO the object), a friction coefficient and,
for soft contacts, the eccentricity ``en`` (metres) that couples torsion to friction.

Per contact the force vector is ``f = [p, t1, t2, tau]``: normal force (N), the two tangential
components (N) along the contact's right-handed tangent frame ``(t1, t2, n)`` with
``t1 x t2 = n``, and the torsional moment about the normal (N·m). The friction cones are

- ``"frictionless"``: ``t1 = t2 = tau = 0``, ``p >= 0``;
- ``"hard"``: ``tau = 0``, ``t1² + t2² <= mu² p²``;
- ``"soft"``: ``t1² + t2² + tau²/en² <= mu² p²`` (with ``en = 0`` this is the hard cone).

With ``p = 1`` the wrenches a contact can apply form the flat ellipsoid
``E = {c + B v : ||v|| <= 1}`` of :func:`unit_wrench_sets`; everything else is built on it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .._vectors import cross3

CONTACT_MODELS = ("frictionless", "hard", "soft")


def _finite_vector(value, name: str, size: int) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        message = f"{name} must be a length-{size} array of numbers, got {value!r}"
        raise ValueError(message) from None
    if array.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {array.shape}: {value!r}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return array


def _finite_scalar(value, name: str, minimum: float | None = None, strict: bool = False) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if minimum is not None and (number < minimum or (strict and number == minimum)):
        bound = ">" if strict else ">="
        raise ValueError(f"{name} must be {bound} {minimum}, got {value!r}")
    return number


def tangent_frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic right-handed tangent vectors ``t1, t2`` with ``t1 x t2 = normal``.

    ``t1`` is the component of the world axis least aligned with ``normal`` orthogonal to it
    (ties go to the lowest axis index), so the frame is a smooth function of the normal
    almost everywhere and reproducible bit for bit.
    """
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(normal)))] = 1.0
    t1 = axis - (axis @ normal) * normal
    t1 /= np.linalg.norm(t1)
    t2 = cross3(normal, t1)
    return t1, t2


@dataclass(frozen=True)
class Contact:
    """One finger contact on the object.

    Parameters
    ----------
    position : array_like, shape (3,)
        Contact point (metres), in the object frame.
    normal : array_like, shape (3,)
        Direction of the pushing force, pointing INTO the object. Normalized on construction.
    mu : float
        Coulomb friction coefficient, ``>= 0``.
    en : float, default 0.0
        Eccentricity (metres) of the soft cone ``ft² + tau²/en² <= mu² p²``; ``max|tau| =
        mu·en·p``. Used only by ``model="soft"``; ``en = 0`` makes a soft contact hard.
    model : {"frictionless", "hard", "soft"}, default "soft"

    Attributes
    ----------
    t1, t2 : ndarray, shape (3,)
        The tangent frame of :func:`tangent_frame`; ``(t1, t2, normal)`` is right-handed.
    """

    position: np.ndarray
    normal: np.ndarray
    mu: float
    en: float = 0.0
    model: str = "soft"
    t1: np.ndarray = field(init=False, repr=False, compare=False)
    t2: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        position = _finite_vector(self.position, "position", 3)
        normal = _finite_vector(self.normal, "normal", 3)
        length = float(np.linalg.norm(normal))
        if length < 1e-12:
            raise ValueError(f"normal must be a nonzero vector, got {self.normal!r}")
        normal = normal / length
        mu = _finite_scalar(self.mu, "mu", minimum=0.0)
        en = _finite_scalar(self.en, "en", minimum=0.0)
        if self.model not in CONTACT_MODELS:
            raise ValueError(f"model must be one of {CONTACT_MODELS}, got {self.model!r}")
        t1, t2 = tangent_frame(normal)
        for name, value in (("position", position), ("normal", normal), ("t1", t1), ("t2", t2)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "en", en)

    @property
    def cone_dimension(self) -> int:
        """Number of free force components: 1 (frictionless), 3 (hard) or 4 (soft)."""
        if self.model == "frictionless" or self.mu == 0.0:
            return 1
        if self.model == "hard" or self.en == 0.0:
            return 3
        return 4

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Contact:
        """The same contact after the rigid motion ``x -> rotation @ x + translation``."""
        rotation = np.asarray(rotation, dtype=float)
        return Contact(rotation @ self.position + np.asarray(translation, dtype=float),
                       rotation @ self.normal, self.mu, self.en, self.model)


def validate_contacts(contacts: Contact | Iterable[Contact]) -> tuple[Contact, ...]:
    """Check that ``contacts`` is a non-empty sequence of :class:`Contact`."""
    if isinstance(contacts, Contact):
        contacts = (contacts,)
    try:
        contacts = tuple(contacts)
    except TypeError:
        raise ValueError(f"contacts must be a sequence of Contact, got {contacts!r}") from None
    if not contacts:
        raise ValueError("contacts must hold at least one Contact, got an empty sequence")
    for index, contact in enumerate(contacts):
        if not isinstance(contact, Contact):
            raise ValueError(f"contacts[{index}] must be a Contact, got {contact!r}")
    return contacts


def validate_center(center: ArrayLike) -> np.ndarray:
    return _finite_vector(center, "center", 3)


def validate_torque_scale(torque_scale: float) -> float:
    return _finite_scalar(torque_scale, "torque_scale", minimum=0.0, strict=True)


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` over the last axis, without its per-call overhead on tiny arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def wrench_maps(contacts: Sequence[Contact], center: ArrayLike,
                torque_scale: float = 1.0) -> np.ndarray:
    """Matrices mapping each contact's force vector to the object wrench.

    Parameters
    ----------
    contacts : sequence of Contact, length k
    center : ndarray, shape (3,)
        Point (metres) about which torques are taken.
    torque_scale : float
        Torque rows are divided by this length (metres); 1 gives N·m.

    Returns
    -------
    G : ndarray, shape (k, 6, 4)
        ``G[i] @ [p, t1, t2, tau]`` is ``[force (N), torque / torque_scale]``.
    """
    k = len(contacts)
    levers = np.array([contact.position for contact in contacts]) - center  # (k, 3)
    directions = np.array([(c.normal, c.t1, c.t2) for c in contacts])  # (k, 3 vectors, 3)
    maps = np.zeros((k, 6, 4))
    maps[:, :3, :3] = directions.transpose(0, 2, 1)
    moments = cross_rows(levers[:, None, :], directions) / torque_scale
    maps[:, 3:, :3] = moments.transpose(0, 2, 1)
    maps[:, 3:, 3] = directions[:, 0, :] / torque_scale
    return maps


def unit_wrench_sets(contacts: Sequence[Contact], center: ArrayLike,
                     torque_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The wrench set of each contact at unit normal force, ``E_i = {c_i + B_i v : ||v|| <= 1}``.

    Returns
    -------
    c : ndarray, shape (k, 6)
        Wrench of the pure unit normal force.
    B : ndarray, shape (k, 6, 3)
        ``mu·[t1 column, t2 column, en·(torsion column)]``; columns a model does not have are
        zero, so ``c_i·u + ||B_iᵀu||`` is the support function of ``E_i`` for every model.
    """
    maps = wrench_maps(contacts, center, torque_scale)
    c = maps[:, :, 0].copy()
    B = np.zeros((len(contacts), 6, 3))
    for i, contact in enumerate(contacts):
        dimension = contact.cone_dimension
        if dimension >= 3:
            B[i, :, :2] = contact.mu * maps[i, :, 1:3]
        if dimension == 4:
            B[i, :, 2] = contact.mu * contact.en * maps[i, :, 3]
    return c, B
