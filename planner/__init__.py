"""The planner: scene -> world -> visibility lattice -> SMT plan, validated (no simulator).

Stage packages, bottom to top: :mod:`planner.core` (errors, geometry, scene model),
:mod:`planner.world` and :mod:`planner.ltl`, :mod:`planner.scene`, :mod:`planner.visibility`
and :mod:`planner.smt`, :mod:`planner.lattice`; at the top :mod:`planner.plan` (the plan file),
:mod:`planner.validate` and :mod:`planner.solve` (the refinement loop). ``docs/internals.md``
draws the allowed imports.
"""
