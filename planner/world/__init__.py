"""World stage: a scene's obstacles as geometry (collision, containment, exact segments, rays).

:class:`World` (:mod:`planner.world.world`) answers every geometric query of the later stages;
it builds on the solids of :mod:`planner.world.shapes` and :mod:`planner.world.terrain`, the
float64 clipping kernels of :mod:`planner.world.segments` and the embree caster of
:mod:`planner.world.raycast`. Depends on :mod:`planner.core` only.
"""

from planner.world.world import Occupancy, World

__all__ = ["Occupancy", "World"]
