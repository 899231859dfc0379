"""The finite-element model of a soft pad: triquadratic elements, assembly, and the front
face's normal compliance (the part of :mod:`softgrasp.contact.elastic_pad` that builds
matrices).

The pad is a tensor grid of ``dx x dy x dz`` boxes (uniform across, graded through the
thickness); each is a 27-node Lagrange hexahedron of scikit-fem (``ElementHex2``), whose
gradient integrals on the unit cube are assembled once by scikit-fem and scaled to every
box (exact: the map is affine and diagonal). Nodes are numbered on the grid of element
corners and midpoints, ``node = (k NY + j) NX + i``, unknowns ``3 node + component``, so
the global matrix is scattered with array arithmetic instead of element by element.
Everything is in SI units; the stiffness is for ``E = 1`` Pa (it scales with ``E``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from softgrasp.contact.pad import positive_finite_float

__all__ = ["LAYER_GROWTH", "assemble_stiffness", "element_layers", "element_matrices",
           "front_compliance", "lumped_weights", "quadratic_nodes"]

LAYER_GROWTH = 1.5  # ratio of successive element layers from the front face to the back


def element_layers(thickness: float, element_size: float) -> np.ndarray:
    """Element layer thicknesses (m) from the front face to the back: the first one
    ``min(element_size, thickness / 2)``, each next one 1.5 times thicker, at least two,
    scaled to add up to ``thickness``."""
    thickness = positive_finite_float("thickness", thickness)
    first = min(positive_finite_float("element_size", element_size), thickness / 2)
    layers = [first]
    while sum(layers) < thickness * (1 - 1e-9) or len(layers) < 2:
        layers.append(layers[-1] * LAYER_GROWTH)
    # The last layer would overshoot; share the excess so that no layer is a sliver.
    return np.asarray(layers) * (thickness / sum(layers))


@lru_cache(maxsize=1)
def _unit_gradient_integrals() -> np.ndarray:
    """``G[a, b, m, n] = int over the unit cube of d_a N_m d_b N_n`` for the 27 scalar
    triquadratic shape functions of scikit-fem's ``ElementHex2``, nodes in tensor order
    ``m = (k 3 + j) 3 + i`` at ``(i/2, j/2, k/2)``: (3, 3, 27, 27)."""
    try:
        from skfem import Basis, BilinearForm, ElementHex2, MeshHex, asm
    except ImportError:  # pragma: no cover - depends on the installation
        raise ImportError("the elastic pad needs scikit-fem: pip install 'softgrasp[fem]'") \
            from None
    mesh = MeshHex.init_tensor(np.array([0.0, 1.0]), np.array([0.0, 1.0]),
                               np.array([0.0, 1.0]))
    # Order 4 is exact for the products of these polynomial gradients on a box.
    basis = Basis(mesh, ElementHex2(), intorder=4)
    index = np.rint(2 * basis.doflocs).astype(int)
    order = np.empty(basis.N, dtype=int)
    order[(index[2] * 3 + index[1]) * 3 + index[0]] = np.arange(basis.N)
    if sorted(order) != list(range(27)):  # pragma: no cover - a scikit-fem change
        raise RuntimeError("scikit-fem's ElementHex2 nodes are not on a 3 x 3 x 3 grid")
    integrals = np.empty((3, 3, 27, 27))
    for a in range(3):
        for b in range(3):
            # scikit-fem's rows are the test function v, its columns the trial u.
            form = BilinearForm(lambda u, v, _, a=a, b=b: v.grad[a] * u.grad[b])
            integrals[a, b] = asm(form, basis).toarray()[np.ix_(order, order)]
    return integrals


def element_matrices(dx: float, dy: float, dz: float) -> tuple[np.ndarray, np.ndarray]:
    """The (81, 81) stiffness of one ``dx x dy x dz`` (m) box element, split into the
    parts multiplying the Lame constants: ``K = lambda K_vol + mu K_dev`` (N/m per Pa).

    Local dof ``3 m + c`` is component ``c`` of node ``m = (k 3 + j) 3 + i`` at ``(i dx/2,
    j dy/2, k dz/2)``. With ``G_ab`` the integrals of ``d_a N_m d_b N_n`` over the box
    (the unit cube's, scaled by ``dx dy dz / (L_a L_b)``), ``div u div v`` gives
    ``K_vol[(m,c),(n,d)] = G_cd`` and ``2 eps(u):eps(v)`` gives
    ``K_dev[(m,c),(n,d)] = delta_cd sum_b G_bb + G_dc``.
    """
    sides = np.array([dx, dy, dz], dtype=float)
    scaled = _unit_gradient_integrals() * (np.prod(sides) / np.outer(sides, sides))[:, :, None,
                                                                                     None]
    volumetric = scaled.transpose(2, 0, 3, 1).reshape(81, 81)  # [(m, c), (n, d)] = G_cd
    laplacian = np.einsum("bbmn->mn", scaled)
    deviatoric = (np.einsum("mn,cd->mcnd", laplacian, np.eye(3))
                  + scaled.transpose(2, 1, 3, 0)).reshape(81, 81)  # G_dc at [(m,c),(n,d)]
    return volumetric, deviatoric


def assemble_stiffness(xs: np.ndarray, ys: np.ndarray, zs: np.ndarray,
              poisson: float) -> tuple[scipy.sparse.csc_matrix, tuple[int, int, int]]:
    """Global stiffness (E = 1 Pa) on the tensor grid of element corners ``xs, ys, zs``
    (uniform in x and y); nodes ``(k NY + j) NX + i`` on the grid of corners and
    midpoints, dof ``3 node + component``."""
    lam = poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson))
    mu = 1.0 / (2.0 * (1.0 + poisson))
    nx, ny = len(xs) - 1, len(ys) - 1
    shape = (2 * nx + 1, 2 * ny + 1, 2 * len(zs) - 1)
    local = np.arange(27)
    ex, ey = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"))
    rows, columns, values = [], [], []
    for ez in range(len(zs) - 1):
        volumetric, deviatoric = element_matrices(float(xs[1] - xs[0]), float(ys[1] - ys[0]),
                                                   float(zs[ez + 1] - zs[ez]))
        element = lam * volumetric + mu * deviatoric
        node = (((2 * ez + local // 9) * shape[1] + 2 * ey[:, None] + (local // 3) % 3)
                * shape[0] + 2 * ex[:, None] + local % 3)
        dof = (3 * node[:, :, None] + np.arange(3)).reshape(len(ex), 81)
        rows.append(np.repeat(dof, 81, axis=1).ravel())
        columns.append(np.tile(dof, (1, 81)).ravel())
        values.append(np.broadcast_to(element.ravel(), (len(ex), 81 * 81)).ravel())
    size = 3 * shape[0] * shape[1] * shape[2]
    stiffness = scipy.sparse.coo_matrix(
        (np.concatenate(values), (np.concatenate(rows), np.concatenate(columns))),
        shape=(size, size)).tocsc()
    return stiffness, shape


def front_compliance(stiffness: scipy.sparse.csc_matrix, shape: tuple[int, int, int],
                      quarter: bool) -> tuple[np.ndarray, int]:
    """The front face's normal compliance ``w = C f`` (inward, E = 1 Pa) and the number
    of free unknowns, with the back face bonded, the front's normal free and (quarter)
    ``u_x = 0`` on ``x = 0`` and ``u_y = 0`` on ``y = 0``.

    The front normals are ordered last, so the trailing block of the sparse factors is
    their Schur complement ``S = L_cc U_cc`` (the condensed stiffness) and ``C = S^-1``;
    scipy's SuperLU solves many right-hand sides one at a time, ten times slower.
    """
    nodes = np.arange(shape[0] * shape[1] * shape[2])
    i, j, k = nodes % shape[0], (nodes // shape[0]) % shape[1], nodes // (shape[0] * shape[1])
    fixed = np.zeros(3 * len(nodes), dtype=bool)
    for component in range(3):
        fixed[3 * nodes[k == 0] + component] = True
    if quarter:
        fixed[3 * nodes[i == 0]] = True
        fixed[3 * nodes[j == 0] + 1] = True
    front = 3 * nodes[k == shape[2] - 1] + 2
    last = np.zeros_like(fixed)
    last[front] = True
    by_node = np.repeat(_node_order(stiffness, shape), 3) * 3 + np.tile(np.arange(3),
                                                                          len(nodes))
    order = np.concatenate([by_node[~(fixed | last)[by_node]], front])
    # Symmetric positive definite: no pivoting, and the order is kept as given.
    factor = scipy.sparse.linalg.splu(stiffness[order][:, order].tocsc(),
                                      permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
    size, count = len(order), len(front)
    tail = np.arange(size - count, size)
    if not (np.array_equal(factor.perm_c[tail], tail)
            and np.array_equal(factor.perm_r[tail], tail)):  # pragma: no cover - SuperLU
        raise RuntimeError("SuperLU reordered the front face's unknowns")
    schur = (factor.L[tail][:, tail] @ factor.U[tail][:, tail]).toarray()
    schur = 0.5 * (schur + schur.T)
    compliance = scipy.linalg.cho_solve(scipy.linalg.cho_factor(schur), np.eye(count))
    return 0.5 * (compliance + compliance.T), size


def _node_order(stiffness: scipy.sparse.csc_matrix, shape: tuple[int, int, int]) -> np.ndarray:
    """A fill-reducing elimination order of the nodes (minimum degree on the node graph,
    a ninth of the unknowns' graph; the front nodes' normals go last regardless)."""
    coupled = stiffness.tocoo()
    count = shape[0] * shape[1] * shape[2]
    graph = scipy.sparse.coo_matrix((np.ones(coupled.nnz), (coupled.row // 3, coupled.col // 3)),
                                    shape=(count, count)).tocsc()
    graph.data[:] = -1.0
    # A diagonally dominant matrix on the graph: factorable without pivoting.
    graph = graph + scipy.sparse.diags(1.0 - np.asarray(graph.sum(axis=1)).ravel())
    ordering = scipy.sparse.linalg.splu(graph.tocsc(), permc_spec="MMD_AT_PLUS_A",
                                        diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return np.argsort(ordering.perm_c)


def quadratic_nodes(corners: np.ndarray) -> np.ndarray:
    """Element corners and midpoints, in order: the nodes of quadratic elements."""
    nodes = np.empty(2 * len(corners) - 1)
    nodes[0::2] = corners
    nodes[1::2] = 0.5 * (corners[:-1] + corners[1:])
    return nodes


def lumped_weights(corners: np.ndarray) -> np.ndarray:
    """Integral of each 1-D quadratic shape function (Simpson's 1/6, 4/6, 1/6 per
    element) on the nodes of :func:`quadratic_nodes`, m; the face weights are their
    outer product."""
    lengths = np.diff(corners)
    weights = np.zeros(2 * len(corners) - 1)
    weights[0:-1:2] += lengths / 6
    weights[1::2] += 4 * lengths / 6
    weights[2::2] += lengths / 6
    return weights
