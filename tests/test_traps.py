"""Tests for dreamer_lvs.traps: traps of hand-built MDPs and trajectory cycle detection."""

from __future__ import annotations

import numpy as np
import pytest

from dreamer_lvs.traps import detect_cycle, find_traps, policy_graph


def mdp(num_states: int, edges: dict[tuple[int, int], dict[int, float]]) -> np.ndarray:
    """``(S, 2, S)`` transition array from ``{(s, a): {s': p}}``; missing rows stay zero."""
    P = np.zeros((num_states, 2, num_states))
    for (s, a), row in edges.items():
        for nxt, p in row.items():
            P[s, a, nxt] = p
    return P


# States 0 and 1 swap under action 0; action 1 from 0 reaches the goal 2, from 1 stays.
TWO_CYCLE = mdp(3, {(0, 0): {1: 1}, (1, 0): {0: 1}, (0, 1): {2: 1}, (1, 1): {1: 1}})
TWO_CYCLE_TERMINAL = np.array([False, False, True])


def test_two_cycle_is_a_transient_trap():
    report = find_traps(TWO_CYCLE, np.array([0, 0, 0]), TWO_CYCLE_TERMINAL, start=0)
    assert report.traps == (frozenset({0, 1}),)
    assert report.transient == (frozenset({0, 1}),)
    assert report.has_transient_trap
    assert report.transient_states == frozenset({0, 1})
    np.testing.assert_array_equal(report.reachable, [True, True, False])


def test_policy_reaching_the_goal_has_no_trap():
    report = find_traps(TWO_CYCLE, np.array([1, 0, 0]), TWO_CYCLE_TERMINAL, start=0)
    assert report.traps == () and report.transient == ()
    assert not report.has_transient_trap
    assert report.transient_states == frozenset()
    np.testing.assert_array_equal(report.reachable, [True, False, True])


def test_path_through_other_state_to_goal_has_no_trap():
    # From 1: action 0 to 0; from 0: action 1 to the goal.
    report = find_traps(TWO_CYCLE, np.array([1, 0, 0]), TWO_CYCLE_TERMINAL, start=1)
    assert report.traps == ()
    np.testing.assert_array_equal(report.reachable, [True, True, True])


def test_closed_cycle_is_a_trap_but_not_transient():
    # Every action swaps 0 and 1; the goal 2 exists but cannot be reached.
    P = mdp(3, {(0, 0): {1: 1}, (0, 1): {1: 1}, (1, 0): {0: 1}, (1, 1): {0: 1}})
    report = find_traps(P, np.array([0, 1, 0]), np.array([False, False, True]), start=0)
    assert report.traps == (frozenset({0, 1}),)
    assert report.transient == ()
    assert not report.has_transient_trap


def test_self_loop_wall_bump_is_a_transient_trap():
    # State 0: action 0 bumps into a wall (stays), action 1 reaches the goal 1.
    P = mdp(2, {(0, 0): {0: 1}, (0, 1): {1: 1}})
    report = find_traps(P, np.array([0, 0]), np.array([False, True]), start=0)
    assert report.traps == (frozenset({0}),)
    assert report.transient == (frozenset({0}),)


def test_stochastic_exit_is_not_a_trap():
    # Under action 0, state 0 goes back to 1 or on to the goal 2 with probability 1/2 each.
    P = mdp(3, {(0, 0): {1: 0.5, 2: 0.5}, (1, 0): {0: 1}, (0, 1): {0: 1}, (1, 1): {1: 1}})
    report = find_traps(P, np.array([0, 0, 0]), np.array([False, False, True]), start=0)
    assert report.traps == ()


def test_small_stochastic_exit_is_not_a_trap():
    P = mdp(3, {(0, 0): {1: 0.999, 2: 0.001}, (1, 0): {0: 1}})
    report = find_traps(P, np.array([0, 0, 0]), np.array([False, False, True]), start=0)
    assert report.traps == ()


def test_unreachable_trap_reported_only_without_start():
    # 0 -> goal 3 under the policy; 1 <-> 2 is a transient trap (action 1 from 1 exits to 3),
    # but the policy never gets there from the start 0.
    P = mdp(
        4,
        {(0, 0): {3: 1}, (0, 1): {1: 1}, (1, 0): {2: 1}, (2, 0): {1: 1}, (1, 1): {3: 1}},
    )
    policy, terminal = np.array([0, 0, 0, 0]), np.array([False, False, False, True])
    with_start = find_traps(P, policy, terminal, start=0)
    assert with_start.traps == ()
    np.testing.assert_array_equal(with_start.reachable, [True, False, False, True])
    whole_map = find_traps(P, policy, terminal, start=None)
    assert whole_map.traps == (frozenset({1, 2}),)
    assert whole_map.transient == (frozenset({1, 2}),)
    assert whole_map.reachable.all()


def test_terminal_states_are_never_traps():
    # 0 -> 1 -> goal 2; the terminal state has no outgoing edge (and a second terminal, 3,
    # even carries a self-loop row): neither is a trap.
    P = mdp(4, {(0, 0): {1: 1}, (1, 0): {2: 1}, (3, 0): {3: 1}})
    terminal = np.array([False, False, True, True])
    report = find_traps(P, np.array([0, 0, 0, 0]), terminal, start=None)
    assert report.traps == ()


def test_two_separate_traps():
    # 0 -> 1 (self-loop) under action 0; 2 (self-loop); action 1 from 1 goes to the goal 3;
    # nothing leaves 2.
    P = mdp(4, {(0, 0): {1: 1}, (1, 0): {1: 1}, (1, 1): {3: 1}, (2, 0): {2: 1}, (2, 1): {2: 1}})
    report = find_traps(P, np.array([0, 0, 0, 0]), np.array([False, False, False, True]))
    assert set(report.traps) == {frozenset({1}), frozenset({2})}
    assert report.transient == (frozenset({1}),)


def test_policy_graph_reachable_set_and_edges():
    # Chain 0 -> 1 -> 2 (self-loop) under action 0, and 3 -> 0 (3 is not reachable from 0).
    P = mdp(4, {(0, 0): {1: 1}, (1, 0): {2: 1}, (2, 0): {2: 1}, (3, 0): {0: 1}, (0, 1): {3: 1}})
    adjacency, reachable = policy_graph(P, np.array([0, 0, 0, 0]), start=0)
    np.testing.assert_array_equal(reachable, [True, True, True, False])
    expected = np.zeros((4, 4), dtype=bool)
    expected[0, 1] = expected[1, 2] = expected[2, 2] = True
    np.testing.assert_array_equal(adjacency.toarray(), expected)
    adjacency, reachable = policy_graph(P, np.array([0, 0, 0, 0]), start=None)
    assert reachable.all()
    expected[3, 0] = True
    np.testing.assert_array_equal(adjacency.toarray(), expected)


def test_policy_graph_follows_the_policy_action():
    P = mdp(4, {(0, 0): {1: 1}, (1, 0): {2: 1}, (2, 0): {2: 1}, (3, 0): {0: 1}, (0, 1): {3: 1}})
    _, reachable = policy_graph(P, np.array([1, 0, 0, 0]), start=0)  # 0 -> 3 -> 0 -> ...
    np.testing.assert_array_equal(reachable, [True, False, False, True])
    _, reachable = policy_graph(P, np.array([0, 0, 0, 0]), start=3)  # 3 -> 0 -> 1 -> 2
    np.testing.assert_array_equal(reachable, [True, True, True, True])


# --------------------------------------------------------------------------- detect_cycle


def test_truncated_episode_ending_in_a_loop():
    keys = ["A", "B", "A", "B", "A", "B", "A"]
    assert detect_cycle(keys, [0] * 6, truncated=True) == ["A", "B", "A"]


def test_wall_bump_loop():
    keys = ["S", "A", "A", "A", "A"]
    assert detect_cycle(keys, [0] * 4, truncated=True) == ["A", "A"]


def test_terminated_episode_has_no_cycle():
    keys = ["A", "B", "A", "B", "A", "B", "A"]
    assert detect_cycle(keys, [0] * 6, truncated=False) is None


def test_too_few_visits_after_last_reward():
    # A is visited three times in all, but the reward (step 2) leaves only ["B", "A"] after it.
    keys = ["A", "B", "A", "B", "A"]
    assert detect_cycle(keys, [0, 0, 1, 0], truncated=True) is None
    assert detect_cycle(keys, [0, 0, 0, 0], truncated=True) == ["A", "B", "A"]


def test_reward_then_loop():
    # Reward on the first step, then T and an A <-> B loop: A visited 3 times after the reward.
    keys = ["S", "T", "A", "B", "A", "B", "A"]
    rewards = [1, 0, 0, 0, 0, 0]
    assert detect_cycle(keys, rewards, truncated=True) == ["A", "B", "A"]
    assert detect_cycle(keys, rewards, truncated=True, min_visits=4) is None


def test_no_repeated_end_state():
    keys = ["A", "B", "C", "D"]
    assert detect_cycle(keys, [0, 0, 0], truncated=True) is None


@pytest.mark.parametrize("keys", [[], ["A"]])
def test_degenerate_episodes(keys):
    assert detect_cycle(keys, [], truncated=True) is None


def test_shortest_paths_on_the_cliff_model():
    from dreamer_lvs.traps import shortest_paths
    from worlds.grid import CliffWalking

    model = CliffWalking(obs="vector").model()
    parent, action, depth = shortest_paths(model.P, model.start, model.terminal)
    start = model.states[model.start]
    assert depth[model.start] == 0 and parent[model.start] == -1
    # (8, 6), the cliff cell under the goal, has only terminal neighbours.
    assert depth[model.index[(8, 6)]] == -1
    for i, s in enumerate(model.states):
        if i == model.start or s == (8, 6):
            continue
        p = parent[i]
        assert depth[i] == depth[p] + 1
        assert model.P[p, action[i]].argmax() == i  # the intended move leads there
        assert not model.terminal[p]  # paths never pass through a goal or a cliff cell
    # An open 4-connected map with the start in a corner: path lengths are the
    # Manhattan distances (cliff cells and the goal included).
    for i, s in enumerate(model.states):
        if s != (8, 6):
            assert depth[i] == abs(s[0] - start[0]) + abs(s[1] - start[1]), s


def test_shortest_paths_do_not_expand_terminal_states():
    from dreamer_lvs.traps import shortest_paths

    # 0 -> 1 (terminal) -> 2: state 2 is reachable only through the terminal state.
    P = mdp(3, {(0, 0): {1: 1.0}, (0, 1): {0: 1.0}, (1, 0): {2: 1.0}, (1, 1): {1: 1.0}})
    parent, action, depth = shortest_paths(P, 0, np.array([False, True, False]))
    assert depth.tolist() == [0, 1, -1]
    assert parent.tolist() == [-1, 0, -1] and action.tolist() == [-1, 0, -1]


def memoryless(policy):
    """``policy_paths``' callback for a policy without memory: the action of the path's end."""
    return lambda paths, acts, ends: policy[paths[np.arange(len(ends)), ends]]


def test_policy_paths_of_a_memoryless_policy_cover_its_policy_graph():
    from dreamer_lvs.traps import policy_paths
    from worlds.grid import CliffWalking

    model = CliffWalking(obs="vector").model()
    rng = np.random.default_rng(0)
    for _ in range(5):
        pol = rng.integers(0, 4, model.num_states)
        parent, action, depth, read = policy_paths(
            model.P, model.start, model.terminal, memoryless(pol)
        )
        _, reachable = policy_graph(model.P, pol, model.start)
        assert ((depth >= 0) == reachable).all()
        inner = reachable & ~model.terminal
        assert (read[inner] == pol[inner]).all() and (read[~inner] == -1).all()
        for s in np.flatnonzero(reachable):
            if s != model.start:  # each tree edge is a move the policy can make
                assert action[s] == pol[parent[s]] and model.P[parent[s], action[s], s] > 0


# 0 -a0-> 2 and 0 -a1-> 1 -> 2; at 2, a0 reaches the goal 3 and a1 goes back to 0.
MEMORY = mdp(
    4,
    {(0, 0): {2: 1}, (0, 1): {1: 1}, (1, 0): {2: 1}, (1, 1): {2: 1},
     (2, 0): {3: 1}, (2, 1): {0: 1}},
)  # fmt: skip
MEMORY_TERMINAL = np.array([False, False, False, True])


def test_policy_paths_read_a_state_with_the_policys_own_history():
    """A policy that leaves 2 for the goal when it came through 1 (its own route), and
    goes back when it came straight from 0 (the shortest path): read along the shortest
    path, 0 -> 1 -> 2 -> 0 is a trap; read along its own route, there is none."""
    from dreamer_lvs.traps import paths_to, policy_paths, shortest_paths

    def greedy(paths, acts, ends):
        out = []
        for path, end in zip(paths, ends, strict=True):
            s = path[end]
            if s == 2:
                out.append(0 if end >= 1 and path[end - 1] == 1 else 1)
            else:
                out.append({0: 1, 1: 0}[int(s)])
        return np.array(out)

    parent, action, depth, read = policy_paths(MEMORY, 0, MEMORY_TERMINAL, greedy)
    assert depth.tolist() == [0, 1, 2, 3] and parent.tolist() == [-1, 0, 1, 2]
    assert read.tolist() == [1, 0, 0, -1]
    assert not find_traps(MEMORY, np.maximum(read, 0), MEMORY_TERMINAL, 0).traps

    states = np.arange(3)
    by_shortest = greedy(*paths_to(*shortest_paths(MEMORY, 0, MEMORY_TERMINAL), states))
    assert by_shortest.tolist() == [1, 0, 1]
    report = find_traps(MEMORY, np.append(by_shortest, 0), MEMORY_TERMINAL, 0)
    assert report.transient_states == frozenset({0, 1, 2})


def test_policy_paths_take_the_most_probable_path_among_equals():
    from dreamer_lvs.traps import policy_paths

    # 0 slips to 1 (p 0.1) or moves to 2 (p 0.9); both lead on to 3.
    P = mdp(4, {(0, 0): {1: 0.1, 2: 0.9}, (1, 0): {3: 1}, (2, 0): {3: 1}})
    parent, action, depth, read = policy_paths(
        P, 0, np.array([False, False, False, True]), memoryless(np.zeros(4, dtype=int))
    )
    assert depth.tolist() == [0, 1, 1, 2] and parent[3] == 2


def visit_counting(leave_on: dict[int, int]):
    """``held_states``' callbacks for a policy with memory on TWO_CYCLE-like worlds: action
    0 (stay in the loop) until its ``leave_on[s]``-th visit of state s, then action 1.
    The memory of a branch is its visit counts."""

    def act(counts, s):
        return 1 if counts.get(s, 0) >= leave_on.get(s, 10**9) else 0

    def begin(states):
        carry = [{int(s): 1} for s in states]
        return carry, np.array([act(c, int(s)) for c, s in zip(carry, states, strict=True)])

    def step(carry, rows, actions, states):
        out = []
        for r, s in zip(rows, states, strict=True):
            counts = dict(carry[r])
            counts[int(s)] = counts.get(int(s), 0) + 1
            out.append(counts)
        return out, np.array([act(c, int(s)) for c, s in zip(out, states, strict=True)])

    return begin, step


def test_held_states_of_a_memoryless_loop_are_the_whole_trap():
    from dreamer_lvs.traps import held_states

    begin, step = visit_counting({})  # never leaves
    depth = np.array([0, 1, -1])
    trap = frozenset({0, 1})
    held = held_states(TWO_CYCLE, TWO_CYCLE_TERMINAL, trap, depth, 100, begin, step)
    assert held == trap


def test_a_one_lap_detour_is_not_held():
    """The policy loops 0 -> 1 -> 0 once and leaves for the goal on its second visit of 0:
    a trap of the one-action-per-state reading, but the agent does not stay in it."""
    from dreamer_lvs.traps import held_states

    begin, step = visit_counting({0: 2})
    depth, trap = np.array([0, 1, -1]), frozenset({0, 1})
    assert held_states(TWO_CYCLE, TWO_CYCLE_TERMINAL, trap, depth, 100, begin, step) == set()


def test_held_needs_a_closed_cycle_at_the_time_limit():
    """Leaving on the third visit of 0: from 0 the continuation is 0 1 0 1 0, then the goal
    (5 actions); from 1 (first reached at step 1, its memory starts there) 1 0 1 0 1 0, then
    the goal (6). A continuation cut by the time limit is held when it ends in a closed
    cycle (its last state visited 3 times), as ``detect_cycle`` has it for an episode."""
    from dreamer_lvs.traps import held_states

    begin, step = visit_counting({0: 3})
    depth, trap = np.array([0, 1, -1]), frozenset({0, 1})

    def held(horizon):
        return held_states(TWO_CYCLE, TWO_CYCLE_TERMINAL, trap, depth, horizon, begin, step)

    assert held(4) == {0}  # 0 1 0 1 0 | and 1 0 1 0: 0 seen twice
    assert held(5) == {1}  # 0 reaches the goal | 1 0 1 0 1
    assert held(6) == {1}  # 1 0 1 0 1 0
    assert held(7) == set()


# TWO_CYCLE with a wall bump outside the loop: from 0, action 1 reaches 2, where action 0
# stays and action 1 reaches the goal 3.
LEAVE_TO_LOOP = mdp(
    4, {(0, 0): {1: 1}, (1, 0): {0: 1}, (0, 1): {2: 1}, (1, 1): {1: 1}, (2, 0): {2: 1},
        (2, 1): {3: 1}},
)  # fmt: skip


def test_a_trap_left_for_a_loop_elsewhere_is_held():
    """The agent leaves the 0-1 loop on its second visit of 0, then bumps into the wall at
    2 for the rest of the episode: it does not stay inside the trap, but it is stuck."""
    from dreamer_lvs.traps import held_states

    begin, step = visit_counting({0: 2})  # and action 0 at 2, always
    depth, trap = np.array([0, 1, -1, -1]), frozenset({0, 1})
    terminal = np.array([False, False, False, True])
    assert held_states(LEAVE_TO_LOOP, terminal, trap, depth, 100, begin, step) == trap


# From 0, action 0 slips to 1 (p 0.9) or 2 (p 0.1); 1 and 2 go back to 0 under action 0;
# action 1 from 1 reaches the goal 3 (from 0 and 2 it stays).
SLIPPERY = np.zeros((4, 2, 4))
SLIPPERY[0, 0, 1], SLIPPERY[0, 0, 2], SLIPPERY[1, 0, 0], SLIPPERY[2, 0, 0] = 0.9, 0.1, 1, 1
SLIPPERY[1, 1, 3], SLIPPERY[0, 1, 0], SLIPPERY[2, 1, 2] = 1, 1, 1
SLIPPERY_TERMINAL = np.array([False, False, False, True])


def test_held_states_branch_over_the_successors():
    """The policy leaves from 1 on its second visit; the rare slip to 2 keeps it in the
    loop (0 -> 2 -> 0 -> 2 ...), so every state is held, unless only the most probable
    continuation is followed (``cap=1``), which always goes through 1."""
    from dreamer_lvs.traps import held_states

    begin, step = visit_counting({1: 2})
    depth, trap = np.array([0, 1, 1, -1]), frozenset({0, 1, 2})
    term = SLIPPERY_TERMINAL
    assert held_states(SLIPPERY, term, trap, depth, 50, begin, step) == trap
    assert held_states(SLIPPERY, term, trap, depth, 50, begin, step, cap=1) == set()
    assert held_states(SLIPPERY, term, frozenset(), depth, 50, begin, step) == set()


def test_held_states_count_rewards_like_the_cycle_detector():
    """A loop that earns a reward on every lap is not a closed cycle."""
    from dreamer_lvs.traps import held_states

    begin, step = visit_counting({})
    depth, trap = np.array([0, 1, -1]), frozenset({0, 1})
    R = np.zeros_like(TWO_CYCLE)
    R[1, 0, 0] = 1.0
    held = held_states(TWO_CYCLE, TWO_CYCLE_TERMINAL, trap, depth, 100, begin, step, R)
    assert held == set()
