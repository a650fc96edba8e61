"""Names for the two bitmask ``int``s that flow through the pipeline (``NewType``: no
runtime cost, one meaning per name for readers and type checkers).

``State``: a grounded task state; bit ``i`` set when atom ``i`` holds (``grounding``).
``DoneSet``: the steps done so far; bit ``i`` set when vocabulary step ``i`` is done
(``policies.bank.StepVocab``).
"""

from typing import NewType

State = NewType("State", int)
DoneSet = NewType("DoneSet", int)

__all__ = ["DoneSet", "State"]
