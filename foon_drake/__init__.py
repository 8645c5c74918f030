"""foon-drake: learn assembly tasks from non-expert demonstrations (FOON) and run them on a YuMi.

Layers (data flows one way):

* :mod:`foon_drake.foon` - the task level: demonstrations, subgraphs, merging, weights,
  retrieval and execution order. Pure Python + networkx, no Drake import.
* :mod:`foon_drake.workcell` - the YuMi, workbench, stock zone and grid in Drake.
* :mod:`foon_drake.motion` - motion nodes to time-optimal, collision-checked trajectories.
* :mod:`foon_drake.execute` - Drake Diagram simulation, Meshcat, recordings and reports.
"""

import logging

from foon_drake.errors import FoonError, InputError

__version__ = "0.1.0"
__all__ = ["FoonError", "InputError", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
