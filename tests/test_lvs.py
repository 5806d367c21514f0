"""LVS inside Dreamer: the window target function against hand-computed oracles, the
dual critic, and revisit detection on synthetic latents."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dreamer_lvs.critics import QCritic
from dreamer_lvs.lvs import window_targets
from dreamer_lvs.returns import lvs_split
from dreamer_lvs.revisit import PairCounts, key_id, same_state


def targets(states, rewards, conts=None, bootstrap=0.0, **kw):
    """window_targets for one window whose states s_0 .. s_H are given as labels."""
    H = len(rewards)
    assert len(states) == H + 1
    ids = torch.tensor([hash(s) for s in states])[:, None]  # (H+1, 1)
    same = same_state(None, "oracle", keys=ids)
    reward = torch.tensor(rewards, dtype=torch.float64)[:, None]
    cont = torch.tensor(conts if conts is not None else [1.0] * H, dtype=torch.float64)[:, None]
    out = window_targets(reward, cont, same, torch.tensor([bootstrap], dtype=torch.float64), **kw)
    return {k: v[:, 0].tolist() for k, v in out._asdict().items()}


def test_no_loop_every_step_is_a_last_visit():
    # A -> B -> C -> goal (terminal), reward 1 on arrival.
    out = targets("ABCG", [0, 0, 1], [1, 1, 0], bootstrap=7.0)
    assert out["ret"] == [1, 1, 1]  # the bootstrap is cut by the termination
    assert out["rv"] == [0, 0, 0]
    assert out["lv"] == [1, 1, 1]
    assert out["lv_mask"] == [True, True, True]
    assert out["last_index"] == [0, 1, 2]


def test_loop_then_goal():
    # A -(a1)-> B -> A -(a2)-> goal: the looping action at t=0 gets rv = 0 and no lv sample.
    out = targets("ABAG", [0, 0, 1], [1, 1, 0])
    assert out["ret"] == [1, 1, 1]
    assert out["last_index"] == [2, 1, 2]
    assert out["rv"] == [0, 0, 0]
    assert out["lv_mask"] == [False, True, True]
    assert out["lv"] == [0, 1, 1]


def test_reward_inside_the_loop_goes_to_rv():
    # A -> B (reward 0.5) -> A -> C (reward 1), window cut at C with bootstrap 2.
    out = targets("ABAC", [0.5, 0, 1], bootstrap=2.0)
    assert out["ret"] == [3.5, 3.0, 3.0]
    assert out["rv"] == [0.5, 0.0, 0.0]  # G_0 - G_2
    assert out["lv"] == [0.0, 3.0, 3.0]
    # Theorem 3's split: rv(t) + G_{t_lv(t)} = G_t
    at_last = [out["ret"][i] for i in out["last_index"]]
    assert np.allclose(np.add(out["rv"], at_last), out["ret"])


def test_double_loop():
    # A B A B A -> C: the last visit of A is t=4, of B t=3.
    out = targets("ABABAC", [0, 0, 0, 0, 1], bootstrap=0.0)
    assert out["last_index"] == [4, 3, 4, 3, 4]
    assert out["lv_mask"] == [False, False, False, True, True]
    assert out["rv"] == [0, 0, 0, 0, 0]
    assert out["lv"] == [0, 0, 0, 1, 1]


def test_loop_cut_by_the_window_end():
    # A -> B -> A = s_H: the return to A happens at the bootstrap state.
    with_bootstrap = targets("ABA", [0, 0], bootstrap=0.7)
    assert with_bootstrap["last_index"] == [2, 1]
    assert with_bootstrap["lv_mask"] == [False, True]
    assert np.allclose(with_bootstrap["rv"], [0.0, 0.0])  # G_0 - V(s_H)
    without = targets("ABA", [0, 0], bootstrap=0.7, bootstrap_revisit=False)
    assert without["last_index"] == [0, 1]
    assert without["lv_mask"] == [True, True]  # the leak trap 1 of the design note warns of
    assert np.allclose(without["lv"], [0.7, 0.7])


def test_termination_inside_the_window():
    # A -> T (terminal, reward 1) -> "A" after the end: not a revisit, rewards after it ignored.
    out = targets("ATA", [1.0, 5.0], [0.0, 1.0], bootstrap=9.0)
    assert out["ret"] == [1.0, 14.0]
    assert out["last_index"][0] == 0
    assert out["lv_mask"][0] and out["lv"][0] == 1.0


def test_lv_margin_drops_late_last_visits():
    out = targets("ABCD", [0, 0, 1], lv_margin=2)
    assert out["lv_mask"] == [True, False, False]


def test_discounted_returns_match_the_tabular_split():
    rng = np.random.default_rng(0)
    for gamma in (1.0, 0.9):
        for _ in range(20):
            T = int(rng.integers(2, 12))
            labels = [int(x) for x in rng.integers(0, 3, T)]
            rewards = rng.integers(0, 2, T).astype(float).tolist()
            conts = [1.0] * (T - 1) + [0.0]  # the episode ends with the window
            out = targets([*labels, 99], rewards, conts, bootstrap=5.0, discount=gamma)
            ref = lvs_split(np.array(rewards), labels, gamma)
            assert np.allclose(out["rv"], ref.rv)
            assert np.allclose(out["lv"], ref.lv)
            assert out["lv_mask"] == ref.last.tolist()


def test_window_targets_rejects_bad_shapes():
    with pytest.raises(ValueError, match="disagree"):
        window_targets(
            torch.zeros(3, 2),
            torch.ones(3, 2),
            torch.zeros(3, 3, 2, dtype=torch.bool),
            torch.zeros(2),
        )


def test_revisit_off_makes_lvs_a_plain_q_critic():
    logits = torch.randn(4, 1, 2, 3)
    same = same_state(logits, "off")
    reward = torch.tensor([[0.0], [0.0], [1.0]])
    out = window_targets(reward, torch.ones(3, 1), same, torch.zeros(1))
    assert out.rv.abs().max() == 0  # rv = 0 everywhere
    assert out.lv_mask.all()
    assert torch.equal(out.lv, out.ret)


# -------------------------------------------------------------------- detection


def one_hot_logits(codes, classes=4, scale=10.0):
    """``(L, 1, S, K)`` logits peaked on the given codes ``(L, S)``."""
    codes = torch.tensor(codes)
    return (torch.nn.functional.one_hot(codes, classes).float() * scale)[:, None]


def test_code_detector_exact_repeats_and_distinct_states():
    logits = one_hot_logits([[0, 1, 2], [3, 3, 3], [0, 1, 2]])
    same = same_state(logits, "code")[..., 0]
    assert same[0, 2] and same[2, 0]
    assert not same[0, 1] and not same[1, 2]
    assert same.diagonal().all()


def test_code_detector_near_repeats_need_a_threshold():
    logits = one_hot_logits([[0, 1, 2, 3], [0, 1, 2, 0]])  # one group of four differs
    assert not same_state(logits, "code", 0.0)[0, 1, 0]
    assert same_state(logits, "code", 0.25)[0, 1, 0]
    assert not same_state(logits, "code", 0.2)[0, 1, 0]


def test_distance_detector():
    base = torch.zeros(1, 1, 2, 4)
    near = base.clone()
    near[..., 0, 0] = 0.1  # a slightly different distribution
    far = one_hot_logits([[1, 2]])
    logits = torch.cat([base, near, far])
    same = same_state(logits, "distance", 0.05)[..., 0]
    assert same[0, 1] and not same[0, 2] and not same[1, 2]
    assert same_state(logits, "distance", 0.0)[..., 0][0, 0]


def test_embed_detector_is_the_cosine_distance_of_the_embeddings():
    a = torch.tensor([1.0, 0.0])
    turned = torch.tensor([0.95, (1 - 0.95**2) ** 0.5])  # cosine 0.95 with a: distance 0.05
    embed = torch.stack([a, 3 * a, turned, torch.tensor([0.0, 1.0])])[:, None]  # (4, 1, 2)
    same = same_state(None, "embed", 0.04, embed=embed)[..., 0]
    assert same[0, 1] and same[1, 0]  # the scale of an embedding does not matter
    assert not same[0, 2] and not same[0, 3] and same.diagonal().all()
    assert same_state(None, "embed", 0.06, embed=embed)[..., 0][0, 2]
    with pytest.raises(ValueError, match="embeddings"):
        same_state(torch.zeros(2, 1, 1, 2), "embed")


def test_oracle_detector_and_key_ids():
    assert key_id((1, 2)) == key_id((1, 2)) != key_id((2, 1))
    keys = torch.tensor([[key_id((0, 0))], [key_id((1, 0))], [key_id((0, 0))]])
    same = same_state(None, "oracle", keys=keys)[..., 0]
    assert same[0, 2] and not same[0, 1]
    with pytest.raises(ValueError, match="revisit keys"):
        same_state(None, "oracle")
    with pytest.raises(ValueError, match="unknown revisit mode"):
        same_state(torch.zeros(2, 1, 1, 2), "nearest")


def test_precision_and_recall_counts():
    actual = np.array([[1, 1, 0], [1, 1, 0], [0, 0, 1]], bool)  # one true pair (0, 1)
    predicted = np.array([[1, 1, 1], [1, 1, 0], [1, 0, 1]], bool)  # (0, 1) and (0, 2)
    counts = PairCounts()
    counts.add(predicted, actual)
    assert (counts.true_positive, counts.predicted, counts.actual) == (1, 2, 1)
    assert counts.precision == 0.5 and counts.recall == 1.0
    assert PairCounts().precision is None


# ---------------------------------------------------------------------- critic


def test_q_critic_starts_at_zero_and_learns_the_taken_action_only():
    torch.manual_seed(0)
    critic = QCritic(feat=8, actions=3, units=16, layers=1, bins=255)
    feat = torch.randn(32, 8)
    q_rv, q_lv = critic.q(feat)
    assert q_rv.shape == q_lv.shape == (32, 3) and q_rv.abs().max() < 1e-6
    action = torch.nn.functional.one_hot(torch.ones(32, dtype=torch.long), 3).float()
    opt = torch.optim.Adam(critic.net.parameters(), 1e-2)
    for _ in range(200):
        loss = critic.loss(
            feat,
            action,
            torch.full((32,), 0.5),
            torch.full((32,), 2.0),
            torch.ones(32, dtype=torch.bool),
            slowreg=0.0,
        ).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    q_rv, q_lv = critic.q(feat)
    assert abs(q_rv[:, 1].mean().item() - 0.5) < 0.1
    assert abs(q_lv[:, 1].mean().item() - 2.0) < 0.2


def test_q_critic_lv_mask_blocks_learning():
    torch.manual_seed(0)
    critic = QCritic(feat=4, actions=2, units=8, layers=1, bins=255)
    feat = torch.randn(8, 4)
    action = torch.nn.functional.one_hot(torch.zeros(8, dtype=torch.long), 2).float()
    loss = critic.loss(
        feat, action, torch.zeros(8), torch.ones(8), torch.zeros(8, dtype=torch.bool), 0.0
    ).sum()
    loss.backward()
    lv_grads = [p.grad for p in critic.net["lv"].parameters()]
    assert all(g is None or g.abs().max() == 0 for g in lv_grads)


def test_q_critic_lv_prior_pulls_never_last_visited_actions_to_zero():
    """With lv_prior, Q_lv of an action seen only at revisits moves to 0 (not to the
    extrapolated value); last-visit samples still train it to their targets."""
    torch.manual_seed(0)
    critic = QCritic(feat=4, actions=2, units=16, layers=1, bins=255)
    opt = torch.optim.Adam(critic.parameters(), lr=3e-3)
    feat = torch.randn(64, 4)
    action = torch.nn.functional.one_hot(torch.arange(64) % 2, 2).float()  # a0, a1, a0, ...
    last = torch.arange(64) % 2 == 0  # action 0 always a last visit, action 1 never
    lv = torch.where(last, 1.0, 0.8)  # action 1's lv target is never used (masked)
    for _ in range(300):
        opt.zero_grad()
        critic.loss(feat, action, torch.zeros(64), lv, last, 0.0, lv_prior=0.5).mean().backward()
        opt.step()
    with torch.no_grad():
        _, q_lv = critic.q(feat)  # (64, 2)
    assert q_lv[:, 0].mean() > 0.9
    assert q_lv[:, 1].abs().mean() < 0.05


# ------------------------------------------------------------- replayed windows


def replay(labels, rewards, terminal, first, value):
    """replay_targets for one replayed window (B = 1) given state labels per step."""
    from dreamer_lvs.lvs import replay_targets

    ids = torch.tensor([hash(s) for s in labels])[:, None]
    out = replay_targets(
        torch.tensor([rewards], dtype=torch.float64),
        torch.tensor([terminal]),
        torch.tensor([first]),
        same_state(None, "oracle", keys=ids),
        torch.tensor([value], dtype=torch.float64),
    )
    return {k: v[0].tolist() for k, v in out._asdict().items()}


def test_replay_targets_loop_then_goal_then_a_new_episode():
    # Episode 1: A B A G(terminal, +1 on arrival); episode 2 starts: A B (window end, V=0.5).
    out = replay(
        "ABAGAB",
        [0, 0, 0, 1, 0, 0],
        [False, False, False, True, False, False],
        [True, False, False, False, True, False],
        [9, 9, 9, 9, 9, 0.5],
    )
    # G: s0..s2 -> 1 (goal), s3 terminal end -> 0, s4 -> V(s5) = 0.5
    assert out["ret"] == [1, 1, 1, 0, 0.5]
    assert out["trained"] == [True, True, True, False, True]
    assert out["last_index"][:3] == [2, 1, 2]  # the A of episode 2 is not a revisit
    assert out["rv"][:3] == [0, 0, 0]
    assert out["lv_mask"] == [False, True, True, False, True]
    assert out["lv"] == [0, 1, 1, 0, 0.5]


def test_replay_targets_loop_cut_by_the_window_end_and_timeouts():
    # A B A, window ends at the second A (bootstrap V = 0.7): t=0 is not a last visit.
    out = replay("ABA", [0, 0, 0], [False] * 3, [True, False, False], [0.1, 0.2, 0.7])
    assert out["ret"] == [0.7, 0.7]
    assert out["last_index"] == [2, 1]
    assert out["lv_mask"] == [False, True]
    # A timeout inside the window (the next step starts a new episode): bootstrap V(s_1).
    out = replay("ABCD", [0, 0, 0, 0], [False] * 4, [True, False, True, False], [0, 0.3, 0, 0.6])
    assert out["ret"][:2] == [0.3, 0.3]
    assert out["trained"] == [True, False, True]


def test_replay_targets_never_take_a_terminal_step_as_a_revisit():
    # A B A', where the terminal A' carries A's key (an imperfect key): the return of A's
    # action is its own (+1 on arriving in A'), a last visit, not a revisit of A.
    out = replay("ABA", [0, 0, 1], [False, False, True], [True, False, False], [9, 9, 9])
    assert out["ret"] == [1, 1]
    assert out["last_index"] == [0, 1]
    assert out["rv"] == [0, 0]
    assert out["lv_mask"] == [True, True] and out["lv"] == [1, 1]


def test_behaviour_policy_mixes_the_actor_with_uniform_exploration():
    from dreamer_lvs.config import BehaviorConfig, LVSConfig, ModelConfig
    from dreamer_lvs.lvs import LVSBehavior

    torch.manual_seed(0)
    model = ModelConfig(units=16, mlp_layers=1, bins=15)
    beh = LVSBehavior(8, 4, True, model, BehaviorConfig(), LVSConfig(act="actor", explore=0.4))
    feat = torch.randn(3, 8)
    actor = beh.actor.dist(feat).probs
    probs = beh.behaviour_probs(feat)  # (3, 4)
    torch.testing.assert_close(probs, 0.6 * actor + 0.1)
    torch.testing.assert_close(probs.sum(-1), torch.ones(3))
    # Greedy actions ignore exploration; sampled ones follow the mixture.
    assert torch.equal(beh.policy(feat, greedy=True).argmax(-1), actor.argmax(-1))
    many = beh.policy(feat[:1].expand(20000, 8)).mean(0)  # (4,) empirical frequencies
    torch.testing.assert_close(many, probs[0], atol=0.02, rtol=0)
    plain = LVSBehavior(8, 4, True, model, BehaviorConfig(), LVSConfig(act="actor", explore=0.0))
    torch.testing.assert_close(plain.behaviour_probs(feat), plain.actor.dist(feat).probs)


def test_explore_rate_decays_linearly_then_stays():
    from dreamer_lvs.config import BehaviorConfig, LVSConfig, ModelConfig
    from dreamer_lvs.lvs import LVSBehavior, explore_rate

    assert explore_rate(0.3, 0.05, 0, 10_000) == 0.3  # no schedule
    assert explore_rate(0.3, 0.05, 1000, 0) == 0.3
    assert explore_rate(0.3, 0.05, 1000, 500) == pytest.approx(0.175)
    assert explore_rate(0.3, 0.05, 1000, 1000) == pytest.approx(0.05)
    assert explore_rate(0.3, 0.05, 1000, 5000) == pytest.approx(0.05)
    lv = LVSConfig(act="q", explore=0.4, explore_final=0.0, explore_steps=100)
    model = ModelConfig(units=16, mlp_layers=1, bins=15)
    beh = LVSBehavior(8, 4, True, model, BehaviorConfig(), lv)
    feat = torch.randn(3, 8)
    greedy = beh.policy(feat, greedy=True)  # (3, 4) one-hot
    torch.testing.assert_close(beh.behaviour_probs(feat), 0.6 * greedy + 0.1)
    beh.set_step(50)
    torch.testing.assert_close(beh.behaviour_probs(feat), 0.8 * greedy + 0.05)
    beh.set_step(100)
    torch.testing.assert_close(beh.behaviour_probs(feat), greedy)


def test_explore_must_be_a_probability():
    from dreamer_lvs.config import ConfigError, LVSConfig

    with pytest.raises(ConfigError, match="lvs.explore"):
        LVSConfig(explore=1.5)
    with pytest.raises(ConfigError, match="lvs.explore_final"):
        LVSConfig(explore_final=-0.1)
    with pytest.raises(ConfigError, match="lvs.explore_steps"):
        LVSConfig(explore_steps=-1)


def test_acting_greedy_on_q():
    from dreamer_lvs.config import BehaviorConfig, LVSConfig, ModelConfig
    from dreamer_lvs.lvs import LVSBehavior

    torch.manual_seed(0)
    model = ModelConfig(units=16, mlp_layers=1, bins=15)
    beh = LVSBehavior(8, 4, True, model, BehaviorConfig(), LVSConfig(act="q", explore=0.2))
    feat = torch.randn(5, 8)
    with torch.no_grad():  # give the critic distinct action values
        for p in beh.critic.net.parameters():
            p.normal_(0, 0.5)
        q_rv, q_lv = beh.critic.q(feat)
    best = (q_rv + q_lv).argmax(-1)  # (5,)
    assert torch.equal(beh.policy(feat, greedy=True).argmax(-1), best)
    probs = beh.behaviour_probs(feat)  # epsilon-greedy on Q
    expected = 0.8 * torch.nn.functional.one_hot(best, 4).float() + 0.05
    torch.testing.assert_close(probs, expected)


def test_self_loops_marks_steps_whose_next_state_is_the_same():
    """self_loops reads same[t, t + 1]: a wall bump (A A), not a later return (A B A)."""
    from dreamer_lvs.lvs import self_loops

    labels = torch.tensor([[0, 0, 1, 0, 2, 2]])  # (N = 1, T = 6): A A B A C C
    same = (labels[:, :, None] == labels[:, None, :]).permute(1, 2, 0)  # (T, T, N)
    assert self_loops(same)[:, 0].tolist() == [True, False, False, False, True]


def test_q_critic_prior_mask_limits_the_pull_to_chosen_revisit_samples():
    """With prior_mask, only the masked revisit samples are pulled to 0; the other revisit
    samples leave Q_lv to its last-visit targets, and a last visit is never pulled."""
    torch.manual_seed(0)
    critic = QCritic(feat=8, actions=2, units=16, layers=1, bins=255)
    opt = torch.optim.Adam(critic.parameters(), lr=3e-3)
    feat = torch.eye(8).repeat_interleave(8, 0)  # 8 states x 8 samples each
    action = torch.zeros(64, 2)
    action[:, 0] = 1.0
    sample = torch.arange(64) % 8
    last = sample < 2  # 2 of 8 samples a last visit with target 1, the rest revisits
    loop = (torch.arange(64) // 8 >= 4) & ~last  # states 4-7: the revisits are self-loops
    for _ in range(300):
        opt.zero_grad()
        loss = critic.loss(
            feat,
            action,
            torch.zeros(64),
            torch.ones(64),
            last,
            0.0,
            lv_prior=1.0,
            prior_mask=loop | last,
        )
        loss.mean().backward()
        opt.step()
    with torch.no_grad():
        _, q_lv = critic.q(feat)
    assert q_lv[:32, 0].mean() > 0.9  # revisits not pulled: the last-visit target 1
    assert q_lv[32:, 0].mean() < 0.4  # 6 of 8 samples pulled to 0, 2 to 1: about 0.25


def test_greedy_probs_share_near_ties_and_keep_argmax_at_zero():
    from dreamer_lvs.lvs import greedy_probs

    q = torch.tensor([[0.01, 0.00, 0.03, 0.02], [0.7, 0.3, 1.2, 0.5], [0.5, 0.5, 0.1, 0.0]])
    # tie 0: the first maximum, a one-hot (exact ties too: the argmax the runs so far used)
    torch.testing.assert_close(greedy_probs(q), torch.eye(4)[[2, 2, 0]])
    # tie 0.05: the flat first row is uniform, the learned second row stays one-hot,
    # the exact tie of the third is split between its two actions
    want = torch.tensor([[0.25, 0.25, 0.25, 0.25], [0, 0, 1, 0], [0.5, 0.5, 0, 0]])
    torch.testing.assert_close(greedy_probs(q, 0.05), want)
    # within 0.015 of 0.03: actions 2 and 3 only
    torch.testing.assert_close(greedy_probs(q[:1], 0.015), torch.tensor([[0, 0, 0.5, 0.5]]))


def test_tie_spreads_the_behaviour_policy_not_the_greedy_one():
    from dreamer_lvs.config import BehaviorConfig, LVSConfig, ModelConfig
    from dreamer_lvs.lvs import LVSBehavior

    torch.manual_seed(0)
    model = ModelConfig(units=16, mlp_layers=1, bins=15)
    lv = LVSConfig(act="q", explore=0.2, tie=1e6)  # every action counts as greedy
    beh = LVSBehavior(8, 4, True, model, BehaviorConfig(), lv)
    feat = torch.randn(3, 8)
    torch.testing.assert_close(beh.behaviour_probs(feat), torch.full((3, 4), 0.25))
    q_rv, q_lv = beh.critic.q(feat)
    assert torch.equal(beh.policy(feat, greedy=True).argmax(-1), (q_rv + q_lv).argmax(-1))
