"""The compiled kernel: eq. (3) with friction eq. (7), its integrator and its helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import PAPER_LIKE, friction_slope_at_zero, friction_torque
from pendubot_gym.dynamics.params import PRESETS, PendubotParams

PI = math.pi
HANGING = (-PI / 2, 0.0, 0.0, 0.0)
EQUILIBRIA = [(PI / 2, 0.0), (-PI / 2, 0.0), (PI / 2, PI), (-PI / 2, PI)]
ELBOW_FRICTION = np.array([0.002, 100.0, 10.0, 0.002, 100.0, 1e-3])


# --- fixtures and helpers ---------------------------------------------------------------------


@pytest.fixture(params=["eom2015", "dfki_c1"])
def theta(request) -> np.ndarray:
    return PRESETS[request.param].theta


@pytest.fixture
def theta_eom() -> np.ndarray:
    return PRESETS["eom2015"].theta


@pytest.fixture
def p_free(theta_eom) -> np.ndarray:
    return kernel.model_vector(theta_eom, np.zeros((2, 6)))


@pytest.fixture
def p_paper(theta_eom) -> np.ndarray:
    """PAPER_LIKE on the actuated joint (the package default)."""
    return kernel.model_vector(theta_eom, np.vstack([PAPER_LIKE, np.zeros(6)]))


@pytest.fixture
def p_both(theta_eom) -> np.ndarray:
    """Friction on both joints."""
    return kernel.model_vector(theta_eom, np.vstack([PAPER_LIKE, ELBOW_FRICTION]))


def trajectory(x0, p, n_calls, h, n_substeps, ua=0.0, uu=0.0, v_max=1e6) -> np.ndarray:
    """States after each of ``n_calls`` calls of ``integrate`` (row 0 is ``x0``)."""
    x = np.array(x0, dtype=np.float64)
    out = np.empty((n_calls + 1, 4))
    out[0] = x
    for i in range(n_calls):
        status = kernel.integrate(x, ua, uu, p, h, n_substeps, v_max)
        assert status == kernel.STATUS_OK
        out[i + 1] = x
    return out


def mass_matrix(theta, qu) -> np.ndarray:
    th1, th2, th3, _, _ = theta
    c = math.cos(qu)
    return np.array([[th1 + th2 + 2 * th3 * c, th2 + th3 * c], [th2 + th3 * c, th2]])


def reference_accelerations(x, ua, uu, theta, fa, fu) -> np.ndarray:
    """Eq. (3) of the paper written out independently: M ddq = u - C dq - G - f."""
    qa, qu, dqa, dqu = x
    _, _, th3, th4, th5 = theta
    cdq = np.array([-th3 * math.sin(qu) * (2 * dqa * dqu + dqu**2), th3 * math.sin(qu) * dqa**2])
    g = np.array([th4 * math.cos(qa) + th5 * math.cos(qa + qu), th5 * math.cos(qa + qu)])
    f = np.array([float(friction_torque(dqa, fa)), float(friction_torque(dqu, fu))])
    return np.linalg.solve(mass_matrix(theta, qu), np.array([ua, uu]) - cdq - g - f)


def numerical_jacobian(p, x0, ua=0.0, eps=1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of ``kernel.rhs`` in the state and in ``ua``."""
    x0 = np.asarray(x0, dtype=np.float64)
    A = np.empty((4, 4))
    for j in range(4):
        d = np.zeros(4)
        d[j] = eps
        A[:, j] = (kernel.rhs(x0 + d, ua, 0.0, p) - kernel.rhs(x0 - d, ua, 0.0, p)) / (2 * eps)
    B = (kernel.rhs(x0, ua + eps, 0.0, p) - kernel.rhs(x0, ua - eps, 0.0, p)) / (2 * eps)
    return A, B


def eq35(theta) -> tuple[np.ndarray, np.ndarray]:
    """A, B of eq. (35) as printed in the paper."""
    th1, th2, th3, th4, th5 = theta
    Y = th1 * th2 - th3**2
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 0] = (th2 * th4 - th3 * th5) / Y
    A[2, 1] = -th3 * th5 / Y
    A[3, 0] = ((th1 + th3) * th5 - (th2 + th3) * th4) / Y
    A[3, 1] = (th1 + th3) * th5 / Y
    B = np.array([0.0, 0.0, th2 / Y, -(th2 + th3) / Y])
    return A, B


@st.composite
def coefficient_sets(draw) -> np.ndarray:
    g1 = draw(st.floats(0.0, 0.2))
    g2 = draw(st.floats(0.0, 1000.0))
    g3 = g2 * draw(st.floats(0.0, 1.0))
    g4 = draw(st.floats(0.0, 0.2))
    g5 = draw(st.floats(0.0, 1000.0))
    g6 = draw(st.floats(0.0, 0.05))
    return np.array([g1, g2, g3, g4, g5, g6])


# --- eq. (3) itself ---------------------------------------------------------------------------


def test_accelerations_match_eq3(theta):
    rng = np.random.default_rng(0)
    friction = np.vstack([PAPER_LIKE, ELBOW_FRICTION])
    p = kernel.model_vector(theta, friction)
    for _ in range(200):
        x = rng.uniform([-4, -4, -20, -20], [4, 4, 20, 20])
        x[2:] *= rng.choice([1.0, 1e-3])  # also the stiff region near zero speed
        ua, uu = rng.uniform(-2, 2, size=2)
        got = np.array(kernel.accelerations(*x, ua, uu, p))
        np.testing.assert_allclose(got, reference_accelerations(x, ua, uu, theta, *friction), rtol=1e-10,
                                   atol=1e-10)
        np.testing.assert_array_equal(kernel.rhs(x, ua, uu, p), [x[2], x[3], got[0], got[1]])


# --- energy -----------------------------------------------------------------------------------


def test_energy_formula(theta):
    p = kernel.model_vector(theta, np.zeros((2, 6)))
    rng = np.random.default_rng(1)
    x = rng.uniform(-5, 5, size=(50, 4))
    E = kernel.energy_batch(x, p)
    for row, e in zip(x, E, strict=True):
        dq = row[2:]
        expected = 0.5 * dq @ mass_matrix(theta, row[1]) @ dq + theta[3] * math.sin(row[0]) + theta[4] * math.sin(
            row[0] + row[1]
        )
        assert e == pytest.approx(expected, rel=1e-12, abs=1e-12)
    # E_top = th4 + th5, E_bottom = -(th4 + th5)
    top_bottom = kernel.energy_batch(np.array([[PI / 2, 0, 0, 0], HANGING]), p)
    np.testing.assert_allclose(top_bottom, [theta[3] + theta[4], -(theta[3] + theta[4])], rtol=1e-14)


def _relative_drift(states, p) -> float:
    E = kernel.energy_batch(states, p)
    return float(np.max(np.abs(E - E[0])) / abs(E[0]))


def test_energy_conserved_small_swing(p_free):
    states = trajectory((-PI / 2 + 0.5, 0.0, 0.0, 0.0), p_free, n_calls=1000, h=1e-3, n_substeps=10)
    assert _relative_drift(states, p_free) < 1e-6
    # it did swing: the elbow moved and the shoulder passed the bottom
    assert np.ptp(states[:, 1]) > 0.1 and states[:, 0].min() < -PI / 2 - 0.3


def test_energy_conserved_released_near_top(p_free):
    states = trajectory((PI / 2 - 1e-3, 1e-3, 0.0, 0.0), p_free, n_calls=1000, h=1e-3, n_substeps=10)
    assert _relative_drift(states, p_free) < 1e-4
    assert np.abs(states[:, 2:]).max() > 50.0  # the links whirl at 70-80 rad/s


def test_energy_drift_detects_a_bad_step(p_free):
    """Control: at 20 ms per step RK4 visibly drifts on the whirling run, so the bound bites."""
    states = trajectory((PI / 2 - 1e-3, 1e-3, 0.0, 0.0), p_free, n_calls=500, h=2e-2, n_substeps=1)
    assert _relative_drift(states, p_free) > 1e-4


@pytest.mark.parametrize("x0", [(PI / 2 - 1e-3, 1e-3, 0.0, 0.0), (-PI / 2 + 1.0, 0.5, 0.0, 0.0)])
def test_friction_dissipates(p_both, x0):
    states = trajectory(x0, p_both, n_calls=5000, h=1e-3, n_substeps=1)
    E = kernel.energy_batch(states, p_both)
    assert np.all(np.diff(E) <= 1e-12)
    assert E[-1] < E[0] - 0.05  # and it removed a fair amount


@pytest.mark.parametrize(("ua", "uu"), [(0.4, 0.0), (0.4, 0.05), (-0.3, 0.0)])
def test_energy_rate_is_power_minus_friction(p_both, ua, uu):
    """dE/dt = dqa tau + dqu uu - dqa fa(dqa) - dqu fu(dqu) along the RK4 solution."""
    h = 1e-5
    states = trajectory((0.3, -0.4, 1.5, -2.0), p_both, n_calls=20000, h=h, n_substeps=1, ua=ua, uu=uu)
    E = kernel.energy_batch(states, p_both)
    rate = (E[2:] - E[:-2]) / (2 * h)
    x = states[1:-1]
    input_power = x[:, 2] * ua + x[:, 3] * uu
    friction_power = x[:, 2] * friction_torque(x[:, 2], PAPER_LIKE) + x[:, 3] * friction_torque(x[:, 3], ELBOW_FRICTION)
    assert np.abs(rate - (input_power - friction_power)).max() < 1e-5
    # the friction term matters here (and the shoulder passed through zero speed, the stiff part)
    assert np.abs(friction_power).max() > 0.1
    assert x[:, 2].min() < 0 < x[:, 2].max()


# --- equilibria and linearisation -------------------------------------------------------------


@pytest.mark.parametrize("friction", ["none", "actuated", "both"])
@pytest.mark.parametrize("q", EQUILIBRIA)
def test_natural_equilibria(theta, friction, q):
    rows = {"none": (np.zeros(6), np.zeros(6)), "actuated": (PAPER_LIKE, np.zeros(6)),
            "both": (PAPER_LIKE, ELBOW_FRICTION)}[friction]
    p = kernel.model_vector(theta, np.vstack(rows))
    x = np.array([q[0], q[1], 0.0, 0.0])
    assert np.abs(kernel.rhs(x, 0.0, 0.0, p)).max() < 1e-12
    # a little away from it, it is not one
    assert np.abs(kernel.rhs(x + [0.01, 0.0, 0.0, 0.0], 0.0, 0.0, p)).max() > 1e-3


@pytest.mark.parametrize("q", EQUILIBRIA)
def test_only_hanging_is_stable(theta, q):
    p = kernel.model_vector(theta, np.zeros((2, 6)))
    A, _ = numerical_jacobian(p, [q[0], q[1], 0.0, 0.0])
    re = np.linalg.eigvals(A).real
    if q == (-PI / 2, 0.0):
        assert np.abs(re).max() < 1e-6  # a centre without friction
    else:
        assert re.max() > 1.0


def test_linearisation_at_top_is_eq35(theta):
    p = kernel.model_vector(theta, np.zeros((2, 6)))
    A, B = numerical_jacobian(p, [PI / 2, 0.0, 0.0, 0.0])
    A35, B35 = eq35(theta)
    np.testing.assert_allclose(A, A35, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(B, B35, rtol=1e-6, atol=1e-6)
    # the top is a saddle: the linearisation is not trivially satisfied
    assert np.abs(A35[2:, :2]).min() > 1.0


# --- model terms of section II ----------------------------------------------------------------


@pytest.fixture
def random_states() -> np.ndarray:
    rng = np.random.default_rng(2)
    return np.ascontiguousarray(rng.uniform([-4, -4, -15, -15], [4, 4, 15, 15], size=(300, 4)))


def test_model_terms_affine_in_torque(theta, random_states):
    p_free = kernel.model_vector(theta, np.zeros((2, 6)))
    p_fric = kernel.model_vector(theta, np.vstack([PAPER_LIKE, ELBOW_FRICTION]))
    terms = kernel.model_terms_batch(random_states, p_free)
    assert terms.shape == (len(random_states), 4)
    # friction entries are ignored
    np.testing.assert_array_equal(kernel.model_terms_batch(random_states, p_fric), terms)
    rng = np.random.default_rng(3)
    for x, (Fa, Ga, Fu, Gu) in zip(random_states, terms, strict=True):
        tau = rng.uniform(-3, 3)
        ddqa, ddqu = kernel.accelerations(*x, tau, 0.0, p_free)
        assert ddqa == pytest.approx(Fa + Ga * tau, rel=1e-10, abs=1e-10)
        assert ddqu == pytest.approx(Fu + Gu * tau, rel=1e-10, abs=1e-10)


def test_input_gains(theta, random_states):
    th1, th2, th3, _, _ = theta
    p = kernel.model_vector(theta, np.zeros((2, 6)))
    terms = kernel.model_terms_batch(random_states, p)
    cu = np.cos(random_states[:, 1])
    xi = th1 * th2 - th3**2 * cu**2
    assert np.all(xi > 0)
    np.testing.assert_allclose(terms[:, 1], th2 / xi, rtol=1e-13)
    np.testing.assert_allclose(terms[:, 3], -(th2 + th3 * cu) / xi, rtol=1e-12, atol=1e-15)
    assert np.all(terms[:, 1] > 0)


def test_eq4_expanded(theta, random_states):
    """(4a) with its misprint corrected (th2 th4 cos qa), and (4b), expanded from M^-1 (u - C dq - G)."""
    th1, th2, th3, th4, th5 = theta
    p = kernel.model_vector(theta, np.zeros((2, 6)))
    rng = np.random.default_rng(4)
    for qa, qu, dqa, dqu in random_states:
        tau = rng.uniform(-3, 3)
        su, cu, ca, c12 = math.sin(qu), math.cos(qu), math.cos(qa), math.cos(qa + qu)
        xi = th1 * th2 - th3**2 * cu**2
        ddqa = (th2 * th3 * su * (dqa + dqu) ** 2 + th3**2 * cu * su * dqa**2 + th3 * th5 * cu * c12
                - th2 * th4 * ca + th2 * tau) / xi
        ddqu = (-th3 * (th2 + th3 * cu) * su * (dqa + dqu) ** 2 - (th1 + th3 * cu) * th3 * su * dqa**2
                + (th2 + th3 * cu) * th4 * ca - (th1 + th3 * cu) * th5 * c12 - (th2 + th3 * cu) * tau) / xi
        got = kernel.accelerations(qa, qu, dqa, dqu, tau, 0.0, p)
        assert got[0] == pytest.approx(ddqa, rel=1e-10, abs=1e-10)
        assert got[1] == pytest.approx(ddqu, rel=1e-10, abs=1e-10)
        # the paper's misprint (th1 th2 cos qa) is not what the dynamics say
        misprint = ddqa + (th2 * th4 - th1 * th2) * ca / xi
        if abs(ca) > 0.1:
            assert got[0] != pytest.approx(misprint, rel=1e-6, abs=1e-6)


def test_matched_disturbance(theta, random_states):
    """Section II-C: friction on the actuated joint adds Omega_a = -th2 fa / Xi and
    Omega_u = (th2 + th3 cos qu) fa / Xi = (Gu / Ga) Omega_a."""
    th1, th2, th3, _, _ = theta
    p_free = kernel.model_vector(theta, np.zeros((2, 6)))
    p_fric = kernel.model_vector(theta, np.vstack([PAPER_LIKE, np.zeros(6)]))
    terms = kernel.model_terms_batch(random_states, p_free)
    for x, (_, Ga, _, Gu) in zip(random_states, terms, strict=True):
        cu = math.cos(x[1])
        xi = th1 * th2 - th3**2 * cu**2
        fa = float(friction_torque(x[2], PAPER_LIKE))
        free = np.array(kernel.accelerations(*x, 0.2, 0.0, p_free))
        fric = np.array(kernel.accelerations(*x, 0.2, 0.0, p_fric))
        omega_a, omega_u = fric - free
        assert omega_a == pytest.approx(-th2 * fa / xi, rel=1e-8, abs=1e-10)
        assert omega_u == pytest.approx((th2 + th3 * cu) * fa / xi, rel=1e-8, abs=1e-10)
        assert omega_u == pytest.approx(Gu / Ga * omega_a, rel=1e-8, abs=1e-10)


# --- integrate ---------------------------------------------------------------------------------


def test_rk4_is_fourth_order(p_free):
    """Halving the step divides the error of a smooth (frictionless) trajectory by about 16."""
    x0 = (-PI / 2 + 1.0, 0.3, 2.0, -1.0)
    ref = trajectory(x0, p_free, 1, 1e-5, 20000, ua=0.2)[-1]
    errs = [np.abs(trajectory(x0, p_free, 1, 0.2 / n, n, ua=0.2)[-1] - ref).max() for n in (40, 80)]
    assert 12 < errs[0] / errs[1] < 20


def test_velocity_limit_leaves_state_unchanged(p_free):
    x0 = np.array([0.0, 0.0, 0.0, 0.0])  # horizontal: falls and speeds up
    x = x0.copy()
    assert kernel.integrate(x, 0.0, 0.0, p_free, 1e-3, 200, 1.0) == kernel.STATUS_VELOCITY_LIMIT
    assert x.tobytes() == x0.tobytes()
    # the same call with a loose limit moves and exceeds 1 rad/s, so the limit was the reason
    assert kernel.integrate(x, 0.0, 0.0, p_free, 1e-3, 200, 1e6) == kernel.STATUS_OK
    assert np.abs(x[2:]).max() > 1.0
    # on the unactuated joint too
    x = np.array([PI / 2, 0.0, 0.0, 5.0])
    before = x.copy()
    assert kernel.integrate(x, 0.0, 0.0, p_free, 1e-3, 1, 4.0) == kernel.STATUS_VELOCITY_LIMIT
    assert x.tobytes() == before.tobytes()


@pytest.mark.parametrize("index", [0, 1, 2, 3, 4, 5, 16])
def test_nan_in_model_is_nonfinite(p_paper, index):
    p = p_paper.copy()
    p[index] = np.nan
    x0 = np.array([-PI / 2 + 0.2, 0.1, 0.5, -0.5])
    x = x0.copy()
    assert kernel.integrate(x, 0.1, 0.0, p, 1e-3, 10, 1e6) == kernel.STATUS_NONFINITE
    assert x.tobytes() == x0.tobytes()


def test_nonfinite_inputs(p_paper):
    x0 = np.array([-PI / 2 + 0.2, 0.1, 0.5, -0.5])
    for ua, uu in [(np.inf, 0.0), (0.0, np.nan)]:
        x = x0.copy()
        assert kernel.integrate(x, ua, uu, p_paper, 1e-3, 10, 1e6) == kernel.STATUS_NONFINITE
        assert x.tobytes() == x0.tobytes()
    x = x0.copy()
    x[1] = np.nan
    before = x.tobytes()
    assert kernel.integrate(x, 0.0, 0.0, p_paper, 1e-3, 10, 1e6) == kernel.STATUS_NONFINITE
    assert x.tobytes() == before


def test_integrate_batch_bit_identical(theta_eom):
    rng = np.random.default_rng(5)
    n = 64
    x = np.ascontiguousarray(rng.uniform([-4, -4, -5, -5], [4, 4, 5, 5], size=(n, 4)))
    friction = rng.uniform(0, 1, size=(n, 2, 6)) * np.array([0.05, 300, 30, 0.05, 300, 0.01])
    p = np.stack([kernel.model_vector(theta_eom, f) for f in friction])
    p[3, 0] = np.nan  # one row goes non-finite
    ua = rng.uniform(-1, 1, n)
    uu = rng.uniform(-0.1, 0.1, n)
    h = rng.choice([1e-3, 5e-4, 2e-4], n)
    n_sub = rng.integers(1, 20, n)
    v_max = 20.0
    x[5, 2] = 25.0  # one row over the limit
    expected_x = x.copy()
    expected_status = np.empty(n, dtype=np.int64)
    for i in range(n):
        row = expected_x[i].copy()
        expected_status[i] = kernel.integrate(row, ua[i], uu[i], p[i], h[i], n_sub[i], v_max)
        expected_x[i] = row
    status = np.full(n, -1, dtype=np.int64)
    kernel.integrate_batch(x, ua, uu, p, h, n_sub, v_max, status)
    assert x.tobytes() == expected_x.tobytes()
    np.testing.assert_array_equal(status, expected_status)
    assert status[3] == kernel.STATUS_NONFINITE and status[5] == kernel.STATUS_VELOCITY_LIMIT
    assert np.sum(status == kernel.STATUS_OK) >= n - 4


# --- stiffness --------------------------------------------------------------------------------

T_STIFF = 3.0
DT_CONTROL = 0.01
TAU_STIFF = 0.3


def _stiff_p(theta, scale) -> np.ndarray:
    return kernel.model_vector(theta, np.vstack([scale * np.array(PAPER_LIKE), np.zeros(6)]))


@pytest.fixture(scope="module", params=[1.0, 2.0], ids=["paper_like", "paper_like_x2"])
def radau_reference(request):
    """(scale, p, times, Radau solution) from hanging with a constant 0.3 N m."""
    p = _stiff_p(PRESETS["eom2015"].theta, request.param)
    times = np.arange(0.0, T_STIFF + 1e-12, DT_CONTROL)
    sol = solve_ivp(lambda t, y: kernel.rhs(y, TAU_STIFF, 0.0, p), (0.0, T_STIFF), np.array(HANGING),
                    method="Radau", rtol=1e-10, atol=1e-12, t_eval=times)
    assert sol.success
    return request.param, p, times, sol.y.T


def _angle_error(p, times, ref, n_substeps) -> float:
    states = trajectory(HANGING, p, len(times) - 1, DT_CONTROL / n_substeps, n_substeps, ua=TAU_STIFF)
    return float(np.abs(states[:, :2] - ref[:, :2]).max())


def test_substeps_track_stiff_friction(radau_reference):
    scale, p, times, ref = radau_reference
    # the trajectory goes through low speeds where the friction is stiff
    assert np.abs(ref[:, 2]).min() < 1e-2 and np.ptp(ref[:, 0]) > 0.1
    n = kernel.substeps_for(p, DT_CONTROL, 1e-3)
    err_sub = _angle_error(p, times, ref, n)
    err_plain = _angle_error(p, times, ref, 10)
    if scale == 2.0:
        assert n > 10  # the stiffness asks for more than the 1 ms of sim_dt
        assert err_sub < 5e-4
        assert err_plain > 3 * err_sub
    else:
        assert err_plain < 2e-4
        assert err_sub <= err_plain


def test_substeps_for_values(p_free, p_paper):
    assert kernel.substeps_for(p_free, 0.01, 0.001) == 10
    assert kernel.substeps_for(p_free, 0.002, 0.002) == 1
    assert kernel.substeps_for(p_free, 0.01, 0.003) == 4
    n = kernel.substeps_for(p_paper, 0.01, 0.001)
    assert n == 10  # h lambda ~ 1.67 at 1 ms
    lam = kernel.stiffness_bound(p_paper)
    assert 1.0 < 1e-3 * lam < 2.0


@settings(max_examples=100, deadline=None)
@given(coefficient_sets(), coefficient_sets(), st.floats(0.001, 0.05), st.floats(1e-4, 0.01),
       st.floats(0.5, 2.78))
def test_substeps_for_respects_bound(ca, cu, control_dt, sim_dt, max_h_lambda):
    p = kernel.model_vector(PRESETS["eom2015"].theta, np.vstack([ca, cu]))
    n = kernel.substeps_for(p, control_dt, sim_dt, max_h_lambda)
    assert isinstance(n, int) and n >= 1
    assert control_dt / n <= sim_dt * (1 + 1e-6)
    assert control_dt / n * kernel.stiffness_bound(p) <= max_h_lambda * (1 + 1e-8)


@settings(max_examples=200, deadline=None)
@given(coefficient_sets(), coefficient_sets(), st.floats(-10.0, 10.0),
       st.sampled_from(["eom2015", "dfki_c1"]))
def test_stiffness_bound_bounds_friction_eigenvalues(ca, cu, qu, preset):
    theta = PRESETS[preset].theta
    p = kernel.model_vector(theta, np.vstack([ca, cu]))
    jac = np.linalg.solve(mass_matrix(theta, qu), np.diag([friction_slope_at_zero(ca), friction_slope_at_zero(cu)]))
    lam = np.abs(np.linalg.eigvals(jac)).max()
    bound = kernel.stiffness_bound(p)
    assert lam <= bound * (1 + 1e-9) + 1e-12


def test_friction_jacobian_matches_stiffness_model(p_both, theta_eom):
    """The matrix in the stiffness test is the kernel's d ddq / d dq at zero speed minus the
    frictionless part, and the bound is attained at qu = 0 (pure viscous friction)."""
    p_free = kernel.model_vector(theta_eom, np.zeros((2, 6)))
    for qu in (0.0, 0.7, 2.5):
        x = np.array([0.3, qu, 0.0, 0.0])
        jf, _ = numerical_jacobian(p_both, x, eps=1e-7)
        j0, _ = numerical_jacobian(p_free, x, eps=1e-7)
        fric = -(jf - j0)[2:, 2:]
        slopes = np.diag([friction_slope_at_zero(PAPER_LIKE), friction_slope_at_zero(ELBOW_FRICTION)])
        expected = np.linalg.solve(mass_matrix(theta_eom, qu), slopes)
        np.testing.assert_allclose(fric, expected, rtol=1e-5, atol=1e-3)
    viscous = kernel.model_vector(theta_eom, np.array([[0, 0, 0, 0, 0, 0.01], [0, 0, 0, 0, 0, 0.002]]))
    jac = np.linalg.solve(mass_matrix(theta_eom, 0.0), np.diag([0.01, 0.002]))
    assert kernel.stiffness_bound(viscous) == pytest.approx(np.trace(jac), rel=1e-12)


def test_params_theta_positive_definite_mass(theta):
    """Sanity for everything above: M(q) is positive definite for all qu."""
    for qu in np.linspace(-PI, PI, 13):
        assert np.all(np.linalg.eigvalsh(mass_matrix(theta, qu)) > 0)
    assert isinstance(PRESETS["eom2015"], PendubotParams)


# --- the kernel's own elementary functions and the vectorised batch -------------------------------


def _ulps(ours: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(ours - ref) / np.spacing(np.maximum(np.abs(ref), np.finfo(float).tiny))))


@pytest.mark.parametrize("scale", [1e-8, 1e-3, 0.5, 3.0, 50.0, 1e4])
def test_sincos_within_two_ulp_of_libm(scale):
    x = np.random.default_rng(11).uniform(-scale, scale, 4000)
    s, c = np.array([kernel.sincos(v) for v in x]).T
    # libm is within 1 ulp of the true value and ours within 1 ulp: together at most 2
    assert _ulps(s, np.sin(x)) <= 2.0
    assert _ulps(c, np.cos(x)) <= 2.0


@pytest.mark.parametrize("scale", [1e-8, 1e-3, 0.3, 2.0, 10.0, 25.0])
def test_tanh_within_three_ulp_of_libm_and_odd(scale):
    x = np.random.default_rng(12).uniform(-scale, scale, 4000)
    t = np.array([kernel.tanh(v) for v in x])
    assert _ulps(t, np.tanh(x)) <= 3.0
    assert all(kernel.tanh(-v) == -kernel.tanh(v) for v in x[:200])


def test_tanh_exact_points():
    assert kernel.tanh(0.0) == 0.0
    for v in (20.0, 20.5, 40.0, 1e3, 1e300, math.inf):
        assert kernel.tanh(v) == 1.0 and kernel.tanh(-v) == -1.0
    assert math.isnan(kernel.tanh(math.nan))


def test_sincos_quadrants():
    for k in range(-8, 9):
        s, c = kernel.sincos(k * PI / 2)
        assert abs(s - round(math.sin(k * PI / 2))) < 1e-15 and abs(c - round(math.cos(k * PI / 2))) < 1e-15


@pytest.mark.parametrize("elbow", [False, True])
@pytest.mark.parametrize("share", [False, True])
def test_integrate_batch_flags_bit_identical(theta_eom, elbow, share):
    """Every specialised batch loop (no elbow friction, g5 == g2) gives each row exactly the
    scalar integrate's numbers, over more rows than one SIMD width and with a remainder."""
    rng = np.random.default_rng(13)
    n = 77
    x = np.ascontiguousarray(rng.uniform([-4, -4, -8, -8], [4, 4, 8, 8], size=(n, 4)))
    x[:20, 2:] *= 1e-3  # near rest, where the friction's tanh is not saturated
    f = np.tile(np.array(PAPER_LIKE), (n, 2, 1)) * rng.uniform(0.5, 2.0, (n, 2, 6))
    if share:
        f[:, :, 4] = f[:, :, 1]
    if not elbow:
        f[:, 1] = 0.0
    p = np.stack([kernel.model_vector(theta_eom, fi) for fi in f])
    ua, uu = rng.uniform(-5, 5, n), rng.uniform(-0.1, 0.1, n)
    h, n_sub = np.full(n, 1e-3), rng.integers(5, 15, n)
    _assert_batches_match_scalar(x, ua, uu, p, h, n_sub)


# --- rotor inertia 0 changes nothing: numbers of the code before the rotor terms -------------------


def test_rotor_zero_reproduces_the_old_code():
    """Kernel, batch loops, single and batched env (with realism options) and the nominal model
    give the numbers recorded before rotor inertia existed (tests/golden_rotor_zero.py): within
    the tolerances of tests/golden_numbers.py (recorded on another machine, whose NumPy and LAPACK
    kernels round differently in the last bits), and the serial and threaded batch loops the same
    numbers bit for bit within this run."""
    import golden_numbers
    import golden_rotor_zero as golden

    values = golden.outputs()
    np.testing.assert_array_equal(values["batch_serial"][0], values["batch_parallel"][0])
    values.update({f"lapack/{k}": v for k, v in golden.lapack_outputs().items()})
    stored = golden_numbers.read(golden.NUMBERS)
    assert sorted(values) == sorted(stored)
    assert golden_numbers.mismatches(values, stored) == []


def test_the_golden_tolerances_catch_a_millionth_of_a_physical_change():
    """The tolerances are far below any change of the physics: a shoulder inertia 1e-6 larger,
    a Coulomb level 1e-6 larger, or one substep fewer moves the recorded kernel run beyond them;
    a rounding-sized change (1e-15) does not."""
    import golden_numbers
    import golden_rotor_zero as golden

    stored = {"kernel_eom_shoulder": golden_numbers.read(golden.NUMBERS)["kernel_eom_shoulder"]}
    eom = PRESETS["eom2015"].theta
    shoulder = np.vstack([PAPER_LIKE, np.zeros(6)])
    run = golden._kernel_run(eom, shoulder, 1500, 1e-3, 10)
    assert golden_numbers.mismatches({"kernel_eom_shoulder": [run]}, stored) == []
    for name, out in (
            ("inertia", golden._kernel_run(eom * np.array([1 + 1e-6, 1, 1, 1, 1]), shoulder, 1500, 1e-3, 10)),
            ("coulomb", golden._kernel_run(eom, shoulder * np.array([1, 1, 1, 1 + 1e-6, 1, 1]), 1500, 1e-3, 10)),
            ("substeps", golden._kernel_run(eom, shoulder, 1500, 1e-3 * 10 / 9, 9))):
        assert golden_numbers.mismatches({"kernel_eom_shoulder": [out]}, stored), name
    nudged = run * (1 + 1e-15)
    assert golden_numbers.mismatches({"kernel_eom_shoulder": [nudged]}, stored) == []


# --- motor rotors: constant additions to the mass matrix -------------------------------------------

ROTOR = np.array([2.4e-3, -4e-4, 2.3e-3])  # about DFKI's C.1 (Ir 6.3e-5, gear ratio 6, both joints)


def rotor_mass_matrix(theta, rotor, qu) -> np.ndarray:
    return mass_matrix(theta, qu) + np.array([[rotor[0], rotor[1]], [rotor[1], rotor[2]]])


@pytest.fixture
def p_rotor(theta) -> np.ndarray:
    return kernel.model_vector(theta, np.vstack([PAPER_LIKE, ELBOW_FRICTION]), 3 * ROTOR)


def test_rotor_accelerations_solve_the_mass_matrix_with_rotors(theta, p_rotor):
    rng = np.random.default_rng(30)
    friction = p_rotor[5:17].reshape(2, 6)
    for _ in range(200):
        x = rng.uniform([-4, -4, -20, -20], [4, 4, 20, 20])
        ua, uu = rng.uniform(-2, 2, size=2)
        without = reference_accelerations(x, ua, uu, theta, *friction)
        # M_rotor ddq = M ddq_without: the right-hand side is the rotor-free model's
        expected = np.linalg.solve(rotor_mass_matrix(theta, 3 * ROTOR, x[1]), mass_matrix(theta, x[1]) @ without)
        got = np.array(kernel.accelerations(*x, ua, uu, p_rotor))
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10)
        # and the rotors matter at this size
        assert np.abs(got - without).max() > 1e-4 * np.abs(without).max()


def test_rotor_energy_formula_and_conservation(theta):
    p = kernel.model_vector(theta, np.zeros((2, 6)), 3 * ROTOR)
    x = np.random.default_rng(31).uniform(-5, 5, size=(30, 4))
    for row, e in zip(x, kernel.energy_batch(x, p), strict=True):
        dq = row[2:]
        expected = 0.5 * dq @ rotor_mass_matrix(theta, 3 * ROTOR, row[1]) @ dq + theta[3] * math.sin(row[0]) \
            + theta[4] * math.sin(row[0] + row[1])
        assert e == pytest.approx(expected, rel=1e-12, abs=1e-12)
    states = trajectory((-PI / 2 + 1.0, 0.5, 0.0, 0.0), p, n_calls=1000, h=1e-3, n_substeps=5)
    assert _relative_drift(states, p) < 1e-6
    # the energy without the rotors' kinetic energy is not conserved along the same motion
    p0 = p.copy()
    p0[17:20] = 0.0
    assert _relative_drift(states, p0) > 1e-4


def test_rotor_energy_rate_is_power_minus_friction(p_rotor):
    h = 1e-5
    states = trajectory((0.3, -0.4, 1.5, -2.0), p_rotor, n_calls=5000, h=h, n_substeps=1, ua=0.4, uu=0.05)
    E = kernel.energy_batch(states, p_rotor)
    rate = (E[2:] - E[:-2]) / (2 * h)
    x = states[1:-1]
    power = x[:, 2] * 0.4 + x[:, 3] * 0.05 - x[:, 2] * friction_torque(x[:, 2], PAPER_LIKE) \
        - x[:, 3] * friction_torque(x[:, 3], ELBOW_FRICTION)
    assert np.abs(rate - power).max() < 1e-5


def test_rotor_model_terms_and_stiffness_bound(theta, p_rotor, random_states):
    terms = kernel.model_terms_batch(random_states, p_rotor)
    rng = np.random.default_rng(32)
    p_free = p_rotor.copy()
    p_free[5:17] = 0.0
    for x, (Fa, Ga, Fu, Gu) in zip(random_states[:50], terms[:50], strict=True):
        tau = rng.uniform(-3, 3)
        ddqa, ddqu = kernel.accelerations(*x, tau, 0.0, p_free)
        assert ddqa == pytest.approx(Fa + Ga * tau, rel=1e-10, abs=1e-10)
        assert ddqu == pytest.approx(Fu + Gu * tau, rel=1e-10, abs=1e-10)
        minv = np.linalg.inv(rotor_mass_matrix(theta, 3 * ROTOR, x[1]))
        assert Ga == pytest.approx(minv[0, 0], rel=1e-12) and Gu == pytest.approx(minv[1, 0], rel=1e-12)
    # the bound holds for every qu, with the rotors' coupling of either sign
    for sign in (1.0, -1.0):
        rotor = 3 * ROTOR * np.array([1.0, sign, 1.0])
        p = kernel.model_vector(theta, np.vstack([PAPER_LIKE, ELBOW_FRICTION]), rotor)
        slopes = np.diag([friction_slope_at_zero(PAPER_LIKE), friction_slope_at_zero(ELBOW_FRICTION)])
        worst = max(np.linalg.eigvals(np.linalg.solve(rotor_mass_matrix(theta, rotor, qu), slopes)).real.max()
                    for qu in np.linspace(-PI, PI, 73))
        assert worst <= kernel.stiffness_bound(p) <= 1.2 * worst


def test_rotor_batch_bit_identical_to_scalar(theta_eom):
    """Rows with and without rotors, with and without elbow friction, in one batch."""
    rng = np.random.default_rng(33)
    n = 45
    x = np.ascontiguousarray(rng.uniform([-3, -3, -5, -5], [3, 3, 5, 5], size=(n, 4)))
    f = np.tile(np.array(PAPER_LIKE), (n, 2, 1)) * rng.uniform(0.5, 2.0, (n, 2, 6))
    f[::2, 1] = 0.0
    p = np.stack([kernel.model_vector(theta_eom, fi, ROTOR * rng.uniform(0, 2) * (i % 3 > 0))
                  for i, fi in enumerate(f)])
    ua, uu = rng.uniform(-3, 3, n), rng.uniform(-0.2, 0.2, n)
    h, n_sub = np.full(n, 1e-3), rng.integers(3, 12, n)
    _assert_batches_match_scalar(x, ua, uu, p, h, n_sub)


def test_rotor_terms_enter_only_through_the_rotor_entries(theta_eom):
    """Packing: the rotor entries are p[17:20], the Coulomb form p[20]; omitted, the rotors are zeros
    and the form is eq. (7)'s tanh."""
    p = kernel.model_vector(theta_eom, np.zeros((2, 6)), ROTOR)
    np.testing.assert_array_equal(p[17:20], ROTOR)
    assert kernel.NP == 21 and np.all(kernel.model_vector(theta_eom, np.zeros((2, 6)))[17:] == 0.0)


def test_inverse_dynamics_inverts_the_accelerations(theta):
    rng = np.random.default_rng(34)
    p = kernel.model_vector(theta, np.vstack([PAPER_LIKE, ELBOW_FRICTION]), ROTOR)
    x = rng.uniform([-4, -4, -10, -10], [4, 4, 10, 10], (100, 4))
    u = rng.uniform(-3, 3, (100, 2))
    ddq = np.array([kernel.accelerations(*xi, *ui, p) for xi, ui in zip(x, u, strict=True)])
    np.testing.assert_allclose(kernel.inverse_dynamics_batch(x, ddq, p), u, rtol=1e-9, atol=1e-11)


def _assert_batches_match_scalar(x, ua, uu, p, h, n_sub):
    """Both batch loops give, bit for bit, what kernel.integrate gives row by row, all rows OK."""
    expected = x.copy()
    for i in range(len(x)):
        kernel.integrate(expected[i], ua[i], uu[i], p[i], h[i], n_sub[i], 1e3)
    for fn in (kernel.integrate_batch, kernel.integrate_batch_parallel):
        got, status = x.copy(), np.empty(len(x), dtype=np.int64)
        fn(got, ua, uu, p, h, n_sub, 1e3, status)
        assert got.tobytes() == expected.tobytes()
        assert (status == kernel.STATUS_OK).all()
