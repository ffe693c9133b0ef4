"""The plant: link parameters (:mod:`.params`), the clamped beam's assumed modes
(:mod:`.beam`) and the Lagrange model of the rotating link (:mod:`.model`).

Imports only the base layer (vocabulary, validation). Nothing here knows of controllers.
"""
