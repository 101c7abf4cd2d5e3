"""The environment's reward: the formula's verdict (``sparse``) plus, as an option, potential-
based shaping from the formula's automaton (``automaton``). docs/running.md, "Rewards", gives
the formula; this module is its one implementation, used by both environment forms.

Per control step t (after the step's monitor tick and, at the step limit, after the trace was
closed with ``Monitor.finish()``):

* formula part ``v_t``: +1 at the step where the verdict becomes SATISFIED, -1 where it
  becomes VIOLATED *before* the end of the trace (a permanent early verdict), 0 when it becomes
  VIOLATED only because the trace ended at the step limit (the run did not finish the task,
  it did not break it); paid at most once per episode;
* ``automaton`` adds ``F_t = gamma * Phi_t - Phi_(t-1)`` with ``Phi = planner.ltl.progress
  .potential`` (``-d / (1 + d)``, d the ticks still needed: 0 accepting, -1 rejecting sink)
  and ``Phi_t = 0`` at the last step of an agent's episode, so the discounted shaping sums to
  ``-Phi_0`` over every episode and optimal policies are kept (Ng, Harada, Russell 1999) for
  an agent that discounts by ``gamma`` (the default 1: the episode's plain sum is ``-Phi_0``);
  an unknown potential (search budget spent) repeats the last one;
* ``collision_penalty`` is subtracted at the step where the agent collides.
"""

from __future__ import annotations

from collections.abc import Mapping

from planner.ltl import Monitor, Verdict
from planner.ltl.progress import potential


class EpisodeReward:
    """The reward state of one episode (formula verdict paid, last potentials).

    Args:
        kind: ``sparse`` or ``automaton``.
        gamma: discount of the shaping term.
        collision_penalty: subtracted from a colliding agent's reward (>= 0).
    """

    def __init__(self, kind: str, *, gamma: float, collision_penalty: float) -> None:
        self.kind = kind
        self.gamma = gamma
        self.collision_penalty = collision_penalty
        self.formula = 0.0
        self.phi = self.prev = 0.0
        self._paid: set[Verdict] = set()

    def reset(self, monitor: Monitor) -> None:
        """Start an episode at the monitor's first tick."""
        self._paid = set()
        self.formula = 0.0
        phi = potential(monitor)
        self.phi = self.prev = 0.0 if phi is None else phi

    def tick(self, monitor: Monitor, *, closed: bool) -> None:
        """Read the monitor after a step (``closed``: this step's ``finish()`` decided the
        verdict, i.e. the step limit ended a trace that was still INCONCLUSIVE).
        """
        verdict, self.formula = monitor.verdict, 0.0
        if verdict is not Verdict.INCONCLUSIVE and verdict not in self._paid:
            self._paid.add(verdict)
            if verdict is Verdict.SATISFIED:
                self.formula = 1.0
            elif not closed:
                self.formula = -1.0
        if self.kind != "automaton":  # the potentials are not paid: not computed
            return
        phi = potential(monitor)
        self.prev, self.phi = self.phi, self.phi if phi is None else phi

    def reward(self, *, ended: bool, collided: bool) -> float:
        """One agent's reward for the step (``ended``: its episode ends with this step)."""
        r = self.formula
        if self.kind == "automaton":
            r += (0.0 if ended else self.gamma * self.phi) - self.prev
        if collided:
            r -= self.collision_penalty
        return float(r)

    def outcomes(
        self, live: list[str], hits: Mapping[str, str], *, truncate: bool, decided: bool
    ) -> tuple[dict[str, float], dict[str, bool], dict[str, bool]]:
        """Each live agent's reward, termination (a collision in ``hits``, or ``decided``:
        a permanent verdict ends the episode) and truncation (``truncate``: the step limit).
        """
        if not hits and not truncate and not decided:  # every agent goes on: one reward
            r = self.reward(ended=False, collided=False)
            return dict.fromkeys(live, r), dict.fromkeys(live, False), dict.fromkeys(live, False)
        rew, term, trunc = {}, {}, {}
        for a in live:
            term[a] = a in hits or decided
            trunc[a] = truncate and not term[a]
            rew[a] = self.reward(ended=term[a] or trunc[a], collided=a in hits)
        return rew, term, trunc
