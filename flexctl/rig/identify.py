r"""From a measured record to the model: identify a flexible link.

Three tools, each a step a lab takes with a real link (motor, beam, encoder, tip sensor or
strain gauge) before it designs on the model:

- :func:`free_vibration` — natural frequency and damping ratio of the dominant mode(s) of a
  free-decay record ("pluck the tip, record the deflection"): FFT peak picking, refined by a
  least-squares fit of damped sinusoids, with standard errors; the classical logarithmic
  decrement as a cross-check.
- :func:`invert_frequency` — one physical parameter (by default EI) from one measured natural
  frequency, by one root find on :func:`flexctl.exact_frequencies`.
- :func:`fit_link` — the :class:`~flexctl.LinkParams` that make the model's response to the
  measured torque match the measured channels (hub angle and any of tip deflection, tip
  position, tip acceleration, strain or curvature at a stated x), by
  ``scipy.optimize.least_squares``, with bounds, standard errors and correlations from the
  Jacobian, and a report (residual RMS per channel, a fit figure).

Records are :class:`RigRecord` objects: a time vector and named channels in SI units, read from
and written to CSV with the units in the header (``time [s],tau [N m],theta [rad],w_tip [mm]``).

The model is never re-implemented here: :func:`fit_link` drives the links' own right-hand side
(:func:`flexctl.plant.model.link_state_derivative`, on a batch of models stacked with
:func:`flexctl.plant.model.stack_link_arrays`, the arrays of :func:`flexctl.simulate_batch`) with the
recorded torque, stepping with :func:`flexctl.sampling.rk4_step` (or exactly,
:func:`flexctl.sampling.zoh_step`, for the linear model); the finite-difference Jacobian is one
batched run of all the perturbed models.

The four concerns live in their own modules, re-exported here (``flexctl.rig.identify`` and every
``flexctl.<name>`` keep working): :mod:`flexctl.rig.pluck` (free vibration),
:mod:`flexctl.rig.inversion` (frequency inversion), :mod:`flexctl.rig.records` (:class:`RigRecord`)
and :mod:`flexctl.rig.fit` (:func:`fit_link`, :class:`LinkFit`).
"""

from .fit import FITTABLE, LinkFit, fit_link
from .inversion import FrequencyInversion, invert_frequency
from .pluck import FreeVibration, LogDecrement, free_vibration
from .records import CHANNELS, UNITS, RigRecord

__all__ = [
    "free_vibration",
    "FreeVibration",
    "LogDecrement",
    "invert_frequency",
    "FrequencyInversion",
    "RigRecord",
    "CHANNELS",
    "UNITS",
    "FITTABLE",
    "fit_link",
    "LinkFit",
]
