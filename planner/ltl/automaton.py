"""Symbolic progression automaton of an NNF formula: the engine behind :class:`Monitor`.

A *state* is the obligation on the rest of the trace (which must be non-empty): a monotone
Boolean function of *markers*, each marker an NNF subformula h meaning "the remaining trace
satisfies h". It is kept as a reduced ordered BDD over the markers (:mod:`planner.ltl.bdd`),
a canonical form, so equal obligations are equal states (ints) and the state space is finite;
conjunctions of disjunctions such as ``AND_r (F p_r | F q_r)`` stay linear in size.

Each subformula h has a fixed one-step expansion ``sym(h)``: a positive Boolean expression over
the current step's literals and markers ``X[g]`` / ``WX[g]`` (strong/weak next):
``F a = a | X[F a]``, ``G a = a & WX[G a]``, ``a U b = b | (a & X[a U b])``,
``a R b = b & (a | WX[a R b])``. Reading an observation resolves the literals; if the trace
ends there ``X[g]`` is false and ``WX[g]`` true (the value "if the trace ended now"), else both
become the marker g (the next state).

Deciding permanence over all finite continuations, where every atom may be True, False or
None at every step: every operator is monotone in the literals, so

* the obligation is *valid* iff it holds on the all-None continuations of every length (they
  make every literal false): a deterministic walk over finitely many states;
* it is *satisfiable* iff some two-valued continuation satisfies it (None is dominated by
  either value): a search over the progression graph that picks atom values lazily, only for
  atoms that occur with both polarities in the current step (an atom occurring with one
  polarity gets the value that makes that literal true, which dominates), so the 2^n
  valuations of n atoms are never enumerated for formulas like ``F(AND_r (p_r | q_r))``.

Both answers are exact. The satisfiability search has a work budget; past it the answer is
"unknown" and the monitor stays INCONCLUSIVE (never a wrong permanent verdict).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

from planner.ltl.ast import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Formula,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
    subformulas,
)
from planner.ltl.bdd import FALSE as B_FALSE
from planner.ltl.bdd import TRUE as B_TRUE
from planner.ltl.bdd import Bdd
from planner.ltl.expr import E_AND, E_F, E_LIT, E_OR, E_T, E_WXM, E_XM, Expressions

__all__ = ["Automaton", "State"]

State = int  # a BDD node of the automaton's manager: 0 false, 1 true
UNKNOWN = None  # answer of a search that ran out of budget


class Automaton(Expressions):
    """Progression automaton of one NNF formula (see the module docstring).

    Args:
        f: a formula in negation normal form (:func:`planner.ltl.nnf`).
        budget: work units (expression nodes visited) a satisfiability search may spend.
    """

    def __init__(self, f: Formula, *, budget: int = 200_000) -> None:
        super().__init__()
        self.budget = budget
        self.bdd = Bdd()
        self.nodes: list[Formula] = []
        node_id: dict[Formula, int] = {}
        atom_id: dict[Atom, int] = {}
        self.atom_keys: list[str] = []
        self.sym: list[int] = []
        for node in subformulas(f):
            node_id[node] = len(self.nodes)
            self.nodes.append(node)
            self.sym.append(self._expand(node, node_id, atom_id))
        self.root = node_id[f]
        self.initial: State = self.marker_state(self.root)
        self._marker_atoms = [tuple(sorted({a for a, _ in self.lits(e)})) for e in self.sym]
        self._state_atoms: dict[State, tuple[int, ...]] = {}
        self._valid: dict[State, bool | None] = {}
        self._sat: dict[State, tuple[bool | None, list[dict[int, bool]]]] = {}
        self._work = 0  # units spent by the current search (checked against the budget)
        self.work_done = 0  # units spent by every search so far: a machine-independent cost

    def _expand(self, node: Formula, node_id: dict[Formula, int], atom_id: dict) -> int:  # noqa: ANN001
        """One-step expansion of an NNF node (children already expanded)."""
        if isinstance(node, Const):
            return self.TRUE if node.value else self.FALSE
        if isinstance(node, Atom | Not):
            atom = node if isinstance(node, Atom) else node.arg
            if not isinstance(atom, Atom):
                raise ValueError(f"formula is not in NNF: {node}")
            if atom not in atom_id:
                atom_id[atom] = len(self.atom_keys)
                self.atom_keys.append(str(atom))
            return self.lit(atom_id[atom], isinstance(node, Atom))
        me = len(self.nodes) - 1
        if isinstance(node, And):
            return self.conj((self.sym[node_id[node.left]], self.sym[node_id[node.right]]))
        if isinstance(node, Or):
            return self.disj((self.sym[node_id[node.left]], self.sym[node_id[node.right]]))
        if isinstance(node, Next):
            return self._mk(E_XM, node_id[node.arg])
        if isinstance(node, WeakNext):
            return self._mk(E_WXM, node_id[node.arg])
        if isinstance(node, Eventually):
            return self.disj((self.sym[node_id[node.arg]], self._mk(E_XM, me)))
        if isinstance(node, Always):
            return self.conj((self.sym[node_id[node.arg]], self._mk(E_WXM, me)))
        if isinstance(node, Until):
            a, b = self.sym[node_id[node.left]], self.sym[node_id[node.right]]
            return self.disj((b, self.conj((a, self._mk(E_XM, me)))))
        if isinstance(node, Release):
            a, b = self.sym[node_id[node.left]], self.sym[node_id[node.right]]
            return self.conj((b, self.disj((a, self._mk(E_WXM, me)))))
        raise ValueError(f"formula is not in NNF: {node}")

    def marker_state(self, h: int) -> State:
        """The state "the rest satisfies node h" (constants folded)."""
        s = self.sym[h]
        if s == self.TRUE:
            return B_TRUE
        if s == self.FALSE:
            return B_FALSE
        return self.bdd.var(h)

    # ---- one concrete step ----------------------------------------------------------------
    def state_atoms(self, state: State) -> tuple[int, ...]:
        """Atom ids whose value at the next step matters for ``state``."""
        found = self._state_atoms.get(state)
        if found is None:
            markers = self.bdd.support(state)
            found = tuple(sorted({a for h in markers for a in self._marker_atoms[h]}))
            self._state_atoms[state] = found
        return found

    def _resolve(self, e: int, value, memo: dict) -> tuple[bool, State]:  # noqa: ANN001
        """(value if the trace ends here, next state otherwise) of expression ``e``.

        ``value(atom id, positive) -> bool`` gives the literals; it is called only for
        expressions that still contain literals.
        """
        got = memo.get(e)
        if got is not None:
            return got
        k = self._kind[e]
        if self._pure[e]:  # propositional: a plain, short-circuiting truth value
            v = self._prop(e, value)
            out = (v, B_TRUE if v else B_FALSE)
        elif k == E_T:
            out = (True, B_TRUE)
        elif k == E_F:
            out = (False, B_FALSE)
        elif k == E_LIT:
            v = value(*self._data[e])
            out = (v, B_TRUE if v else B_FALSE)
        elif k in (E_XM, E_WXM):
            out = (k == E_WXM, self.marker_state(self._data[e]))
        elif k == E_AND:
            fin, nxt = True, B_TRUE
            for c in self._data[e]:
                cf, cn = self._resolve(c, value, memo)
                fin, nxt = fin and cf, self.bdd.conj(nxt, cn)
            out = (fin, nxt)
        else:
            fin, nxt = False, B_FALSE
            for c in self._data[e]:
                cf, cn = self._resolve(c, value, memo)
                fin, nxt = fin or cf, self.bdd.disj(nxt, cn)
            out = (fin, nxt)
        memo[e] = out
        return out

    def step(self, state: State, values: Mapping[int, bool | None]) -> tuple[bool, State]:
        """Read one observation (atom id -> True/False/None) in ``state``.

        Returns:
            (whether the trace read so far satisfies the formula if it ends here,
            the obligation on the rest if it does not end here).
        """

        def value(atom: int, positive: bool) -> bool:
            v = values.get(atom)
            return v is positive  # None satisfies neither literal

        memo: dict = {}
        done: dict[int, tuple[bool, State]] = {B_FALSE: (False, B_FALSE), B_TRUE: (True, B_TRUE)}
        nodes, bdd = self.bdd.nodes, self.bdd

        def walk(n: int) -> tuple[bool, State]:
            # monotone Shannon expansion: f = lo | (marker & hi)
            got = done.get(n)
            if got is None:
                h, lo, hi = nodes[n]
                fl, nl = walk(lo)
                fh, nh = walk(hi)
                fv, nv = self._resolve(self.sym[h], value, memo)
                got = done[n] = (fl or (fv and fh), bdd.disj(nl, bdd.conj(nv, nh)))
            return got

        return walk(state)

    # ---- validity: the all-None continuations ---------------------------------------------
    def _none_chain(self, state: State, limit: int) -> tuple[list[tuple[State, bool]], State]:
        chain: list[tuple[State, bool]] = []
        seen: set[State] = set()
        s = state
        while s not in self._valid and s not in seen and len(chain) < limit:
            seen.add(s)
            fin, nxt = self.step(s, {})
            chain.append((s, fin))
            s = nxt
        return chain, s

    def valid(self, state: State, *, limit: int = 10_000) -> bool | None:
        """Whether every non-empty finite continuation (three-valued) satisfies ``state``."""
        if state in self._valid:
            return self._valid[state]
        chain, end = self._none_chain(state, limit)
        if end in self._valid:
            tail = self._valid[end]
        elif any(s == end for s, _ in chain):
            start = next(i for i, (s, _) in enumerate(chain) if s == end)
            tail = all(fin for _, fin in chain[start:])
        else:
            return UNKNOWN  # chain longer than the limit (not seen in practice)
        acc = tail
        for s, fin in reversed(chain):
            acc = None if acc is None else (acc and fin)
            self._valid[s] = acc
        return acc

    def invalid_witness(self, state: State) -> int | None:
        """Length of an all-None continuation that falsifies ``state`` (None if valid)."""
        s = state
        for length in range(1, 10_001):
            fin, s = self.step(s, {})
            if not fin:
                return length
            if self.valid(s):
                return None
        return None

    # ---- satisfiability: lazy search over the progression graph ---------------------------
    def _subst(self, e: int, assign: Mapping[int, bool], memo: dict) -> int:
        got = memo.get(e)
        if got is not None:
            return got
        self._work += 1
        k = self._kind[e]
        if k == E_LIT:
            atom, positive = self._data[e]
            out = (
                e if atom not in assign else (self.TRUE if assign[atom] is positive else self.FALSE)
            )
        elif k in (E_AND, E_OR) and any(a in assign for a, _ in self.lits(e)):
            parts = [self._subst(c, assign, memo) for c in self._data[e]]
            out = self.conj(parts) if k == E_AND else self.disj(parts)
        else:
            out = e
        memo[e] = out
        return out

    def state_expr(self, state: State) -> int:
        """The one-step expansion of a state: each marker h replaced by sym(h)."""
        done: dict[int, int] = {B_FALSE: self.FALSE, B_TRUE: self.TRUE}

        def walk(n: int) -> int:
            got = done.get(n)
            if got is None:
                h, lo, hi = self.bdd.nodes[n]
                got = done[n] = self.disj((walk(lo), self.conj((self.sym[h], walk(hi)))))
            return got

        return walk(state)

    def satisfiable(self, state: State) -> tuple[bool | None, list[dict[int, bool]]]:
        """Whether some non-empty finite continuation satisfies ``state``.

        Returns:
            (True, witness) with the witness a list of observations (atom id -> bool; atoms not
            listed may take any value), (False, []) when unsatisfiable, or (None, []) when the
            work budget ran out.
        """
        if state in self._sat:
            return self._sat[state]
        result = self._search(state)
        self.work_done += self._work
        self._sat[state] = result
        return result

    def _search(self, start: State) -> tuple[bool | None, list[dict[int, bool]]]:
        if start == B_FALSE:
            return False, []
        if start == B_TRUE:
            return True, [{}]
        parent: dict[State, tuple[State | None, dict[int, bool]]] = {start: (None, {})}
        queue = deque([start])
        done_exprs: set[int] = set()
        self._work = 0

        def path_to(state: State, last: dict[int, bool]) -> list[dict[int, bool]]:
            steps = [last]
            while True:
                prev, assign = parent[state]
                if prev is None:
                    break
                steps.append(assign)
                state = prev
            return steps[::-1]

        while queue:
            state = queue.popleft()
            stack: list[tuple[int, dict[int, bool]]] = [(self.state_expr(state), {})]
            while stack:
                e, assign = stack.pop()
                self._work += 1
                if self._work > self.budget:
                    return UNKNOWN, []
                if e in done_exprs or e == self.FALSE:
                    continue
                done_exprs.add(e)
                lits = self.lits(e)
                if not lits:  # only markers left: a leaf
                    fin, nxt = self._resolve(e, lambda a, p: False, {})
                    if fin:
                        return True, path_to(state, assign)
                    if nxt != B_FALSE and nxt not in parent:
                        parent[nxt] = (state, assign)
                        queue.append(nxt)
                    continue
                polarity: dict[int, set[bool]] = {}
                for atom, positive in lits:
                    polarity.setdefault(atom, set()).add(positive)
                pure = {a: next(iter(p)) for a, p in polarity.items() if len(p) == 1}
                if pure:  # one polarity only: making that literal true dominates
                    stack.append((self._subst(e, pure, {}), {**assign, **pure}))
                    continue
                atom = min(polarity)
                for v in (False, True):
                    stack.append((self._subst(e, {atom: v}, {}), {**assign, atom: v}))
        return False, []

    # ---- the successor states, for enumerating the reachable automaton ---------------------
    def successors(self, state: State, *, budget: int = 100_000) -> set[State] | None:
        """Every state one observation can lead to from ``state`` (each atom True, False or
        None), or None when the enumeration needs more than ``budget`` expression nodes.
        """
        found: set[State] = set()
        seen: set[int] = set()
        stack = [self.state_expr(state)]
        while stack:
            e = stack.pop()
            if e in seen:
                continue
            seen.add(e)
            if len(seen) > budget:
                return None
            lits = self.lits(e)
            if not lits:
                found.add(self._resolve(e, lambda a, p: False, {})[1])
                continue
            atom = min(a for a, _ in lits)
            for v in (True, False, None):  # None makes both literals of the atom false
                stack.append(self._subst(e, {atom: v}, {}))  # type: ignore[dict-item]
        return found
