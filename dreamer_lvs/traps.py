"""Transient traps (paper Definitions 1 and 2) and trajectory-level cycle detection."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components


@dataclass(frozen=True)
class TrapReport:
    """Traps of one deterministic policy.

    Attributes:
        traps: closed SCCs of the policy graph without terminal states (Definition 2),
            each a frozenset of state indices.
        transient: the traps some other action could leave (transient traps).
        reachable: ``(S,)`` bool, the states of the policy graph (Definition 1).
    """

    traps: tuple[frozenset[int], ...]
    transient: tuple[frozenset[int], ...]
    reachable: np.ndarray

    @property
    def transient_states(self) -> frozenset[int]:
        """Every state inside some transient trap."""
        return frozenset().union(*self.transient) if self.transient else frozenset()

    @property
    def has_transient_trap(self) -> bool:
        return bool(self.transient)


def policy_graph(
    P: np.ndarray, policy: np.ndarray, start: int | None = None
) -> tuple[csr_matrix, np.ndarray]:
    """Policy graph of a deterministic policy (Definition 1).

    Args:
        P: ``(S, A, S)`` transition probabilities (zero rows at terminal states).
        policy: ``(S,)`` int action per state.
        start: start state; the graph holds the states reachable from it. ``None`` keeps
            every state (the policy drawn over the whole map, as in Fig. 9(a)).

    Returns:
        adjacency: ``(S, S)`` sparse, edge ``s -> s'`` where ``P[s, policy[s], s'] > 0``
            (restricted to the reachable states).
        reachable: ``(S,)`` bool.
    """
    num_states = P.shape[0]
    p_pol = P[np.arange(num_states), np.asarray(policy)]  # (S, S)
    adjacency = csr_matrix(p_pol > 0)
    reachable = np.ones(num_states, dtype=bool)
    if start is not None:
        order = breadth_first_order(adjacency, start, directed=True, return_predecessors=False)
        reachable = np.zeros(num_states, dtype=bool)
        reachable[order] = True
        keep = csr_matrix(np.diag(reachable.astype(np.int8)))
        adjacency = keep @ adjacency @ keep
    return adjacency.astype(bool).tocsr(), reachable


def shortest_paths(
    P: np.ndarray, start: int, terminal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Breadth-first tree of shortest paths from ``start`` along each action's most likely
    successor (the intended move), not expanding terminal states.

    Args:
        P: ``(S, A, S)`` transition probabilities.
        start: the root state.
        terminal: ``(S,)`` bool.

    Returns:
        parent: ``(S,)`` int, the state before each state on its path (-1 at the root and
            at unreached states).
        action: ``(S,)`` int, the action taken in ``parent`` (-1 where no parent).
        depth: ``(S,)`` int, the path length (0 at the root, -1 where unreached).
    """
    num_states = P.shape[0]
    intended = P.argmax(-1)  # (S, A): most likely successor of each action
    moves = P.max(-1) > 0  # (S, A): terminal rows are all zero
    parent = np.full(num_states, -1)
    action = np.full(num_states, -1)
    depth = np.full(num_states, -1)
    depth[start] = 0
    frontier = [start]
    while frontier:
        nxt = []
        for s in frontier:
            if terminal[s] and s != start:
                continue
            for a in np.flatnonzero(moves[s]):
                t = int(intended[s, a])
                if depth[t] < 0:
                    depth[t], parent[t], action[t] = depth[s] + 1, s, a
                    nxt.append(t)
        frontier = nxt
    return parent, action, depth


def paths_to(parent: np.ndarray, action: np.ndarray, depth: np.ndarray, states) -> tuple:
    """The paths of a breadth-first tree (``shortest_paths``, ``policy_paths``) to ``states``.

    Returns:
        paths: ``(N, T + 1)`` int, the states of each path from the root, padded with 0.
        actions: ``(N, T)`` int, the action taken after each step, padded with 0.
        ends: ``(N,)`` int, each path's length (0 for the root and for unreached states,
            whose path is the state alone).
    """
    states = np.asarray(states, dtype=np.int64)
    ends = np.maximum(depth[states], 0)  # (N,)
    horizon = int(ends.max()) if len(states) else 0
    paths = np.zeros((len(states), horizon + 1), dtype=np.int64)
    acts = np.zeros((len(states), max(horizon, 1)), dtype=np.int64)
    for i, s in enumerate(states):
        node = int(s)
        for t in range(ends[i], 0, -1):
            paths[i, t], acts[i, t - 1] = node, action[node]
            node = int(parent[node])
        paths[i, 0] = node
    return paths, acts, ends


def policy_paths(
    P: np.ndarray, start: int, terminal: np.ndarray, greedy
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Breadth-first tree of the states a policy with memory reaches from ``start``.

    The policy's action in a state depends on the path that led there, so each state is
    read once, at the end of the first path the policy itself takes to it: level by
    level, ``greedy`` gives the action at the end of every frontier path, and every
    successor that action can have (slips included) not yet reached joins the next level,
    through the most probable of its same-length paths. Terminal states are not expanded.

    Args:
        P: ``(S, A, S)`` transition probabilities.
        start: the root state.
        terminal: ``(S,)`` bool.
        greedy: ``greedy(paths (N, T+1), actions (N, T), ends (N,)) -> (N,)`` actions at
            the path ends (``Agent.greedy_actions_along`` with the observations bound).

    Returns:
        parent, action, depth: as :func:`shortest_paths`, over the reached states.
        policy: ``(S,)`` int, the action read at each reached non-terminal state; -1
            at terminal and unreached states.
    """
    num_states = P.shape[0]
    parent = np.full(num_states, -1)
    action = np.full(num_states, -1)
    depth = np.full(num_states, -1)
    policy = np.full(num_states, -1)
    prob = np.zeros(num_states)  # probability of each state's path under its actions
    depth[start], prob[start] = 0, 1.0
    frontier = [start]
    while frontier:
        open_ = [s for s in frontier if not (terminal[s] and s != start)]
        if not open_:
            break
        acts = np.asarray(greedy(*paths_to(parent, action, depth, open_)), dtype=np.int64)
        best: dict[int, float] = {}
        for s, a in zip(open_, acts, strict=True):
            policy[s] = a
            for t in np.flatnonzero(P[s, a] > 0):
                t, p = int(t), prob[s] * float(P[s, a, t])
                if depth[t] >= 0 and t not in best:
                    continue  # reached at an earlier level
                if p > best.get(t, -1.0):
                    best[t] = p
                    depth[t], parent[t], action[t], prob[t] = depth[s] + 1, s, a, p
        frontier = sorted(best)
    return parent, action, depth, policy


def find_traps(
    P: np.ndarray, policy: np.ndarray, terminal: np.ndarray, start: int | None = None
) -> TrapReport:
    """Traps and transient traps of a deterministic policy (Definition 2).

    A trap is a maximal strongly connected component of the policy graph with no edge
    leaving it and no terminal (goal or death) state in it. It is transient when some state
    in it has an action (any action) that reaches a state outside it.

    Args:
        P: ``(S, A, S)`` transition probabilities.
        policy: ``(S,)`` greedy action per state.
        terminal: ``(S,)`` bool, states where episodes end.
        start: start state (policy graph = states reachable from it), or None for all states.
    """
    adjacency, reachable = policy_graph(P, policy, start)
    _, labels = connected_components(adjacency, directed=True, connection="strong")
    coo = adjacency.tocoo()
    exits = np.zeros(labels.max() + 1, dtype=bool)  # component has an edge out of it
    exits[labels[coo.row[labels[coo.row] != labels[coo.col]]]] = True
    traps, transient = [], []
    for comp in np.unique(labels[reachable]):
        members = np.flatnonzero((labels == comp) & reachable)
        if exits[comp] or terminal[members].any():
            continue
        trap = frozenset(int(s) for s in members)
        traps.append(trap)
        outside = np.ones(P.shape[0], dtype=bool)
        outside[members] = False
        if (P[members][:, :, outside] > 0).any():
            transient.append(trap)
    return TrapReport(tuple(traps), tuple(transient), reachable)


def held_states(
    P: np.ndarray,
    terminal: np.ndarray,
    trap: frozenset[int],
    depth: np.ndarray,
    horizon: int,
    begin,
    step,
    R: np.ndarray | None = None,
    cap: int = 8,
    min_visits: int = 3,
) -> frozenset[int]:
    """The trap states from which a policy with memory, arriving there with its own
    history, can end the episode in a closed cycle.

    :func:`policy_paths` reads the action of a state once, at the end of the first path
    that reaches it; a recurrent agent may act otherwise on its next visit, so a trap of
    that one-action-per-state policy may be a detour it leaves, or it may leave the trap
    only to loop somewhere else. From each trap state, at its first arrival, the policy
    goes on with its history through the exact model to the time limit, branching over
    the successors of its actions (the most probable ``cap`` continuations per state); a
    continuation that reaches a terminal state ends there. The state is held when some
    continuation, at the time limit, ends in a closed cycle (:func:`detect_cycle` on its
    states from the trap state on: the last state visited ``min_visits`` times since the
    last reward).

    Args:
        P: ``(S, A, S)`` transition probabilities.
        terminal: ``(S,)`` bool, states where episodes end.
        trap: the states to check (the transient states of ``find_traps``).
        depth: ``(S,)`` the step of each state's first arrival (``policy_paths``).
        horizon: the episode's time limit (actions per episode).
        begin: ``begin(states (N,)) -> (carry, actions (N,))``, the policy's memory and
            action at each state's first arrival.
        step: ``step(carry, rows (N,), actions (N,), states (N,)) -> (carry, actions)``:
            the memory of ``rows``, after ``actions`` led to ``states``, and the actions
            there.
        R: ``(S, A, S)`` rewards (None: none but at terminal states).
        cap: continuations kept per trap state at each step, the most probable first.
        min_visits: visits of the last state that make a closed cycle (``detect_cycle``).

    Returns:
        The held states (a subset of ``trap``).
    """
    origin = np.array(sorted(trap), dtype=np.int64)  # (N,) each branch's trap state
    if not len(origin):
        return frozenset()
    where = origin.copy()  # (N,) current state of each branch
    left = horizon - depth[origin]  # (N,) actions the episode has left
    prob = np.ones(len(origin))
    keys = [[int(s)] for s in origin]  # states of each branch since its trap state
    rewards: list[list[float]] = [[] for _ in origin]
    carry, acts = begin(origin)
    held: set[int] = set()

    def settle(done):  # branches at the time limit
        for i in np.flatnonzero(done):
            if detect_cycle(keys[i], rewards[i], True, min_visits) is not None:
                held.add(int(origin[i]))

    settle(left <= 0)
    live = left > 0
    while live.any():
        rows, nxt, p = [], [], []
        for i in np.flatnonzero(live):
            for t in np.flatnonzero(P[where[i], acts[i]] > 0):
                if not terminal[t]:
                    rows.append(i), nxt.append(int(t))
                    p.append(prob[i] * P[where[i], acts[i], t])
        if not rows:
            break
        rows, nxt, p = np.array(rows), np.array(nxt), np.array(p)
        keep = np.zeros(len(rows), dtype=bool)
        for o in np.unique(origin[rows]):  # the most probable continuations of each state
            mine = np.flatnonzero(origin[rows] == o)
            keep[mine[np.argsort(-p[mine], kind="stable")[:cap]]] = True
        rows, nxt, p = rows[keep], nxt[keep], p[keep]
        gain = np.zeros(len(rows)) if R is None else R[where[rows], acts[rows], nxt]
        keys = [[*keys[r], int(t)] for r, t in zip(rows, nxt, strict=True)]
        rewards = [[*rewards[r], float(g)] for r, g in zip(rows, gain, strict=True)]
        carry, acts = step(carry, rows, acts[rows], nxt)
        origin, where, prob, left = origin[rows], nxt, p, left[rows] - 1
        settle(left <= 0)
        live = (left > 0) & ~np.isin(origin, list(held))
    return frozenset(held)


def detect_cycle(
    keys: Sequence[Hashable], rewards: Sequence[float], truncated: bool, min_visits: int = 3
) -> list[Hashable] | None:
    """Closed cycle at the end of an episode, for worlds without an exact model.

    An episode ends in a closed cycle when it ran into the time limit (``truncated``) and,
    after its last rewarded step, its final state was visited at least ``min_visits`` times:
    the agent kept coming back to where it ended without earning anything.

    Args:
        keys: ``T + 1`` revisit keys ``s_0 .. s_T`` (or ``T``; the last key is the end state).
        rewards: ``T`` rewards.
        truncated: whether the episode ended at the time limit.
        min_visits: visits of the final state in the reward-free tail that make a cycle.

    Returns:
        The keys of the cycle (from the previous visit of the final state to the end), or
        None when the episode does not end in one.
    """
    if not truncated or not keys:
        return None
    rewards = np.asarray(rewards, dtype=np.float64)
    rewarded = np.flatnonzero(rewards != 0)
    # key index i is the state after reward i - 1; the tail starts after the last reward.
    tail_start = int(rewarded[-1]) + 1 if rewarded.size else 0
    tail = list(keys[tail_start:])
    final = tail[-1] if tail else None
    visits = [i for i, key in enumerate(tail) if key == final]
    if len(visits) < min_visits:
        return None
    return tail[visits[-2] :]
