"""The condense methods by name: the paper's four (frame of interest, weighted average,
triangulation, MRF), each behind the :class:`~signhunter.condense.base.Condenser` protocol.

:data:`CONDENSERS` is the registry (its order is the one shown in help texts);
:func:`get_condenser` answers an unknown name with "expected one of ...".
"""

from __future__ import annotations

from signhunter.condense.base import Condenser
from signhunter.condense.foi import FrameOfInterest
from signhunter.condense.mrf import MarkovRandomField
from signhunter.condense.triangulation import Triangulation
from signhunter.condense.weighted import WeightedAverage
from signhunter.errors import unknown_name

CONDENSERS: dict[str, type] = {
    c.name: c for c in (FrameOfInterest, WeightedAverage, Triangulation, MarkovRandomField)
}


def condenser_names() -> tuple[str, ...]:
    return tuple(CONDENSERS)


def get_condenser(name: str) -> Condenser:
    """The condense method called ``name``; an unknown name raises 'expected one of ...'."""
    try:
        return CONDENSERS[name]()
    except KeyError:
        raise unknown_name("condense method", name, condenser_names()) from None
