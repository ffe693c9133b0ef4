"""Time simulation: :mod:`.simulation` (python-control, the reference), :mod:`.sampling`
(RK4, ZOH, sampled blocks), :mod:`.metrics`, :mod:`.batch` (vectorized front end) and
its engines, :mod:`.shaped` (a loop driven by a shaped reference).

Imports the loops, controllers, plant and base layer.
"""
