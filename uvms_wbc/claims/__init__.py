"""The paper's Sec. 5 claims as measured statements: :mod:`~uvms_wbc.claims.statements` (the claims as data),
:mod:`~uvms_wbc.claims.quantities` (per-run numbers from a run's arrays), :mod:`~uvms_wbc.claims.stats`
(intervals and verdicts), :mod:`~uvms_wbc.claims.evaluate` (the sweeps over seeds and the report) and
:mod:`~uvms_wbc.claims.maps` (where a failing claim holds: two-parameter maps). ``uvms-wbc claims`` runs them.
"""
