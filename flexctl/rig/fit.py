"""Fitting the model to a rig record: :func:`fit_link` and its result :class:`LinkFit`.

The model is never re-implemented here: the fit drives the links' own right-hand side
(:func:`flexctl.plant.model.link_state_derivative`, on a batch of models stacked with
:func:`flexctl.plant.model.stack_link_arrays`) with the recorded torque, stepping with
:func:`flexctl.sampling.rk4_step` (or exactly, :func:`flexctl.sampling.zoh_step`, for the linear
model); the finite-difference Jacobian is one batched run of all the perturbed models. Part of
:mod:`flexctl.rig.identify`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.signal

from .._validate import check_choice, check_int, check_path, check_positive
from ..plant.model import FlexibleLink, cached_link, link_state_derivative, stack_link_arrays
from ..plant.params import LinkParams
from ..sampling import rk4_step, rk4_substeps, zoh_matrices, zoh_step
from ..vocabulary import FITTABLE, HOLDS, MAX_MODES, PAYLOADS, SHAPES
from ..vocabulary import PLANTS as _VOCAB_PLANTS
from .records import _POSITIONED, CHANNELS, RigRecord, _parse_channel_name

__all__ = ["fit_link", "LinkFit", "FITTABLE"]


_PARAM_UNITS = {"length": "m", "rho": "kg/m", "EI": "N m^2", "hub_inertia": "kg m^2",
                "payload_mass": "kg", "payload_inertia": "kg m^2", "damping": "N m s"}
_POSITIVE = ("length", "rho", "EI", "hub_inertia")
PLANTS = _VOCAB_PLANTS           # the one list (flexctl.vocabulary.PLANTS)


@dataclass
class LinkFit:
    """Result of :func:`fit_link`.

    Attributes
    ----------
    params : LinkParams
        The fitted parameters (the free ones estimated, the others from ``initial``).
    link : FlexibleLink
        ``FlexibleLink(params, n_modes, shapes, payload)``: the identified model.
    initial : LinkParams
        Where the fit started.
    free : tuple of str
        The estimated fields.
    estimate, se : dict
        Field → estimate and standard error (SI units, :data:`FITTABLE`).
    correlation : ndarray, (p, p)
        Correlation of the estimates, in the order of ``free``.
    covariance : ndarray, (p, p)
        Their covariance (SI units).
    offsets : dict
        Channel → (fitted constant sensor offset, standard error), SI units.
    sigma : dict
        Channel → noise standard deviation the residuals were weighted with (SI units).
    residual_rms : dict
        Channel → RMS of measured − model (SI units).
    channels : tuple of str
        The channels fitted.
    time : ndarray
        Record time, s.
    measured, model : dict
        Channel → measured and fitted model series (SI units, offsets included in ``model``).
    cost : float
        ½ Σ (weighted residual)² at the solution.
    nfev : int
        Model evaluations (each a batched simulation).
    passes : int
        Least-squares passes (the noise levels are re-estimated from the residuals between passes).
    success : bool
        ``least_squares`` reported convergence in the last pass.
    message : str
        Its message.
    info : dict
        ``n_modes``, ``shapes``, ``payload``, ``plant``, ``hold``, ``substeps``, ``dof`` and the
        weighted residual variance ``s2`` (≈ 1 when the weights are the noise levels).
    """

    params: LinkParams
    link: FlexibleLink
    initial: LinkParams
    free: tuple
    estimate: dict
    se: dict
    correlation: np.ndarray
    covariance: np.ndarray
    offsets: dict
    sigma: dict
    residual_rms: dict
    channels: tuple
    time: np.ndarray = field(repr=False)
    measured: dict = field(repr=False)
    model: dict = field(repr=False)
    cost: float = 0.0
    nfev: int = 0
    passes: int = 0
    success: bool = True
    message: str = ""
    info: dict = field(default_factory=dict, repr=False)

    def table(self, truth=None) -> list[dict]:
        """One row per free parameter: name, unit, initial, estimate, se (and truth, error, z).

        ``truth`` (a LinkParams) adds ``truth``, ``error_pct`` = 100 (estimate − truth)/truth and
        ``z`` = (estimate − truth)/se.
        """
        rows = []
        for k in self.free:
            row = {"parameter": k, "unit": _PARAM_UNITS[k], "initial": getattr(self.initial, k),
                   "estimate": self.estimate[k], "se": self.se[k],
                   "se_pct": 100 * self.se[k] / abs(self.estimate[k]) if self.estimate[k] else math.inf}
            if truth is not None:
                tv = float(getattr(truth, k))
                row["truth"] = tv
                row["error_pct"] = 100 * (self.estimate[k] - tv) / tv if tv else math.nan
                row["z"] = (self.estimate[k] - tv) / self.se[k] if self.se[k] > 0 else math.inf
            rows.append(row)
        return rows

    def report(self, truth=None) -> str:
        """A plain-text report: the parameter table, correlations, offsets and residuals."""
        lines = [f"fit_link: {len(self.time)} samples, channels {', '.join(self.channels)}; "
                 f"{self.info.get('plant')} model, {self.info.get('n_modes')} mode(s), "
                 f"{self.passes} pass(es), {self.nfev} evaluations, "
                 f"{'converged' if self.success else 'NOT converged'}"]
        hdr = f"  {'parameter':15s} {'unit':8s} {'initial':>12s} {'estimate':>12s} {'std. error':>11s}"
        if truth is not None:
            hdr += f" {'truth':>12s} {'error %':>8s} {'z':>6s}"
        lines.append(hdr)
        for r in self.table(truth):
            s = (f"  {r['parameter']:15s} {r['unit']:8s} {r['initial']:12.6g} {r['estimate']:12.6g} "
                 f"{r['se']:11.3g}")
            if truth is not None:
                s += f" {r['truth']:12.6g} {r['error_pct']:8.3f} {r['z']:6.2f}"
            lines.append(s)
        if len(self.free) > 1:
            lines.append("  correlation: " + "; ".join(
                f"{self.free[i]}/{self.free[j]} {self.correlation[i, j]:+.3f}"
                for i in range(len(self.free)) for j in range(i + 1, len(self.free))))
        for c in self.channels:
            off = self.offsets.get(c)
            lines.append(f"  {c:15s} residual RMS {self.residual_rms[c]:.4g}, noise sigma "
                         f"{self.sigma[c]:.4g}" + (f", offset {off[0]:.4g} ± {off[1]:.2g}" if off else "")
                         + f" ({CHANNELS[_parse_channel_name(c)[0]][0]})")
        return "\n".join(lines)

    def to_toml(self, path=None):
        """The fitted parameters as ``[link]`` TOML text, the standard errors as comments.

        Parameters
        ----------
        path : str or os.PathLike, optional
            Where to write the text (UTF-8); without it nothing is written.

        Returns
        -------
        str or pathlib.Path
            The text when ``path`` is None, else the written ``Path``. Either
            reads back to :attr:`params` (every field is written):
            ``flexctl.parse_params(fit.to_toml()) == fit.params``,
            ``flexctl.load_params(fit.to_toml("rig.toml"))``, ``flexctl export
            --params rig.toml``.
        """
        lines = ["# LinkParams identified by flexctl.fit_link "
                 f"({len(self.time)} samples, channels {', '.join(self.channels)})", "[link]"]
        for k, v in self.params.as_dict().items():
            note = f"   # ± {self.se[k]:.3g} (std. error)" if k in self.se else "   # fixed"
            lines.append(f"{k} = {float(v)!r}{note}")
        text = "\n".join(lines) + "\n"
        if path is None:
            return text
        path = check_path("path", path)
        path.write_text(text, encoding="utf-8")
        return path

    def figure(self, channels=None):
        """Measured vs model and the residual for each channel: a matplotlib Figure."""
        import matplotlib.pyplot as plt

        chans = list(self.channels if channels is None else channels)
        fig, axes = plt.subplots(len(chans), 2, figsize=(10, 2.4 * len(chans)), squeeze=False,
                                 sharex=True, gridspec_kw={"width_ratios": [3, 2]})
        for i, c in enumerate(chans):
            unit = CHANNELS[_parse_channel_name(c)[0]][0]
            ax, axr = axes[i]
            ax.plot(self.time, self.measured[c], ".", ms=1.5, color="0.55", label="measured")
            ax.plot(self.time, self.model[c], "-", lw=1.0, label="identified model")
            ax.set_ylabel(f"{c} ({unit})")
            axr.plot(self.time, self.measured[c] - self.model[c], lw=0.6, color="C3")
            axr.set_ylabel(f"residual ({unit})")
            axr.set_title(f"RMS {self.residual_rms[c]:.3g}", fontsize="small")
            if i == 0:
                ax.legend(loc="best")
        axes[-1, 0].set_xlabel("time t (s)")
        axes[-1, 1].set_xlabel("time t (s)")
        fig.suptitle("fit_link: " + ", ".join(f"{k} = {self.estimate[k]:.4g} ± {self.se[k]:.2g}"
                                              for k in self.free), fontsize="medium")
        fig.tight_layout()
        return fig


def _scale_of(name, p: LinkParams):
    v = float(getattr(p, name))
    if v > 0:
        return v
    typical = {"payload_mass": 1e-2 * p.beam_mass, "payload_inertia": 1e-2 * p.rho * p.length**3 / 3,
               "damping": 1e-2}
    return typical[name]


class _Simulator:
    """Drive B models with the record's torque; output the record's channels (B, N) each."""

    def __init__(self, record, channels, n_modes, shapes, payload, plant, hold, gauge, theta0):
        self.t = np.asarray(record.time, dtype=float)
        self.tau = np.asarray(record["tau"], dtype=float)
        self.h = np.diff(self.t)
        self.channels = channels
        self.n_modes, self.shapes, self.payload = n_modes, shapes, payload
        self.nonlinear = plant == "nonlinear"
        self.hold = hold
        self.gauge = gauge
        self.theta0 = theta0
        self.uniform = bool(np.max(np.abs(self.h - self.h.mean())) <= 1e-9 * self.h.mean())
        self.n_sub = None

    def link(self, p: LinkParams) -> FlexibleLink:
        return cached_link(p, self.n_modes, self.shapes, self.payload)

    def set_substeps(self, link):
        sys = link.nonlinear() if self.nonlinear else link.linear()
        self.n_sub = rk4_substeps(sys, float(np.max(self.h)))

    def run(self, plist):
        """Simulate the models of ``plist`` (LinkParams) on the record; channel → (B, N)."""
        links = [self.link(p) for p in plist]
        B = len(links)
        single = B == 1
        # one model: plain 1-D state (the fastest path of link_state_derivative)
        m = links[0].arrays if single else stack_link_arrays([lk.arrays for lk in links])
        nq = self.n_modes + 1
        N = self.t.size
        x = np.zeros((2 * nq,) if single else (2 * nq, B))
        x[0] = self.theta0
        X = np.empty((N,) + x.shape)
        exact = (not self.nonlinear) and self.hold == "zoh" and self.uniform
        if exact:
            mats = [zoh_matrices(lk._A, lk._Bv[:, None], float(self.h.mean())) for lk in links]
            if single:
                Ad, Bd = mats[0]
            else:
                Ad = np.stack([a for a, _ in mats], axis=-1)
                Bd = np.stack([b for _, b in mats], axis=-1)
        n_sub = self.n_sub
        tau, t, hs = self.tau, self.t, self.h
        nonlinear, hold = self.nonlinear, self.hold
        u_shape = (1,) if single else (1, B)
        with np.errstate(all="ignore"):
            for k in range(N):
                X[k] = x
                if k == N - 1:
                    break
                if exact:
                    x = zoh_step(Ad, Bd, x, np.full(u_shape, tau[k]))
                    continue
                h = hs[k] / n_sub
                t0, tk = t[k], tau[k]
                if hold == "zoh":
                    def f(ti, xi, tk=tk):
                        return link_state_derivative(xi, tk, m, nonlinear)
                else:
                    slope = (tau[k + 1] - tk) / hs[k]

                    def f(ti, xi, tk=tk, slope=slope, t0=t0):
                        return link_state_derivative(xi, tk + slope * (ti - t0), m, nonlinear)
                for i in range(n_sub):
                    x = rk4_step(f, t0 + i * h, x, h)
        if single:
            X = X[:, :, None]
        X = np.nan_to_num(X, nan=1e30, posinf=1e30, neginf=-1e30)
        return self.outputs(links, X)

    def outputs(self, links, X):
        """The record's channels from the states X (N, 2 nq, B): channel → (B, N)."""
        nq = self.n_modes + 1
        labels = links[0].output_labels
        out = {}
        acc = None
        for c in self.channels:
            base, pos = _parse_channel_name(c)
            if base in labels:
                C = np.stack([lk.arrays.C[labels.index(base)] for lk in links], axis=-1)  # (2nq, B)
                out[c] = np.einsum("nsb,sb->bn", X, C)
            elif base in _POSITIONED:
                phi2 = np.stack([lk.shape(min(pos, lk.params.length), 2)[:, 0] for lk in links], axis=-1)
                kappa = np.einsum("nib,ib->bn", X[:, 1:nq], phi2)
                out[c] = kappa if base == "curvature" else -self.gauge * kappa
            else:                                       # tip_acc
                if acc is None:
                    acc = self._accelerations(links, X)
                phiL = np.stack([lk.phi_tip for lk in links], axis=-1)
                Ls = np.array([lk.params.length for lk in links])
                out[c] = (Ls[None, :] * acc[:, 0] + np.einsum("nib,ib->nb", acc[:, 1:], phiL)).T
        return out

    def _accelerations(self, links, X):
        """q̈ (N, nq, B) at each sample (torque of that sample), by the model's right-hand side."""
        nq = self.n_modes + 1
        out = np.empty((X.shape[0], nq, len(links)))
        for b, lk in enumerate(links):          # one model, all samples as its batch axis
            xs = np.ascontiguousarray(X[:, :, b].T)                   # (2nq, N)
            out[:, :, b] = link_state_derivative(xs, self.tau, lk.arrays.with_batch_axes(1),
                                                 self.nonlinear)[nq:].T
        return out


def _rigid_start(record, initial, free, p0, lo, hi):
    """Start value of the one free inertia term from the rigid-body response θ ≈ θ₀ + ∬τ/J.

    J = J_h + ρL³/3 + m_p L² + J_p (:attr:`LinkParams.rigid_inertia`); used when exactly one of
    hub_inertia, payload_mass, payload_inertia is free (and neither rho nor length).
    """
    inertial = [k for k in free if k in ("hub_inertia", "payload_mass", "payload_inertia")]
    if len(inertial) != 1 or "rho" in free or "length" in free:
        return p0
    t = np.asarray(record.time, dtype=float)
    tau = np.asarray(record["tau"], dtype=float)
    h = np.diff(t)
    # the double integral of the held torque, exactly: ω_{k+1} = ω_k + τ_k h, φ_{k+1} = φ_k + ω_k h + τ_k h²/2
    w = np.concatenate([[0.0], np.cumsum(tau[:-1] * h)])
    phi = np.concatenate([[0.0], np.cumsum(w[:-1] * h + 0.5 * tau[:-1] * h * h)])
    A = np.column_stack([np.ones_like(phi), phi])
    coef, *_ = np.linalg.lstsq(A, np.asarray(record["theta"], dtype=float), rcond=None)
    if not coef[1] > 0:
        return p0
    J = 1.0 / coef[1]
    k = inertial[0]
    i = free.index(k)
    lever = initial.length**2 if k == "payload_mass" else 1.0
    value = float(getattr(initial, k)) + (J - initial.rigid_inertia) / lever
    out = p0.copy()
    out[i] = float(np.clip(value, lo[i], hi[i]))
    return out


def _noise_estimate(v):
    """σ of white noise on a smooth signal: RMS of the second difference / √6."""
    d2 = np.diff(v, 2)
    return float(math.sqrt(np.mean(d2 * d2) / 6.0)) if d2.size else 0.0


def fit_link(record, initial, free=("EI", "damping", "payload_mass"), n_modes=1, *, channels=None,
             shapes="clamped-mass", payload="consistent", plant="nonlinear", hold="zoh",
             bounds=None, sigma=None, offsets=True, passes=3, max_nfev=60,
             rigid_start=True) -> LinkFit:
    r"""Fit the link parameters to a measured record: the model driven by the record's torque.

    Parameters
    ----------
    record : RigRecord
        Must hold ``tau`` (the hub torque, N m: the commanded torque of the controller board,
        the model's input) and the channels fitted; the link is at rest at the first sample.
    initial : LinkParams
        Start of the search and the values of the fixed parameters.
    free : sequence of str, optional
        Fields to estimate (:data:`FITTABLE`), default EI, damping, payload_mass.
    n_modes : int, optional
        Assumed modes of the model (1 to ``MAX_MODES``).
    channels : sequence of str, optional
        Record channels to match (default every channel but ``tau``): ``theta``,
        ``theta_dot``, ``w_tip``, ``y_tip``, ``tip_acc``, ``strain@X``, ``curvature@X``.
    shapes, payload : str, optional
        Model family, as in :class:`~flexctl.FlexibleLink`.
    plant : {"nonlinear", "linear"}, optional
        Model integrated: ``link.nonlinear()``'s right-hand side (RK4, substeps by
        :func:`~flexctl.sampling.rk4_substeps` over the largest record step) or the linear model
        (exact zero-order hold when ``hold="zoh"`` and the record is uniform).
    hold : {"zoh", "linear"}, optional
        Torque between samples: held (``"zoh"``, a digital controller's output, default) or
        linearly interpolated (a continuous torque sampled by the record).
    bounds : mapping, optional
        Field → (lower, upper), SI units. Default: (initial/100, initial·100) for EI, rho,
        length, hub_inertia; (0, 100·max(initial, scale)) for payload_mass, payload_inertia,
        damping.
    sigma : mapping, optional
        Channel → noise standard deviation (SI units), the residual weights. Default: estimated
        from the data (second differences), then from the residuals of each pass.
    offsets : bool or sequence of str, optional
        Channels that get a fitted constant sensor offset (True: all fitted channels, the
        default; an encoder's zero and a gauge's bias are unknown), False: none.
    passes : int, optional
        Least-squares passes (≥ 1); between passes the noise levels of the channels without a
        given ``sigma`` are re-estimated from the residuals.
    max_nfev : int, optional
        Evaluations per pass.
    rigid_start : bool, optional
        When exactly one of hub_inertia, payload_mass, payload_inertia is free (consistent
        payload, ``theta`` fitted), start it from the rigid-body regression
        θ(t) ≈ θ₀ + ∬τ dt²/J (the flexible coupling averages out over a record that starts and
        ends at rest), which saves most of the iterations when the payload is far from
        ``initial``.
    Returns
    -------
    LinkFit
        Estimates with standard errors and correlations, offsets, residuals, the identified
        link; :meth:`LinkFit.report`, :meth:`LinkFit.figure` and :meth:`LinkFit.to_toml`.

    Raises
    ------
    TypeError, ValueError
        Naming the argument: not a RigRecord / LinkParams; a record without ``tau`` or without a
        requested channel; unknown or duplicate free fields; bounds not containing the initial
        value; a position outside the beam.

    Notes
    -----
    Residual of channel c at sample k: :math:`r_{ck} = (y_c(t_k; p) + o_c - m_{ck})/\sigma_c`,
    minimized by ``scipy.optimize.least_squares`` (trust-region reflective, bounds) over the
    free parameters p scaled by their initial values and the offsets :math:`o_c`. The model
    outputs :math:`y_c` come from integrating :func:`flexctl.plant.model.link_state_derivative` from
    rest with the recorded torque: θ, θ̇, w_tip, y_tip by the link's output map, curvature
    :math:`\sum_i \varphi_i''(x)\delta_i`, strain :math:`-c` times that, tip acceleration
    :math:`L\ddot\theta + \sum_i \varphi_i(L)\ddot\delta_i` from the same right-hand side. The
    Jacobian is a forward difference, all perturbed models in one batched run.

    Standard errors: covariance :math:`s^2 (J^\mathsf{T}J)^{-1}` at the solution, with
    :math:`s^2` the weighted residual variance (≈ 1 once the weights are the noise levels).
    They assume independent noise and a correct model; correlated residuals (model error,
    filtered sensors) make them optimistic.

    Examples
    --------
    >>> import flexctl
    >>> from flexctl import RigRecord, fit_link
    >>> truth = flexctl.TABLE1.replace(EI=10.0)
    >>> res = flexctl.simulate_batch("fuzzy", {"link_EI": truth.EI}, tf=2.0, outputs="all")
    >>> rec = RigRecord.from_response(res.response(0), ("tau", "theta", "w_tip"))
    >>> fit = fit_link(rec, flexctl.TABLE1, free=("EI",), sigma={"theta": 1e-4, "w_tip": 1e-4})
    >>> round(fit.estimate["EI"], 6)
    10.0
    """
    free, channels, off_ch, sigma_given = _check_fit_request(record, initial, free, channels, offsets,
                                                             sigma)
    n_modes = check_int("n_modes", n_modes, 1, MAX_MODES)
    shapes = check_choice("shapes", shapes, SHAPES)
    payload = check_choice("payload", payload, PAYLOADS)
    plant = check_choice("plant", plant, PLANTS)
    hold = check_choice("hold", hold, HOLDS)
    passes = check_int("passes", passes, 1, 20)
    max_nfev = check_int("max_nfev", max_nfev, 1)
    scales, p0, lo, hi = _fit_bounds(initial, free, bounds)
    theta_in = "theta" in channels
    if rigid_start and theta_in and payload == "consistent":
        p0 = _rigid_start(record, initial, free, p0, lo, hi)
    theta0 = 0.0 if ("theta" in off_ch or not theta_in) else float(record["theta"][0])
    sim = _Simulator(record, channels, n_modes, shapes, payload, plant, hold,
                     record.gauge_distance, theta0)
    sim.set_substeps(sim.link(initial))
    meas = {c: np.asarray(record[c], dtype=float) for c in channels}
    sig = {c: sigma_given.get(c) or max(_noise_estimate(meas[c]), 1e-12 * (np.ptp(meas[c]) or 1.0))
           for c in channels}
    n_p, n_o = len(free), len(off_ch)
    zlo = np.concatenate([lo / scales, np.full(n_o, -np.inf)])
    zhi = np.concatenate([hi / scales, np.full(n_o, np.inf)])
    prob = _FitProblem(sim, initial, free, scales, channels, off_ch, meas, sig, zhi)
    z = np.concatenate([p0 / scales, np.zeros(n_o)])
    sol, z, r, done = _solve_passes(prob, z, zlo, zhi, sigma_given, passes, max_nfev, len(record))
    sig = prob.sig
    # covariance with the weights of the last pass, at its solution (sol.jac is J there)
    cov_p, se_all, corr, dof, s2, rank_deficient = _covariance(sol.jac, r, scales, [sig[c] for c in off_ch])
    if rank_deficient:
        warnings.warn("fit_link: the Jacobian is (nearly) rank deficient; some free parameters are "
                      "not identifiable from this record (standard errors unreliable).",
                      RuntimeWarning, stacklevel=2)
    se_p = se_all[:n_p]
    p_fit = prob.params_of(z)
    series = prob.cache[z.tobytes()]
    model = {c: series[c] + (z[n_p + off_ch.index(c)] * sig[c] if c in off_ch else 0.0) for c in channels}
    return LinkFit(
        params=p_fit, link=FlexibleLink(p_fit, n_modes, shapes, payload), initial=initial, free=free,
        estimate={k: float(getattr(p_fit, k)) for k in free},
        se={k: float(se_p[i]) for i, k in enumerate(free)}, correlation=corr, covariance=cov_p,
        offsets={c: (float(z[n_p + j] * sig[c]), float(se_all[n_p + j])) for j, c in enumerate(off_ch)},
        sigma=dict(sig),
        residual_rms={c: float(np.sqrt(np.mean((meas[c] - model[c]) ** 2))) for c in channels},
        channels=channels, time=np.asarray(record.time), measured=meas, model=model,
        cost=float(0.5 * r @ r), nfev=prob.nfev, passes=done, success=bool(sol.success),
        message=str(sol.message),
        info={"n_modes": n_modes, "shapes": shapes, "payload": payload, "plant": plant,
              "hold": hold, "substeps": sim.n_sub, "dof": dof, "s2": s2})


def _check_fit_request(record, initial, free, channels, offsets, sigma):
    """:func:`fit_link`'s record, initial, free, channels, offsets and sigma, checked.

    Returns (free, channels, channels with an offset, the given sigmas).
    """
    if not isinstance(record, RigRecord):
        raise TypeError(f"record must be a flexctl.RigRecord, got {type(record).__name__}.")
    if not isinstance(initial, LinkParams):
        raise TypeError(f"initial must be a LinkParams, got {type(initial).__name__}.")
    if isinstance(free, str):
        free = (free,)
    free = tuple(free)
    if not free:
        raise ValueError(f"free must name at least one of {FITTABLE}.")
    for k in free:
        if k == "hub_mass":
            raise ValueError("free: 'hub_mass' has no effect on the dynamics (w(0) = 0) and cannot "
                             f"be estimated; accepted fields are {FITTABLE}.")
        check_choice("free", k, FITTABLE)
    if len(set(free)) != len(free):
        raise ValueError(f"free names a field twice: {free}.")
    if "tau" not in record:
        raise ValueError(f"record has no 'tau' channel (the hub torque, N m, that drives the model); "
                         f"its channels are {list(record.names)}.")
    channels = _check_fit_channels(record, initial, channels)
    if offsets is True:
        off_ch = channels
    elif offsets is False or offsets is None:
        off_ch = ()
    else:
        off_ch = (offsets,) if isinstance(offsets, str) else tuple(offsets)
        for c in off_ch:
            if c not in channels:
                raise ValueError(f"offsets names {c!r}, which is not a fitted channel {channels}.")
    sigma_given = {}
    for c, v in dict(sigma or {}).items():
        if c not in channels:
            raise ValueError(f"sigma names {c!r}, which is not a fitted channel {channels}.")
        sigma_given[c] = check_positive(f"sigma[{c!r}]", v)
    return free, channels, off_ch, sigma_given


def _check_fit_channels(record, initial, channels):
    """The fitted channels (default: every channel of ``record`` but ``tau``), checked."""
    if channels is None:
        channels = tuple(c for c in record.names if c != "tau")
    elif isinstance(channels, str):
        channels = (channels,)
    channels = tuple(channels)
    if not channels:
        raise ValueError("fit_link needs at least one measured channel besides 'tau' (e.g. 'theta', "
                         f"'w_tip'); the record has {list(record.names)}.")
    for c in channels:
        base, pos = _parse_channel_name(c)
        if c == "tau":
            raise ValueError("channels: 'tau' is the model's input, not a fitted output.")
        if c not in record:
            raise ValueError(f"record has no channel {c!r} to fit; its channels are "
                             f"{list(record.names)}.")
        if pos is not None and pos > initial.length * (1 + 1e-12):
            raise ValueError(f"channel {c!r}: position {pos} m is beyond the beam (length "
                             f"{initial.length} m).")
    return channels


def _fit_bounds(initial, free, bounds):
    """Scales, initial values and bounds of the free parameters: (scales, p0, lo, hi)."""
    scales = np.array([_scale_of(k, initial) for k in free])
    p0 = np.array([float(getattr(initial, k)) for k in free])
    lo, hi = np.empty(len(free)), np.empty(len(free))
    user_bounds = dict(bounds or {})
    for k in user_bounds:
        if k not in free:
            raise ValueError(f"bounds names {k!r}, which is not a free parameter {free}.")
    for i, k in enumerate(free):
        if k in user_bounds:
            b = user_bounds[k]
            try:
                lo[i], hi[i] = (float(b[0]), float(b[1]))
            except (TypeError, ValueError, IndexError):
                raise ValueError(f"bounds[{k!r}] must be (lower, upper), got {b!r}.") from None
        elif k in _POSITIVE:
            lo[i], hi[i] = p0[i] / 100.0, p0[i] * 100.0
        else:
            lo[i], hi[i] = 0.0, 100.0 * max(p0[i], scales[i])
        minimum = 0.0
        b_lo, b_hi, v0 = float(lo[i]), float(hi[i]), float(p0[i])
        if not (minimum <= b_lo < b_hi) or (k in _POSITIVE and b_lo <= 0):
            raise ValueError(f"bounds[{k!r}] = ({b_lo!r}, {b_hi!r}) must satisfy "
                             f"{'0 < lower' if k in _POSITIVE else '0 <= lower'} < upper.")
        if not b_lo <= v0 <= b_hi:
            raise ValueError(f"initial {k} = {v0!r} is outside bounds[{k!r}] = ({b_lo!r}, {b_hi!r}).")
    return scales, p0, lo, hi


class _FitProblem:
    """Residual and Jacobian of :func:`fit_link` as functions of z (free parameters over their
    scales, then the offsets over their channels' sigma), the last run cached."""

    def __init__(self, simulator, initial, free, scales, channels, off_ch, meas, sig, zhi):
        self.sim, self.initial, self.free, self.scales = simulator, initial, free, scales
        self.channels, self.off_ch, self.meas, self.sig, self.zhi = channels, off_ch, meas, sig, zhi
        self.n_p, self.n_o = len(free), len(off_ch)
        self.N = len(next(iter(meas.values())))
        self.cache = {}
        self.nfev = 0

    def params_of(self, z):
        vals = z[:self.n_p] * self.scales
        return self.initial.replace(**{k: float(v) for k, v in zip(self.free, vals, strict=True)})

    def residual_from(self, series, z):
        parts = []
        for c in self.channels:
            r = series[c] - self.meas[c]
            if c in self.off_ch:
                r = r + z[self.n_p + self.off_ch.index(c)] * self.sig[c]
            parts.append(r / self.sig[c])
        return np.concatenate(parts)

    def fun(self, z):
        key = z.tobytes()
        if key not in self.cache:
            self.cache.clear()
            self.nfev += 1
            self.cache[key] = {c: v[0] for c, v in self.sim.run([self.params_of(z)]).items()}
        return self.residual_from(self.cache[key], z)

    def jac(self, z):
        n_p = self.n_p
        base = self.fun(z)
        steps, plist = [], []
        for i in range(n_p):
            hstep = 1e-6 * max(abs(z[i]), 1.0)
            if z[i] + hstep > self.zhi[i]:
                hstep = -hstep
            zi = z.copy()
            zi[i] += hstep
            steps.append(hstep)
            plist.append(self.params_of(zi))
        self.nfev += 1
        runs = self.sim.run(plist)           # all perturbed models in one batched run
        J = np.empty((base.size, n_p + self.n_o))
        for i in range(n_p):
            zi = z.copy()
            zi[i] += steps[i]
            ri = self.residual_from({c: v[i] for c, v in runs.items()}, zi)
            J[:, i] = (ri - base) / steps[i]
        for j, c in enumerate(self.off_ch):
            col = np.zeros(base.size)
            start = self.channels.index(c) * self.N
            col[start:start + self.N] = 1.0
            J[:, n_p + j] = col
        return J


def _solve_passes(prob, z, zlo, zhi, sigma_given, passes, max_nfev, N):
    """Least squares, then the noise levels of the channels without a given sigma re-estimated
    from the residuals, until they change by less than 2 % or after ``passes`` passes.

    Updates ``prob.sig``; returns (the last solution, its z, its residual, the passes done).
    """
    channels, off_ch, n_p, meas = prob.channels, prob.off_ch, prob.n_p, prob.meas
    # Stop when the cost changes by less than ~1e-3 (χ² units once the weights are right): a
    # parameter change far below one standard error.
    ftol = max(1e-12, 2e-3 / (N * len(channels)))
    done = 0
    while True:
        done += 1
        sig = prob.sig
        sol = scipy.optimize.least_squares(prob.fun, z, jac=prob.jac, bounds=(zlo, zhi), method="trf",
                                           x_scale=1.0, max_nfev=max_nfev, xtol=1e-9, ftol=ftol)
        z = sol.x
        r = prob.fun(z)
        series = prob.cache[z.tobytes()]
        new_sig = dict(sig)
        for c in channels:
            if c in sigma_given:
                continue
            rc = series[c] - meas[c] + (z[n_p + off_ch.index(c)] * sig[c] if c in off_ch else 0.0)
            new_sig[c] = max(float(np.sqrt(np.mean(rc * rc))), 1e-300)
        change = max(abs(new_sig[c] / sig[c] - 1.0) for c in channels)
        if change < 0.02 or done == passes:
            return sol, z, r, done
        for j, c in enumerate(off_ch):          # keep the offsets' physical values
            z[n_p + j] *= sig[c] / new_sig[c]
        prob.sig = new_sig


def _covariance(jac, r, scales, offset_sigmas):
    """Covariance s² (JᵀJ)⁻¹ of the fit in physical units.

    Returns (covariance of the free parameters, standard errors of every unknown, correlation of
    the free parameters, degrees of freedom, s², whether JᵀJ is nearly singular).
    """
    J = np.asarray(jac, dtype=float)
    M, P = J.shape
    dof = M - P
    if dof <= 0:
        raise ValueError(f"record has {M} residuals, too few for {P} unknowns.")
    s2 = float(r @ r) / dof
    JtJ = J.T @ J
    try:
        cov_z = s2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError:
        cov_z = s2 * np.linalg.pinv(JtJ)
    rank_deficient = bool(np.linalg.cond(JtJ) > 1e14)
    n_p = len(scales)
    S = np.concatenate([scales, np.array(offset_sigmas, dtype=float)])
    cov = cov_z * np.outer(S, S)
    se_all = np.sqrt(np.maximum(np.diag(cov), 0.0))
    cov_p = cov[:n_p, :n_p]
    se_p = se_all[:n_p]
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_p / np.outer(se_p, se_p)
    return cov_p, se_all, corr, dof, s2, rank_deficient
