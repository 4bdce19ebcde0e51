"""Change detection between surveys of the same roads: which signs stayed, moved, were replaced,
added or removed (and which the other survey never had in view: unsurveyed; or detected but
did not map: unconfirmed). docs/changes.md.

Public API: :func:`signhunter.changes.stage.detect_changes` (two ``signs`` tables in, a
``changes`` table out), :class:`~signhunter.changes.config.ChangesConfig`,
:func:`signhunter.changes.scoring.score_changes` (against a synthetic world's truth) and
:func:`signhunter.changes.years.run_years` (``signhunter run`` over a folder of yearly surveys).
"""
