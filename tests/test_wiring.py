"""python-control conventions of the loops (issue 21, points 1, 3, 5, 6).

- the linear PD is a ``StateSpace`` gain, so the PD-only linear loop is a ``StateSpace`` whose
  poles are those of A − BK built by hand from the link's M, D, K;
- ``link.linear(outputs="states")`` feeds ``control.create_statefbk_iosystem``, whose loop has
  the poles of :func:`flexctl.lqr_loop` and of A − BK by hand;
- any python-control system on ``theta_error`` can be the PD (or the vibration controller);
- ``loop.connection_table()`` names the blocks, warns of nothing and agrees with the
  connections python-control itself prints (``print(loop)``).
"""

import math
import re
import warnings

import control as ct
import numpy as np
import pytest

from flexctl import (
    TABLE1,
    FlexibleLink,
    augmented_pd,
    fuzzy_loop,
    hybrid_loop,
    lqr_gain,
    lqr_loop,
    paper_link,
    pi_smc,
    sampled_hybrid_loop,
    simulate,
)
from flexctl.controllers.hybrid import augmented_pd_torque

KP = KD = 5.0
LINKS = {"table1-1": lambda: FlexibleLink(TABLE1, 1), "table1-2": lambda: FlexibleLink(TABLE1, 2),
         "paper": paper_link}


def _hand_ab(link):
    """A, B of the linear link over x = (θ, δ, θ̇, δ̇), from its M, D, K (not from .linear())."""
    M, D, K = link.mass_matrix(), link.damping_matrix(), link.stiffness_matrix()
    nq = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((nq, nq)), np.eye(nq)], [-Minv @ K, -Minv @ D]])
    B = np.concatenate([np.zeros(nq), Minv[:, 0]])[:, None]
    return A, B


def _same_roots(got, expected, rtol=1e-9):
    """Every expected root has a computed one within rtol·|root|, and the counts agree."""
    got, expected = np.asarray(got, complex), np.asarray(expected, complex)
    assert got.size == expected.size, (got, expected)
    left = list(got)
    for r in expected:
        k = int(np.argmin([abs(g - r) for g in left]))
        assert abs(left[k] - r) <= rtol * max(abs(r), 1.0), (r, left[k], got)
        left.pop(k)


def _m00(link):
    return float(link.mass_matrix()[0, 0])


# ================================================================ point 1: linear PD
class TestLinearPd:
    def test_linear_pd_is_a_statespace_gain_by_hand(self):
        link = FlexibleLink(TABLE1, 1)
        pd = augmented_pd(link, kp=3.0, kd=7.0, nonlinear=False)
        assert isinstance(pd, ct.StateSpace) and pd.nstates == 0
        assert pd.input_labels == ["theta_ref", "theta", "theta_dot"] and pd.output_labels == ["u_r"]
        assert pd.name == "pd" and pd.dt == 0
        m = _m00(link)
        np.testing.assert_allclose(pd.D, [[3 * m, -3 * m, -7 * m]], rtol=1e-15)
        assert (pd.spec.kp, pd.spec.kd, pd.spec.nonlinear) == (3.0, 7.0, False)
        refd = augmented_pd(link, kp=3.0, kd=7.0, nonlinear=False, reference_derivatives=True)
        assert refd.input_labels == ["theta_ref", "theta_ref_dot", "theta_ref_ddot", "theta",
                                     "theta_dot"]
        np.testing.assert_allclose(refd.D, [[3 * m, 7 * m, m, -3 * m, -7 * m]], rtol=1e-15)
        # the nonlinear PD stays a NonlinearIOSystem (M_r(δ) and the Coriolis term)
        assert not isinstance(augmented_pd(link), ct.StateSpace)

    @pytest.mark.parametrize("name", list(LINKS))
    def test_pd_only_linear_loop_poles_are_a_minus_bk_by_hand(self, name):
        link = LINKS[name]()
        loop = hybrid_loop(link, smc=None, plant="linear")
        assert isinstance(loop, ct.StateSpace)
        A, B = _hand_ab(link)
        nq = link.n_modes + 1
        K = np.zeros((1, 2 * nq))
        K[0, 0], K[0, nq] = _m00(link) * KP, _m00(link) * KD     # u_r = M_θθ(0)(K_P e − K_D θ̇)
        _same_roots(ct.poles(loop), np.linalg.eigvals(A - B @ K))

    def test_rigid_limit_poles(self):
        # EI → ∞: the flexible mode leaves, the rigid poles are the roots of s² + 5s + 5
        loop = hybrid_loop(FlexibleLink(TABLE1.replace(EI=1e7), 1), smc=None, plant="linear")
        slow = sorted(ct.poles(loop), key=abs)[:2]
        np.testing.assert_allclose(np.sort(np.real(slow)), [(-5 - math.sqrt(5)) / 2,
                                                            (-5 + math.sqrt(5)) / 2], rtol=1e-4)
        assert np.all(np.abs(np.imag(slow)) < 1e-9)

    @pytest.mark.parametrize("smc", [None, "pi_smc"])
    def test_statespace_pd_loop_equals_the_law_as_an_nlsys(self, smc):
        # The former block: the law in an nlsys. Same right-hand side and outputs at random
        # states, and the same step response (tight tolerances: the solvers' own error).
        link = FlexibleLink(TABLE1, 2)
        m = _m00(link)
        law = ct.nlsys(None, lambda t, x, u, p: [augmented_pd_torque(u[0], u[1], u[2], KP, KD, m)],
                       inputs=["theta_ref", "theta", "theta_dot"], outputs=["u_r"], name="pd")

        def loop(pd):
            return hybrid_loop(link, pd=pd, smc=None if smc is None else pi_smc(link), plant="linear")

        new, old = loop(augmented_pd(link, nonlinear=False)), loop(law)
        rng = np.random.default_rng(1)
        for _ in range(20):
            x, u = rng.normal(size=new.nstates), rng.normal(size=1)
            np.testing.assert_allclose(new.dynamics(0.0, x, u), old.dynamics(0.0, x, u),
                                       rtol=1e-13, atol=1e-12)
            np.testing.assert_allclose(new.output(0.0, x, u), old.output(0.0, x, u),
                                       rtol=1e-13, atol=1e-13)
        one = FlexibleLink(TABLE1, 1)       # the step response on one mode (faster)
        m = _m00(one)
        law = ct.nlsys(None, lambda t, x, u, p: [augmented_pd_torque(u[0], u[1], u[2], KP, KD, m)],
                       inputs=["theta_ref", "theta", "theta_dot"], outputs=["u_r"], name="pd")
        sm = None if smc is None else pi_smc(one)
        # PD only: the new loop is a StateSpace (exact), the old one integrated tightly; with
        # the sliding mode both are nonlinear: the same RK4 steps (h = T_reset/4, no step choices)
        kw = dict(rtol=1e-10, atol=1e-12) if smc is None else dict(solver="fixed-step", step=2.5e-4)
        tf = 2.0 if smc is None else 0.5
        a = simulate(hybrid_loop(one, pd=augmented_pd(one, nonlinear=False), smc=sm, plant="linear"),
                     tf=tf, **kw).outputs
        b = simulate(hybrid_loop(one, pd=law, smc=sm, plant="linear"), tf=tf, **kw).outputs
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=1e-8 if smc is None
                                   else 1e-11)

    def test_sampled_loop_takes_the_statespace_pd(self):
        link = FlexibleLink(TABLE1, 1)
        loop = sampled_hybrid_loop(link, plant="linear", smc=None)
        # a static StateSpace gain is sampled exactly (ZOH: the same gain), so the loop of the
        # sampled linear link and the gain is a discrete StateSpace
        assert loop.spec.substeps == {"pd": None}
        assert isinstance(loop, ct.StateSpace) and loop.dt == loop.spec.dt
        # the hold delays by about T/2: close to the continuous (exact, StateSpace) loop
        y = simulate(loop, tf=3.0, dt=1e-3).outputs["theta"]
        cont = simulate(hybrid_loop(link, smc=None, plant="linear"), tf=3.0, dt=1e-3)
        assert cont.solver["solver"] == "lti-exact"
        assert 0 < np.max(np.abs(y - cont.outputs["theta"])) < 5e-3


# ============================================================ point 3: state outputs
class TestStateOutputs:
    def test_state_outputs(self):
        link = FlexibleLink(TABLE1, 2)
        sig, st = link.linear(), link.linear(outputs="states")
        assert sig.output_labels == link.output_labels       # the default is unchanged
        assert st.output_labels == st.state_labels == link.state_labels
        np.testing.assert_array_equal(st.C, np.eye(6))
        np.testing.assert_array_equal(st.D, np.zeros((6, 1)))
        np.testing.assert_array_equal(st.A, sig.A)
        np.testing.assert_array_equal(st.B, sig.B)
        modal = link.linear(actuation="modal", outputs="states")
        assert modal.input_labels == ["tau", "f_delta_1", "f_delta_2"] and modal.noutputs == 6
        with pytest.raises(ValueError, match="outputs"):
            link.linear(outputs="state")

    @pytest.mark.parametrize("n, R", [(1, 0.01), (2, 0.01), (2, 1.0)])
    def test_create_statefbk_iosystem_gives_the_lqr_loop_poles(self, n, R):
        link = FlexibleLink(TABLE1, n)
        K = lqr_gain(link, R=R)
        with warnings.catch_warnings():
            warnings.simplefilter("error")     # e.g. "cannot verify system output is system state"
            ctrl, closed = ct.create_statefbk_iosystem(link.linear(outputs="states"), K)
        A, B = _hand_ab(link)
        hand = np.linalg.eigvals(A - B @ K)
        _same_roots(ct.poles(closed), hand, rtol=1e-8)
        _same_roots(ct.poles(lqr_loop(link, R=R, plant="linear")), hand, rtol=1e-8)
        # the controller reads the link's states by name
        assert ctrl.input_labels[-2 * (n + 1):] == link.state_labels


# ============================================================ point 5: foreign PD
def _gain_pd(link, name="mypd"):
    """u_r = M_θθ(0)(K_P e − K_D θ̇) on theta_error: the built-in linear PD, as a ct.ss gain."""
    m = _m00(link)
    return ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[m * KP, -m * KD]],
                 inputs=["theta_error", "theta_dot"], outputs="u_r", name=name)


def _tf_pd(link):
    """The same law as a (static, two-input) control.tf."""
    m = _m00(link)
    return ct.tf([[[m * KP], [-m * KD]]], [[[1.0], [1.0]]], inputs=["theta_error", "theta_dot"],
                 outputs="u_r", name="tfpd")


class TestForeignPd:
    @pytest.mark.parametrize("make", [_gain_pd, _tf_pd], ids=["ss", "tf"])
    def test_pd_on_theta_error_equals_the_builtin_linear_pd(self, make):
        link = FlexibleLink(TABLE1, 1)
        builtin = augmented_pd(link, nonlinear=False)
        # linear plant, PD only: both StateSpace loops, same poles and step
        a = hybrid_loop(link, pd=make(link), smc=None, plant="linear")
        b = hybrid_loop(link, pd=builtin, smc=None, plant="linear")
        assert isinstance(a, ct.StateSpace) and a.input_labels == ["theta_ref"]
        _same_roots(ct.poles(a), ct.poles(b), rtol=1e-10)
        np.testing.assert_allclose(np.asarray(simulate(a, tf=3.0).outputs),
                                   np.asarray(simulate(b, tf=3.0).outputs), rtol=0, atol=1e-9)
        # nonlinear plant with the sliding mode: same adaptive simulation
        a = hybrid_loop(link, pd=make(link), smc=pi_smc(link))
        b = hybrid_loop(link, pd=builtin, smc=pi_smc(link))
        np.testing.assert_allclose(np.asarray(simulate(a, tf=3.0).outputs),
                                   np.asarray(simulate(b, tf=3.0).outputs), rtol=0, atol=1e-8)

    def test_filtered_tf_pd_poles_equal_control_feedback(self):
        # u_r = M(K_D s + K_P)/(τ_f s + 1) e: the loop's poles are those of python-control's
        # feedback(C·P) with P = τ → θ of the linear link (all its states kept)
        link = FlexibleLink(TABLE1, 1)
        m, tau_f = _m00(link), 0.01
        pd = ct.tf([m * KD, m * KP], [tau_f, 1.0], inputs="theta_error", outputs="u_r", name="mypd")
        loop = hybrid_loop(link, pd=pd, smc=None, plant="linear")
        assert isinstance(loop, ct.StateSpace) and loop.nstates == 2 * (link.n_modes + 1) + 1
        P = link.linear()[0, 0]
        _same_roots(ct.poles(loop), ct.poles(ct.feedback(ct.ss(ct.tf([m * KD, m * KP], [tau_f, 1.0]))
                                                          * P, 1)), rtol=1e-8)

    def test_vibration_controller_on_theta_error(self):
        # smc = g·e adds to the PD's K_P: τ = M(K_P e − K_D θ̇) + g e = M((K_P + g/M) e − K_D θ̇)
        link = FlexibleLink(TABLE1, 1)
        g = 2.0
        smc = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[g]],
                    inputs="theta_error", outputs="u_f", name="extra")
        a = hybrid_loop(link, smc=smc, plant="linear")
        b = hybrid_loop(link, pd=augmented_pd(link, kp=KP + g / _m00(link), nonlinear=False),
                        smc=None, plant="linear")
        assert isinstance(a, ct.StateSpace)
        _same_roots(ct.poles(a), ct.poles(b), rtol=1e-10)

    def test_sampled_loop_with_a_foreign_pd(self):
        link = FlexibleLink(TABLE1, 1)
        a = simulate(sampled_hybrid_loop(link, pd=_gain_pd(link), plant="linear", smc=None), tf=2.0)
        b = simulate(sampled_hybrid_loop(link, plant="linear", smc=None), tf=2.0)
        np.testing.assert_allclose(np.asarray(a.outputs), np.asarray(b.outputs), rtol=0, atol=1e-12)

    def test_sampled_filtered_pd_is_the_zoh_of_both_blocks(self):
        # Truth: python-control's c2d (ZOH) of the link and of the filter, closed by hand.
        link = FlexibleLink(TABLE1, 1)
        m, tau_f, dt = _m00(link), 0.02, 1e-3
        C = ct.tf([m * KD, m * KP], [tau_f, 1.0], inputs="theta_error", outputs="u_r", name="mypd")
        loop = sampled_hybrid_loop(link, pd=C, smc=None, plant="linear", dt=dt)
        assert loop.spec.substeps == {"mypd": None}
        y = simulate(loop, tf=1.0).outputs["theta"]
        Pd = ct.c2d(link.linear(name="P")[0, 0], dt, "zoh")
        Cd = ct.c2d(ct.ss(ct.tf([m * KD, m * KP], [tau_f, 1.0])), dt, "zoh")
        closed = ct.feedback(Cd * Pd, 1)
        t = np.arange(0, 1.0 + dt / 2, dt)
        np.testing.assert_allclose(y, ct.forced_response(closed, t, np.ones_like(t)).outputs,
                                   rtol=0, atol=1e-10)

    def test_bad_foreign_blocks(self):
        link = FlexibleLink(TABLE1, 1)
        with pytest.raises(ValueError, match="error_sum"):
            hybrid_loop(link, pd=_gain_pd(link, name="error_sum"))
        with pytest.raises(ValueError, match="theta_error"):      # listed as available
            hybrid_loop(link, pd=ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]],
                                       inputs="e", outputs="u_r", name="p"))


# ====================================================== point 6: connection tables
def _loops():
    link, link2 = FlexibleLink(TABLE1, 1), FlexibleLink(TABLE1, 2)
    return {
        "hybrid": (hybrid_loop(link2), ["link", "pd", "smc", "error_sum"]),
        "hybrid modal": (hybrid_loop(link, actuation="modal"), ["link", "pd", "smc", "error_sum"]),
        "PD only": (hybrid_loop(link, smc=None), ["link", "pd", "no_smc", "error_sum"]),
        "PD only linear": (hybrid_loop(link, smc=None, plant="linear"),
                           ["link", "pd", "no_smc", "error_sum"]),
        "foreign PD": (hybrid_loop(link, pd=_gain_pd(link), smc=None, plant="linear"),
                       ["link", "mypd", "no_smc", "error_sum"]),
        "sampled hybrid": (sampled_hybrid_loop(link), ["link", "pd", "smc", "error_sum"]),
        "fuzzy": (fuzzy_loop(link), ["link", "hub", "vib", "error_sum"]),
        "fuzzy hub only": (fuzzy_loop(link, vib=None), ["link", "hub", "error_sum"]),
        "lqr": (lqr_loop(link, R=0.01), ["link", "lqr_ctrl", "error_sum"]),
        "lqr linear": (lqr_loop(link, R=0.01, plant="linear"), ["link", "lqr_ctrl", "error_sum"]),
    }


LOOPS = _loops()


def _edges_from_print(loop):
    """{(source, destination, sign)} from python-control's own ``print(loop)``."""
    text = str(loop)
    conn = text.split("\nConnections:\n", 1)[1].split("\nOutputs:\n", 1)
    edges = set()
    for part, prefix in ((conn[0], ""), (conn[1], "output.")):
        for line in part.splitlines():
            m = re.match(r"^ \* (\S+) <-(.*)$", line)
            if not m:
                continue
            dst, rhs = prefix + m.group(1), m.group(2).strip()
            for sign, src in re.findall(r"(-?)\s*([\w.\[\]]+)", rhs.replace(" + ", " ").replace(" - ", " -")):
                edges.add((src, dst, sign))
    return edges


def _edges_from_table(text):
    """The same edges read from a connection table."""
    edges = set()
    for line in text.splitlines()[2:]:
        signal, source, dests = (c.strip() for c in line.split("|"))
        if source == "none (0)":
            continue
        src = signal if source == "input" else f"{source}.{signal}"
        for d in filter(None, (d.strip() for d in dests.split(","))):
            sign, d = ("-", d[1:]) if d.startswith("-") else ("", d)
            block, _, inp = d.partition(".")
            edges.add((src, f"{block}.{inp or signal}", sign))
    return edges


@pytest.mark.parametrize("name", list(LOOPS))
def test_connection_table_names_the_blocks_without_warning(name, capsys):
    loop, blocks = LOOPS[name]
    assert [s.name for s in loop.syslist] == blocks
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loop.connection_table()
        table = capsys.readouterr().out
        ct.connection_table(loop, show_names=True)       # python-control's function: the same
        assert capsys.readouterr().out == table
    sources = {line.split("|")[1].strip() for line in table.splitlines()[2:]}
    assert set(blocks) <= sources and "system 0" not in table, table
    # every connection and output python-control prints is in the table, and nothing else
    assert _edges_from_table(table) == _edges_from_print(loop), table


def test_connection_table_rows_by_hand(capsys):
    LOOPS["hybrid"][0].connection_table()
    table = capsys.readouterr().out
    for row in (r"theta_ref\s*\| input\s*\| pd, error_sum$",
                r"theta\s*\| link\s*\| pd, error_sum, output$",
                r"delta_2_dot\s*\| link\s*\| pd, smc, output$",
                r"u_r\s*\| pd\s*\| link\.tau, output\.tau, output$",
                r"u_f\s*\| smc\s*\| link\.tau, output\.tau, output$",
                r"theta_error\s*\| error_sum\s*\| output$"):
        assert re.search(row, table, flags=re.M), (row, table)
    loop = LOOPS["fuzzy"][0]
    loop.connection_table()
    table = capsys.readouterr().out
    s = "-" if loop.vib_sign < 0 else ""
    assert re.search(rf"u_vib\s*\| vib\s*\| {s}link\.tau, {s}output\.tau, {s}output\.u_f$", table,
                     flags=re.M), table
    assert re.search(r"w_tip_ref\s*\| none \(0\)\s*\| vib$", table, flags=re.M), table
    # python-control's convention kept: show_names=False numbers the blocks
    ct.connection_table(LOOPS["hybrid"][0])
    assert "| system 1" in capsys.readouterr().out


def test_theta_error_reader_appears_in_the_table(capsys):
    LOOPS["foreign PD"][0].connection_table()
    table = capsys.readouterr().out
    assert re.search(r"theta_error\s*\| error_sum\s*\| mypd, output$", table, flags=re.M), table
    assert re.search(r"theta_ref\s*\| input\s*\| error_sum$", table, flags=re.M), table


def test_print_still_works_for_every_loop():
    for loop, _ in LOOPS.values():
        assert "Connections:" in str(loop)
