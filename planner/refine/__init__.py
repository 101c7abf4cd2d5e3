"""The refinement loop's view of the lattice: atom values, open literals, round problems.

``planner.solve`` drives the rounds; :class:`Abstraction` builds each round's optimistic and
pessimistic problems and says what to refine; ``certificate`` turns a plan into a result.
"""

from planner.refine.abstraction import Abstraction, Work

__all__ = ["Abstraction", "Work"]
