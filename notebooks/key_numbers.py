"""The key physical numbers of each teaching lab, checked on every fast run of the labs.

``tests/test_notebooks.py`` and ``python notebooks/run_all.py --check`` execute each lab in fast
mode (``FLEXCTL_FAST=1``) and evaluate, in the lab's own kernel, the expressions below — right
after the first code cell whose source contains ``after`` (after the last cell if None). Each
value must lie in ``[lo, hi]``. The printed text of the labs is never compared: it moves with the
versions of numpy, scipy or a compiler (a C file two bytes shorter, an optimizer that needs three
more evaluations) while the physics does not.

How the numbers are chosen:

* physics, not bookkeeping: matrices, frequencies, zeros, settling times of a closed form,
  identified parameters against the synthetic rig's truth — never an iteration count, a byte
  size or a formatted string;
* the same in both modes: quantities of linear models, of records of fixed length, or of runs that
  have settled before the fast mode's shorter end time (checked: the fast and full values agree);
* truths independent of the lab where there is one — a closed form (stated, and recomputed in
  ``tests/test_notebooks.py``), or the value stated in the README's course-kit table and the
  GUIDE — and otherwise the lab's own stated result;
* tolerances from the physics or the numerics: half a unit of the last digit the README states
  for a deterministic quantity, a time grid or solver tolerance for a simulation, a few standard
  errors for a noisy estimate, the stated bound for a bound.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Key", "near", "within", "KEYS"]


@dataclass(frozen=True)
class Key:
    """One key number: ``expr`` evaluated in the lab's kernel must lie in ``[lo, hi]``.

    ``optional``: a value of None (e.g. no C compiler on this machine) is accepted.
    """

    name: str
    expr: str
    lo: float
    hi: float
    why: str
    after: str | None = None
    optional: bool = False


def near(name, expr, truth, tol, why, after=None, optional=False) -> Key:
    """A key number equal to ``truth`` within ``tol`` (absolute)."""
    return Key(name, expr, truth - tol, truth + tol, f"{truth:.10g} ± {tol:.3g}: {why}", after, optional)


def within(name, expr, lo, hi, why, after=None, optional=False) -> Key:
    """A key number between ``lo`` and ``hi``."""
    return Key(name, expr, lo, hi, f"[{lo:.10g}, {hi:.10g}]: {why}", after, optional)


INF = float("inf")
#: J_h + ρL³/3 + m_p L² of Table 1 (J_p = 0), kg m².
M_RIGID = 1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2
#: The first torque of every PD step (augmented PD, K_P = 5, 1 rad): M_r K_P r, N m.
PEAK_PD = 5.0 * M_RIGID
#: 5 % and 2 % settling times of θ'' + 5θ' + 5θ = 5 (the rigid design of K_P = K_D = 5: poles
#: −1.382, −3.618), s: e(t) = (p₂e^{p₁t} − p₁e^{p₂t})/(p₂ − p₁) = band (recomputed in the tests).
TS5_RIGID = 2.514941
TS2_RIGID = 3.178748
#: The clamped-mass shape's K₂₂ = EI∫φ''² with ∫φ² = 1 (recomputed in the tests from the beam's
#: boundary-value problem), N/m² (δ in m^3/2).
K22 = 66.25418

_MODAL = "next(r for r in res.rows if r['plant'] == {plant!r} and 'modal force' in r['controller'])"

KEYS: dict[str, tuple[Key, ...]] = {
    "01_modeling": (
        near("M_theta_theta (kg m^2)", "model.mass_matrix()[0, 0]", M_RIGID, 1e-6,
             "closed form J_h + rho L^3/3 + m_p L^2 (README, GUIDE: 1.5622); quadrature error ~1e-12"),
        near("K22 (N/m^2)", "model.stiffness_matrix()[1, 1]", K22, 1e-3,
             "EI int(phi''^2) of the first clamped-mass shape (README: 66.25, the paper prints 31.69)"),
        near("first exact frequency (rad/s)", "flexctl.exact_frequencies(PARAMS, 1)[0]", 13.9739, 5e-4,
             "README 13.974: the continuum hub + beam + payload (a root find converged to ~1e-10)"),
        within("one-mode frequency error (-)",
               "consistent.frequencies()[0] / flexctl.exact_frequencies(PARAMS, 1)[0] - 1", 0.0, 1e-4,
               "Rayleigh-Ritz: an upper bound (>= 0); one clamped-mass mode is within 1e-4 (6e-6)"),
    ),
    "02_poles_zeros": (
        near("RHP tip zero, n = 1 (rad/s)", "slowest['Table 1'][0]", 44.443, 0.005,
             "README +44.44: root of m_z s^2 + d s + k of the one-mode zero dynamics"),
        near("RHP tip zero, n = 7 (rad/s)", "slowest['Table 1'][-1]", 56.24, 0.05,
             "README: converged to about +56.2 (n = 5..7 agree to 0.01)"),
        near("RHP tip zero, n = 7, no damping (rad/s)", "slowest['Table 1, damping 0'][-1]", 52.745, 0.01,
             "the undamped continuum's zero, 52.745 (the lab's independent boundary-value problem)"),
        near("real RHP tip zeros of the paper's payload model, m_p > 0", "np.isfinite(rows[1:, 3]).sum()",
             0, 0, "README: none in the paper's model"),
    ),
    "03_bode_rootlocus": (
        near("phase margin, PD on theta (deg)", "ct.stability_margins(k_design * pd_zero * G_theta)[1]",
             78.7, 0.05, "the lab's 78.7 deg (a linear frequency response, no optimizer)"),
        near("unstable pole, PD on y_tip at the design gain (1/s)",
             "ct.feedback(k_design * pd_zero * G_tip, 1).poles().real.max()", 2.449, 0.005,
             "the lab's +2.45 1/s: the tip loop is unstable (eigenvalues of the closed loop)"),
        near("peak |tau| of the PD step (N m)", "explore(KP, KD, PARAMS.payload_mass)[2]['peak_torque']",
             PEAK_PD, 1e-6, "closed form: the first torque sample M_r K_P r"),
    ),
    "04_hybrid": (
        near("PD-only loop, mode frequency (rad/s)", "abs(poles.imag).max()", 13.861, 5e-4,
             "the lab's -0.50 +- 13.861j (eigenvalues of the linear loop)", after="PD-only linear loop"),
        near("coupling (M^-1)[delta, theta] (1/(kg m^1/2))", "Minv[1, 0]", -0.5363, 5e-5,
             "GUIDE: negative for these shapes (the lab's -0.5363)"),
        near("modal-force hybrid, t_s 5 % (s)", "m.settling_time_5pct", TS5_RIGID, 0.01,
             "closed form of the rigid PD poles (GUIDE: the paper's 2.5 s; README 2.51); 0.01 s: the "
             "modal force leaves theta on the rigid design up to the solver's tolerance",
             after="u_f as a modal force"),
        near("modal-force hybrid, t_s 2 % (s)", "m.settling_time_2pct", TS2_RIGID, 0.01,
             "closed form of the rigid PD poles (GUIDE: 3.18 s)", after="u_f as a modal force"),
        within("modal-force hybrid, overshoot (%)", "m.overshoot", 0.0, 0.05,
               "overdamped rigid poles: no overshoot (GUIDE: 0 %)", after="u_f as a modal force"),
    ),
    "05_fuzzy": (
        within("max |scikit-fuzzy - closed form| (units of L)", "np.abs(F_sk - F_cf).max()", 0.0, 1e-8,
               "the closed form L(x+z)/(2(2L - max(|x|,|z|))) is the rule base (the lab's 1e-8)"),
        near("scikit-fuzzy F(0.6 L, 0.3 L) / L",
             "flexctl.skfuzzy_increment(np.array(0.6 * L_BLOCK), np.array(0.3 * L_BLOCK), L_BLOCK) / L_BLOCK",
             0.9 / 2.8, 1e-8, "closed form (0.6 + 0.3)/(2 (2 - 0.6))"),
        near("first torque / (K_uPI (K_i r + L) / 2)",
             "sig(fuzzy, 'tau')[0] / (preset.hub.kupi * (preset.hub.ki * 1.0 + preset.hub.L) / 2)", 1.0, 1e-9,
             "closed form of the first sample: the rate input K_p r/T is clipped at L, x = K_i r "
             "(the lab's 6.30 N m); rounding only", after="fuzzy = flexctl.simulate_batch"),
        near("sign of the vibration block", "flexctl.vibration_sign(LINK)", -1, 0,
             "the sign of (M^-1)[delta, theta] (GUIDE)"),
    ),
    "06_comparison": (
        near("modal-force hybrid, t_s 5 %, consistent plant (s)",
             _MODAL.format(plant="consistent") + "['settling_5pct_s']", TS5_RIGID, 0.01,
             "closed form of the rigid PD poles (README: 2.51 s at 5 %)", after="res = flexctl.compare"),
        near("modal-force hybrid, t_s 5 %, printed plant (s)",
             _MODAL.format(plant="paper") + "['settling_5pct_s']", TS5_RIGID, 0.01,
             "closed form of the rigid PD poles", after="res = flexctl.compare"),
        within("first torque - M_r K_P r, PD and hub-motor hybrids, consistent plant (N m)",
               f"max(abs(r['peak_torque_Nm'] - {PEAK_PD!r}) for r in res.rows if r['plant'] == 'consistent' "
               "and ('PD' in r['controller'] or 'hybrid' in r['controller']) "
               "and 'sign' not in r['controller'])",
               0.0, 1e-6, "closed form: each step starts with M_r K_P r and u_f = 0 (the sign law adds K_s)",
               after="res = flexctl.compare"),
        within("PD / hybrid residual vibration at the design point",
               "on_grid('pd', 'residual_vibration')[i_mp, i_ei] "
               "/ on_grid('hybrid', 'residual_vibration')[i_mp, i_ei]",
               3.0, INF, "the sliding mode damps the mode (24x over 3-10 s; 5.5x over 2-4 s in fast mode)",
               after="i_ei = int"),
        within("PD / fuzzy residual vibration at the design point",
               "on_grid('pd', 'residual_vibration')[i_mp, i_ei] "
               "/ on_grid('fuzzy', 'residual_vibration')[i_mp, i_ei]",
               3.0, INF, "the vibration block damps the mode (19x over 3-10 s; 7.4x over 2-4 s in fast mode)",
               after="i_ei = int"),
    ),
    "07_beyond": (
        near("hybrid peak torque (N m)", "hybrid_peak", PEAK_PD, 1e-6, "closed form M_r K_P r"),
        near("ZV: t_2 omega_d / pi", "shapers['ZV'].times[1] * closed_loop_mode.omega[0] "
             "* np.sqrt(1 - closed_loop_mode.zeta[0]**2) / np.pi", 1.0, 1e-9,
             "closed form: the second impulse half a damped period later"),
        near("ZV: A_1 (1 + K)", "shapers['ZV'].amplitudes[0] * (1 + np.exp(-np.pi * closed_loop_mode.zeta[0]"
             " / np.sqrt(1 - closed_loop_mode.zeta[0]**2)))", 1.0, 1e-9,
             "closed form A_1 = 1/(1 + K), K = exp(-zeta pi / sqrt(1 - zeta^2))"),
        within("unshaped / ZVD residual vibration, PD loop", "flexctl.step_metrics(runs['unshaped'], "
               "residual_after=3.0).residual_vibration / flexctl.step_metrics(runs['ZVD'], "
               "residual_after=3.0).residual_vibration", 10.0, INF,
               "the lab: more than an order of magnitude (exact linear runs of fixed length)",
               after="runs.update("),
        near("LQR: bisected R / (Q_thth r^2 / peak^2)", "match.R * hybrid_peak**2 / Q[0, 0]", 1.0, 1e-5,
             "closed form of the first torque K_theta r = sqrt(Q_thth/R) r; the bisection stops at 1e-6"),
    ),
    "08_rig": (
        near("pluck test, least-squares omega_1 (rad/s)", "fv.omega[0]", 8.3411, 1e-3,
             "README: within 1e-3 rad/s of the rig's continuum 8.341 rad/s"),
        near("pluck test, log-decrement omega_1 (rad/s)", "fv.log_decrement.omega", 8.3411, 1e-3,
             "README: within 1e-3 rad/s of the rig's continuum 8.341 rad/s"),
        near("EI from omega_1 with the nominal payload / the rig's EI", "inv.value / RIG.EI", 0.387, 0.005,
             "README: 61 % low (a root find on the continuum frequency, not a fit)"),
        within("fit: (EI - truth) / std. error", "(fit.estimate['EI'] - RIG.EI) / fit.se['EI']", -3.0, 3.0,
               "a least-squares estimate on white noise errs by about one standard error: 3 is rare"),
        within("fit: (damping - truth) / std. error",
               "(fit.estimate['damping'] - RIG.damping) / fit.se['damping']", -3.0, 3.0,
               "as for EI"),
        within("fit: (payload_mass - truth) / std. error",
               "(fit.estimate['payload_mass'] - RIG.payload_mass) / fit.se['payload_mass']", -3.0, 3.0,
               "as for EI"),
        within("fit: tip residual RMS / sensor noise", "fit.residual_rms['w_tip'] / TIP_NOISE", 0.95, 1.05,
               "white residuals at the sensor's 0.2 mm (3001 samples: the RMS of noise is within ~1.3 %)"),
        within("fit: hub residual RMS / encoder quantization", "fit.residual_rms['theta'] / "
               "(ENCODER_STEP / np.sqrt(12))", 0.95, 1.05,
               "the encoder's quantization q/sqrt(12), as white noise"),
        near("rig overshoot, hybrid designed on Table 1 (%)",
             "designs['nominal (Table 1)'].metrics['overshoot'][0]", 23.84, 0.1,
             "README: 24 % (the peak comes at ~1 s: the same in both modes)", after="designs = {"),
        near("rig overshoot, hybrid redesigned on the identified link (%)",
             "designs['identified link'].metrics['overshoot'][0]", 16.97, 0.1,
             "README: 17 %; the identified parameters are within 1e-5 of the rig's", after="designs = {"),
        within("C (double) vs Python in closed loop, max |tau_C - tau_Python| (N m)",
               "None if find_c_compiler() is None else "
               "np.max(np.abs(runs['double'].outputs['tau'] - py.outputs['tau']))", 0.0, 1e-12,
               "README: the same arithmetic, to the last bit", after='for precision in ("double", "float")',
               optional=True),
        within("C (float) vs Python in closed loop, max |tau_C - tau_Python| (N m)",
               "None if find_c_compiler() is None else "
               "np.max(np.abs(runs['float'].outputs['tau'] - py.outputs['tau']))", 0.0, 1e-5,
               "README: within 1e-5 N m (float rounding of measurements and gains)",
               after='for precision in ("double", "float")', optional=True),
    ),
}
