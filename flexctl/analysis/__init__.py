"""Linear analysis: :mod:`.pole_zero` (transfer functions, the pole/zero table, ``flexctl
analyze``), :mod:`.zeros` (transmission zeros, minimum phase), :mod:`.offset` (the literal
law's final error in closed form).

``flexctl.analysis`` was a module before 0.2; its names are re-exported here.
"""

from .pole_zero import OUTPUTS, AnalysisResult, analyze, channel_tf, parse_modes, pole_zero_table

__all__ = ["channel_tf", "pole_zero_table", "analyze", "AnalysisResult", "parse_modes", "OUTPUTS"]
