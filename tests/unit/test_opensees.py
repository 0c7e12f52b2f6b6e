"""The sway models against OpenSeesPy's (the structural engineer's reference) for the same model.

OpenSeesPy is a test extra; these tests skip without it. Its Linux wheel carries its own
libblas.so.3 / liblapack.so.3 but does not find them on a machine without Debian's: they are
loaded from the wheel first (the import then succeeds either way)."""

import ctypes
import importlib.util
import math
import os

import numpy as np
import pytest
import scipy.linalg

from frame_fmu.config import StructureConfig
from frame_fmu.model import FrameModel
from frame_fmu.sway import cantilever_matrices, condensed_storey_stiffness, rotational_crack_compliance


def _opensees():
    spec = importlib.util.find_spec("openseespylinux")
    if spec is None:
        pytest.skip("openseespy is not installed: it is in the test extra (pip install -e '.[test]')")
    lib = os.path.join(os.path.dirname(spec.origin), "lib")
    for name in ("libquadmath.so.0", "libgfortran.so.4", "libblas.so.3", "liblapack.so.3"):
        path = os.path.join(lib, name)
        if os.path.exists(path):
            ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
    import openseespy.opensees as ops

    return ops


E = 32_164_195.1e3
B = D = 0.60
A = B * D
I = B * D**3 / 12.0
L = 3.0


def _column(ops, x0, heights, crack_at, kr, tag0, mass_per_length=0.0):
    """A vertical column of elasticBeamColumn elements (consistent mass) from y = 0, with a
    zeroLength rotational spring of stiffness kr at node index crack_at (None: intact). Returns
    the node tags, bottom first; the spring's upper node continues the column."""
    nodes, tag = [], tag0
    for i, y in enumerate(heights):
        ops.node(tag, x0, float(y))
        nodes.append(tag)
        tag += 1
        if i == crack_at:
            ops.node(tag, x0, float(y))
            ops.uniaxialMaterial("Elastic", tag, kr)
            ops.element("zeroLength", tag, tag - 1, tag, "-mat", tag, "-dir", 3)
            ops.equalDOF(tag - 1, tag, 1, 2)
            nodes.append(tag)
            tag += 1
    for a, b in zip(nodes[:-1], nodes[1:], strict=False):
        ya, yb = ops.nodeCoord(a)[1], ops.nodeCoord(b)[1]
        if yb > ya:
            ops.element("elasticBeamColumn", tag, a, b, A, E, I, 1, "-mass", mass_per_length, "-cMass")
            tag += 1
    return nodes


@pytest.mark.parametrize(("depth", "x_c"), [(0.0, 0.0), (0.3, 0.0), (0.6, 0.0), (0.5, 1.2)])
def test_cracked_cantilever_modes_match_opensees(depth, x_c):
    ops = _opensees()
    n_el, rho_a, top_mass = 10, 2500.0 * A, 5000.0
    c = rotational_crack_compliance(E, I, D, 0.2, depth)
    ours = cantilever_matrices(L, E * I, rho_a, n_el, [(x_c, c)] if c else [], top_mass)
    f_ours = np.sqrt(scipy.linalg.eigh(ours.stiffness, ours.mass, eigvals_only=True)[:3]) / (2 * math.pi)

    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    ops.geomTransf("Linear", 1)
    heights = sorted(set(np.round(np.linspace(0.0, L, n_el + 1), 12)) | {x_c})
    nodes = _column(ops, 0.0, heights, heights.index(x_c) if c else None, 1.0 / c if c else 0.0, 1, rho_a)
    ops.fix(nodes[0], 1, 1, 1)
    tied = set(ops.getConstrainedNodes())  # the upper node of a crack: tied by equalDOF
    for n in nodes[1:]:
        if n not in tied:  # axially rigid: the sway modes alone (the axial model is separate)
            ops.fix(n, 0, 1, 0)
    ops.mass(nodes[-1], top_mass, 0.0, 0.0)
    ops.constraints("Transformation")
    lam = ops.eigen("-fullGenLapack", 3)
    f_ops = np.sqrt(lam) / (2 * math.pi)
    ops.wipe()
    np.testing.assert_allclose(f_ours, f_ops, rtol=1e-3)
    np.testing.assert_allclose(f_ours, f_ops, rtol=1e-8)  # the same element: agreement to round-off


@pytest.mark.parametrize("xi", [0.0, 0.25, 0.5, 1.0])
def test_cracked_storey_stiffness_matches_an_opensees_pushover(xi):
    # One fixed-fixed column under a rigid floor (top rotation held): a unit lateral load at the
    # top, linear static; stiffness = 1 / top displacement.
    ops = _opensees()
    c = rotational_crack_compliance(E, I, D, 0.2, 0.6)
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    ops.geomTransf("Linear", 1)
    heights = sorted({0.0, xi * L, L})
    nodes = _column(ops, 0.0, heights, heights.index(xi * L), 1.0 / c, 1)
    ops.fix(nodes[0], 1, 1, 1)
    ops.fix(nodes[-1], 0, 0, 1)
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    ops.load(nodes[-1], 1.0, 0.0, 0.0)
    ops.system("FullGeneral")
    ops.numberer("Plain")
    ops.constraints("Transformation")
    ops.integrator("LoadControl", 1.0)
    ops.algorithm("Linear")
    ops.analysis("Static")
    assert ops.analyze(1) == 0
    k_ops = 1.0 / ops.nodeDisp(nodes[-1], 1)
    ops.wipe()
    k_ours = condensed_storey_stiffness(E * I, L, [(xi, c)])
    # OpenSees carries axial deformation too (EA finite): under a pure lateral load at a fixed-
    # guided top it is zero, so the two agree to round-off.
    assert k_ours == pytest.approx(k_ops, rel=1e-8)


def test_cracked_shear_frame_sway_modes_match_an_opensees_frame():
    # The paper's four-storey frame, two columns a storey, each cracked a/d = 0.6 at xi = 0.2:
    # OpenSees columns (no mass) tied by rigid floors (equalDOF in x, rotations held), floor
    # masses at one node a floor; its sway frequencies against our shear frame's.
    ops = _opensees()
    xi, depth = 0.2, 0.6
    params = {"storey_crack_depth_ratios": (depth,), "storey_crack_positions": (xi,)}
    f_ours = FrameModel(StructureConfig.from_parameters(params)).sway_modal.frequency_hz
    c = rotational_crack_compliance(E, I, D, 0.2, depth)
    masses = (95_000.0, 90_000.0, 90_000.0, 90_000.0)
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    ops.geomTransf("Linear", 1)
    tag, floor = 1000, {}
    for x0 in (0.0, 6.0):
        ops.node(tag, x0, 0.0)
        ops.fix(tag, 1, 1, 1)
        below = tag
        tag += 1
        for s in range(4):
            y0 = 3.0 * s
            mid = [y0 + xi * 3.0]
            prev = below
            for y in mid:  # the crack's double node
                ops.node(tag, x0, y)
                ops.node(tag + 1, x0, y)
                ops.uniaxialMaterial("Elastic", tag + 1, 1.0 / c)
                ops.element("zeroLength", tag + 1, tag, tag + 1, "-mat", tag + 1, "-dir", 3)
                ops.equalDOF(tag, tag + 1, 1, 2)
                ops.element("elasticBeamColumn", tag + 2, prev, tag, A, E, I, 1)
                prev = tag + 1
                tag += 3
            ops.node(tag, x0, y0 + 3.0)
            ops.element("elasticBeamColumn", tag + 1, prev, tag, A, E, I, 1)
            floor.setdefault(s, []).append(tag)
            below = tag
            tag += 2
    for s, (left, right) in floor.items():
        ops.fix(left, 0, 1, 1)
        ops.fix(right, 0, 1, 1)
        ops.equalDOF(left, right, 1)
        ops.mass(left, masses[s], 0.0, 0.0)
    ops.constraints("Transformation")
    lam = ops.eigen("-fullGenLapack", 4)
    ops.wipe()
    f_ops = np.sqrt(lam) / (2 * math.pi)
    np.testing.assert_allclose(f_ours, f_ops, rtol=1e-3)
    np.testing.assert_allclose(f_ours, f_ops, rtol=1e-8)  # the same model: to round-off (2.6e-14 here)
