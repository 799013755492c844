"""AffineLPV: validation, frozen evaluation, one balancing for both vertices, from_frozen."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.schedule import AffineLPV, from_frozen

#: Rounding-level agreement: the affine evaluation is exact arithmetic on O(1)
#: matrices up to a few ulps (power-of-two balancing is exact).
EXACT_RTOL = 1e-12


def _lpv() -> AffineLPV:
    # x'' + 2 x' + p x = w, z = x, on p in [1, 4]
    return AffineLPV(
        [[0, 1], [0, -2]], [[0, 0], [-1, 0]], [[0], [1]], [[0], [0]],
        [[1, 0]], [[0, 0]], [[0]], [[0]], 1.0, 4.0, state_names=("x", "v"),
    )  # fmt: skip


def test_at_is_affine_and_vertices_are_the_ends():
    lpv = _lpv()
    A1, A4 = lpv.vertices()[0][0], lpv.vertices()[1][0]
    for p in (1.0, 2.5, 4.0):
        A = lpv.at(p)[0]
        # affine: A(p) is the interpolation of the vertices
        assert_allclose(A, A1 + (p - 1.0) / 3.0 * (A4 - A1), rtol=EXACT_RTOL)
    G = lpv.at(1.0, as_ss=True)
    assert isinstance(G, control.StateSpace)
    assert_allclose(control.dcgain(G), 1.0, rtol=EXACT_RTOL)  # 1/(s^2 + 2s + 1) at s = 0
    assert (lpv.nstates, lpv.ninputs, lpv.noutputs) == (2, 1, 1)


def test_autonomous_has_no_channel():
    lpv = AffineLPV.autonomous([[0, 1], [0, -1]], [[0, 0], [-1, 0]], 1.0, 4.0)
    assert (lpv.ninputs, lpv.noutputs) == (0, 0)
    assert lpv.at(2.0)[1].shape == (2, 0)


def _comau_frozen(p: float) -> control.StateSpace:
    # the 3-state speed plant (4.3) in ONE fixed realisation (no per-p balancing)
    m = load_parameter_set("comau_axis1")
    Jm, fm, f, K, Kr, d = m.Jm, m.fm, m.f, m.K, m.Kr, m.d
    A = [
        [0.0, 1.0 / Kr, -1.0],
        [-K / (Kr * Jm), -(fm + d / Kr**2) / Jm, d / (Kr * Jm)],
        [K * p, d / Kr * p, -(f + d) * p],
    ]
    return control.ss(A, [[0.0], [1.0 / Jm], [0.0]], [[0.0, 1.0, 0.0]], [[0.0]])


def test_balanced_is_one_similarity_for_the_whole_range():
    m = load_parameter_set("comau_axis1")
    lpv = from_frozen(_comau_frozen, 1.0 / m.Jl_max, 1.0 / m.Jl_min)
    scaled, t = lpv.balanced()
    # powers of two: the scaling is exact in floating point
    assert_allclose(np.log2(t), np.round(np.log2(t)), atol=0)
    for p in lpv.grid(7):
        A, B, C, D = lpv.at(p)
        As, Bs, Cs, Ds = scaled.at(p)
        # the same similarity at every p: x = T x~
        assert_allclose(As, (A * t[None, :]) / t[:, None], rtol=EXACT_RTOL)
        w = np.array([1.0, 300.0, 3000.0])
        assert_allclose(
            control.ss(As, Bs, Cs, Ds)(1j * w), control.ss(A, B, C, D)(1j * w), rtol=1e-9
        )  # frequency response unchanged up to the solve's rounding

    def spread(M: np.ndarray) -> float:
        a = np.abs(M[M != 0])
        return float(a.max() / a.min())

    # the ten-decade realisation is compressed (here ~1e9 -> below 1e5)
    a_vertex, s_vertex = lpv.at(lpv.p_hi)[0], scaled.at(lpv.p_hi)[0]
    assert spread(a_vertex) > 1e8
    assert spread(s_vertex) < spread(a_vertex) / 1e3


def test_from_frozen_recovers_the_family():
    m = load_parameter_set("comau_axis1")
    lpv = from_frozen(_comau_frozen, 1.0 / m.Jl_max, 1.0 / m.Jl_min)
    for p in lpv.grid(9):
        A = lpv.at(p)[0]
        assert_allclose(A, _comau_frozen(p).A, rtol=1e-12, atol=1e-12 * np.abs(A).max())
    # the link row only: A1 is zero except the last row
    assert not np.any(lpv.A1[:2])


def test_from_frozen_rejects_a_nonaffine_family():
    with pytest.raises(InputError, match="not affine") as exc:
        from_frozen(lambda p: control.ss([[-(p**2)]], [[1.0]], [[1.0]], [[0.0]]), 1.0, 2.0)
    assert exc.value.field == "fn"


def test_from_frozen_rejects_a_per_p_balanced_realisation():
    # motorlink_ss balances each frozen model: a p-dependent similarity, not affine
    m = load_parameter_set("comau_axis1")
    with pytest.raises(InputError, match="no per-p balancing"):
        from_frozen(lambda p: motorlink_ss(m.replace(Jl=1.0 / p)), 1 / m.Jl_max, 1 / m.Jl_min)


def test_from_frozen_rejects_shape_changes_and_non_systems():
    def grows(p: float) -> control.StateSpace:
        n = 1 if p < 1.5 else 2
        return control.ss(-np.eye(n), np.ones((n, 1)), np.ones((1, n)), [[0.0]])

    with pytest.raises(InputError, match="changes shape"):
        from_frozen(grows, 1.0, 2.0)
    with pytest.raises(InputError, match="state-space") as exc:
        from_frozen(lambda p: p, 1.0, 2.0)
    assert exc.value.field == "fn"
    with pytest.raises(InputError) as exc:
        from_frozen(lambda p: control.ss([[-p]], [[1.0]], [[1.0]], [[0.0]]), 2.0, 1.0)
    assert exc.value.field == "p_hi"


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"A0": [[0.0, 1.0]]}, "A0"),  # not square
        ({"A1": [[0.0]]}, "A1"),
        ({"B0": [[0.0], [1.0], [2.0]]}, "B0"),
        ({"B1": [[0.0, 1.0], [0.0, 1.0]]}, "B1"),
        ({"C0": [[1.0, 0.0, 0.0]]}, "C0"),
        ({"D1": [[0.0, 0.0]]}, "D1"),
        ({"A0": [[0.0, np.nan], [0.0, -2.0]]}, "A0"),
        ({"C1": [[np.inf, 0.0]]}, "C1"),
        ({"B0": "abc"}, "B0"),
        ({"D0": [1.0]}, "D0"),
        ({"p_lo": 4.0}, "p_hi"),
        ({"p_lo": float("nan")}, "p_lo"),
        ({"p_hi": "4"}, "p_hi"),
        ({"p_lo": True}, "p_lo"),
        ({"state_names": ("x",)}, "state_names"),
    ],
)
def test_bad_input_names_the_field(change, field):
    base = {
        "A0": [[0, 1], [0, -2]], "A1": [[0, 0], [-1, 0]], "B0": [[0], [1]], "B1": [[0], [0]],
        "C0": [[1, 0]], "C1": [[0, 0]], "D0": [[0]], "D1": [[0]], "p_lo": 1.0, "p_hi": 4.0,
    }  # fmt: skip
    base.update(change)
    with pytest.raises(InputError) as exc:
        AffineLPV(**base)
    assert exc.value.field == field


def test_transformed_rejects_bad_scaling():
    with pytest.raises(InputError) as exc:
        _lpv().transformed([1.0, -1.0])
    assert exc.value.field == "t"


def test_frozen_dataclass():
    lpv = _lpv()
    with pytest.raises(AttributeError):
        lpv.p_lo = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        lpv.A0[0, 0] = 1.0  # read-only arrays
