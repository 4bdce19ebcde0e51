"""Condense: one geolocated sign per stitched track (FOI, weighted average, triangulation, MRF),
each with a learned confidence, the doubtful ones dropped (by count, by confidence, or none).

Public API: :func:`signhunter.condense.stage.condense`, :class:`CondenseConfig`,
:func:`signhunter.condense.methods.get_condenser`.
"""
