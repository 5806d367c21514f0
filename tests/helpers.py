"""Helpers shared by the world tests."""


def rollout(env, actions, seed):
    """Play ``actions`` (resetting whenever an episode ends); return every step's data."""
    obs, info = env.reset(seed=seed)
    trace = [(obs.copy(), info)]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(int(action))
        trace.append((obs.copy(), reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs.copy(), info))
    return trace
