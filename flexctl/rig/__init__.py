"""From model to rig: :mod:`.identify` (fit the link to measured records) and
:mod:`.codegen` (export the controllers to C and run them against the model).
"""
