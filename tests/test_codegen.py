"""Generated C code: the compiled horizon map against the numpy model, the cache, the fallback."""

import casadi as ca
import numpy as np
import pytest

from cablesim import codegen
from cablesim.model_files import compile_spec
from cablesim.robots.cable.adapter import CableRobot
from cablesim.robots.cable.dynamics import CableRobotDynamics, output_affine_batch
from cablesim.robots.cable.settings import CablePlant
from cablesim.robots.cable.wrench_zonotope import facets, subset_inverses
from controllers.cable.constraint_mapping import box_bounds
from controllers.cable.horizon_map import HorizonMap

N = 7


@pytest.fixture(scope="module", params=["seed", "ipanema2"])
def dyn(request):
    return CableRobotDynamics.from_model(
        compile_spec(CableRobot.model_spec(plant=CablePlant(robot=request.param)))
    )


def _states(dyn, seed=0):
    rng = np.random.default_rng(seed)
    home = dyn.params.home
    poses = np.hstack([rng.uniform(-0.3, 0.3, (N, 3)) + home, rng.uniform(-0.4, 0.4, (N, 3))])
    return np.hstack([poses, rng.normal(size=(N, 6))])


def _halfspaces(rows, lo, hi):
    """Rows of unit length, signed so that the largest entry is positive, with their bounds:
    the same half-spaces whatever scale a method gives its rows."""
    norm = np.linalg.norm(rows, axis=-1)
    big = np.take_along_axis(rows, np.abs(rows).argmax(axis=-1)[..., None], axis=-1)[..., 0]
    sign = np.sign(big) / norm
    lo_s, hi_s = lo * sign, hi * sign
    return rows * sign[..., None], np.minimum(lo_s, hi_s), np.maximum(lo_s, hi_s)


@pytest.mark.parametrize("mapping", ["exact", "box"])
def test_compiled_horizon_map_equals_the_numpy_model(dyn, mapping):
    """P, W and the mapped bounds from the CasADi form of eq. (4) in generated C agree with
    output_affine_batch (numpy, written separately) and with the mapping of section 5.1 made
    another way (exact: every 6-subset's inverse, :func:`facets`; box: eq. 7-9), to 1e-9."""
    m = dyn.params.n_cables
    u_lo, u_hi = np.full(m, 0.5), np.full(m, 59.5)
    hmap = HorizonMap(dyn, N, mapping, u_lo, u_hi)
    assert hmap.compiled is not None, "these machines have a C compiler"
    states, d = _states(dyn), np.array([0.1, -0.2, 0.3, 0.01, 0.02, -0.03])
    drift, gain, inverse, rows, lo, hi = (np.array(a) for a in hmap(states, d))
    p, w = output_affine_batch(dyn, states[:, :6], states[:, 6:])
    np.testing.assert_allclose(drift, p + d, atol=1e-12)
    np.testing.assert_allclose(gain, w, atol=1e-12)
    base = list(hmap.base)
    np.testing.assert_allclose(inverse @ w[:, :, base], np.broadcast_to(np.eye(6), (N, 6, 6)), atol=1e-10)
    if mapping == "exact":
        ref = facets(w, subset_inverses(w), p + d, u_lo, u_hi)
        got, want = _halfspaces(rows, lo, hi), _halfspaces(*ref)
        for a, b in zip(got, want, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9 * max(1.0, np.abs(b).max()))
        if m == 6:
            np.testing.assert_allclose(rows @ w, np.broadcast_to(np.eye(6), (N, 6, 6)), atol=1e-10)
    else:
        lo_ref, hi_ref = box_bounds(p + d, w, u_lo, u_hi)
        np.testing.assert_allclose(lo, lo_ref, atol=1e-10 * np.abs(lo_ref).max())
        np.testing.assert_allclose(hi, hi_ref, atol=1e-10 * np.abs(hi_ref).max())
    numpy_path = HorizonMap(dyn, N, mapping, u_lo, u_hi, codegen=False)(states, d)
    for a, b in zip(
        (drift, rows, lo, hi), (numpy_path.drift, numpy_path.rows, numpy_path.lo, numpy_path.hi), strict=True
    ):
        np.testing.assert_allclose(a, b, atol=1e-9 * max(1.0, np.abs(b).max()))


def _function(scale: float):
    x = ca.SX.sym("x", 3, 2)
    return ca.Function("scaled", [x], [scale * ca.sin(x), ca.sum1(x)])


def test_compiled_function_caches_by_source_and_matches_casadi(fresh_cache):
    first = codegen.compile_function(_function(2.0))
    entries = sorted((codegen.cache_dir() / "codegen").glob("*.so"))
    again = codegen.compile_function(_function(2.0))  # same source: the cached library
    assert sorted((codegen.cache_dir() / "codegen").glob("*.so")) == entries
    other = codegen.compile_function(_function(3.0))  # another constant: another entry
    assert len(list((codegen.cache_dir() / "codegen").glob("*.so"))) == len(entries) + 1
    x = np.arange(6.0).reshape(3, 2) / 7
    for fn, scale in ((first, 2.0), (again, 2.0), (other, 3.0)):
        out, col_sums = fn(x)
        np.testing.assert_allclose(out, scale * np.sin(x), atol=1e-15)
        np.testing.assert_allclose(col_sums.ravel(), x.sum(axis=0), atol=1e-15)


def test_without_a_compiler_it_says_so_once_and_returns_none(monkeypatch, capsys):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    monkeypatch.setattr(codegen, "_warned", False)
    assert codegen.compile_function(_function(2.0)) is None
    assert codegen.compile_function(_function(2.0)) is None
    err = capsys.readouterr().err
    assert err.count("no C compiler found") == 1


def test_a_compiled_nlp_solves_as_the_interpreted_one_and_says_its_build_once(capsys, fresh_cache):
    """Rosenbrock's problem with a constraint and a parameter, through IPOPT both ways."""
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p")
    rosenbrock = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    nlp = {"x": x, "p": p, "f": rosenbrock, "g": x[0] ** 2 + x[1] ** 2 - p}
    options = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
    interpreted = ca.nlpsol("rosenbrock_disc", "ipopt", nlp, options)
    library = codegen.compile_nlp(interpreted, "the test NLP")
    assert library is not None and library.exists()
    assert codegen.compile_nlp(interpreted, "the test NLP") == library  # the cached entry
    assert capsys.readouterr().err.count("compiling the test NLP") == 1
    compiled = ca.nlpsol("rosenbrock_disc", "ipopt", str(library), options)
    for radius in (0.5, 2.0):
        args = {"x0": [0.1, 0.1], "p": radius**2, "lbg": -np.inf, "ubg": 0.0}
        want = np.asarray(interpreted(**args)["x"]).ravel()
        got = np.asarray(compiled(**args)["x"]).ravel()
        np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(got, [1.0, 1.0], atol=1e-6)  # the disc holds the optimum
