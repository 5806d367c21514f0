"""The Dreamer agent: world model + behaviour, their optimisers, one update, and acting.

Shape legend: B batch, T time, A action size, F feature.
"""

from __future__ import annotations

import contextlib

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dreamer_lvs.behavior import ImagBehavior
from dreamer_lvs.lvs import LVSBehavior
from dreamer_lvs.networks import count_parameters, init_weights
from dreamer_lvs.rssm import State
from dreamer_lvs.world_model import ObsSpec, WorldModel

LOSS_SCALES_KEYS = ("image", "vector", "reward", "cont", "dyn", "rep")


def action_size(space: gym.Space) -> tuple[int, bool]:
    """``(A, discrete)`` of a Discrete or 1-D Box action space."""
    if isinstance(space, gym.spaces.Discrete):
        return int(space.n), True
    if isinstance(space, gym.spaces.Box) and len(space.shape) == 1:
        return int(space.shape[0]), False
    raise ValueError(f"unsupported action space {space} (Discrete or 1-D Box)")


def make_behavior(method: str, feat: int, actions: int, discrete: bool, cfg) -> nn.Module:
    """The behaviour learner of ``train.method`` (the seam where LVS and TA plug in)."""
    if method in ("dreamer", "ta"):  # ta changes the observation and the continue target
        return ImagBehavior(feat, actions, discrete, cfg.model, cfg.behavior)
    if method == "lvs":
        return LVSBehavior(feat, actions, discrete, cfg.model, cfg.behavior, cfg.lvs)
    raise ValueError(f"unknown method '{method}'")


class Agent(nn.Module):
    """World model, behaviour and optimisers.

    Args:
        obs: observation spec.
        action_space: the environment's action space.
        cfg: the run ``Config``.
        device: torch device.
    """

    def __init__(self, obs: ObsSpec, action_space: gym.Space, cfg, device: torch.device):
        super().__init__()
        self.cfg, self.device = cfg, device
        self.action_space = action_space
        self.actions, self.discrete = action_size(action_space)
        if not self.discrete:
            low, high = action_space.low, action_space.high
            self.action_low, self.action_high = np.asarray(low), np.asarray(high)
        self.wm = WorldModel(obs, self.actions, cfg.model)
        feat = self.wm.rssm.feat_dim
        self.behavior = make_behavior(cfg.train.method, feat, self.actions, self.discrete, cfg)
        init_weights(self)
        self.behavior.critic.sync_slow()  # the slow critics start as copies of the fast ones
        self.to(device)
        if cfg.train.compile:
            compile_networks(self.wm, device)
        m, b = cfg.model, cfg.behavior
        fused = {"fused": True} if device.type in ("cpu", "cuda") else {}
        self.opts = {
            "model": torch.optim.Adam(self.wm.parameters(), m.lr, eps=m.eps, **fused),
            "actor": torch.optim.Adam(
                self.behavior.actor.parameters(), b.actor_lr, eps=b.eps, **fused
            ),
            "critic": torch.optim.Adam(
                self.behavior.critic.net.parameters(), b.critic_lr, eps=b.eps, **fused
            ),
        }
        self.clips = {"model": m.clip, "actor": b.clip, "critic": b.clip}
        self.loss_scales = {
            "image": 1.0,
            "vector": 1.0,
            "reward": 1.0,
            "cont": 1.0,
            "dyn": m.dyn_scale,
            "rep": m.rep_scale,
            "reward_prior": m.prior_heads,
            "cont_prior": m.prior_heads,
        }
        self.bf16 = precision_is_bf16(cfg.train.precision, device)
        self.nonfinite = 0

    def autocast(self):
        if not self.bf16:
            return contextlib.nullcontext()
        return torch.autocast(self.device.type, dtype=torch.bfloat16)

    def parameter_counts(self) -> dict[str, int]:
        """Trainable parameters per part."""
        wm = self.wm
        parts = {
            "encoder": [getattr(wm, "cnn", None), getattr(wm, "mlp", None)],
            "rssm": [wm.rssm],
            "decoder": [getattr(wm, "image_decoder", None), getattr(wm, "vector_decoder", None)],
            "reward": [wm.reward_head],
            "cont": [wm.cont_head],
            "actor": [self.behavior.actor],
            "critic": [self.behavior.critic.net],
        }
        counts = {k: sum(count_parameters(m) for m in v if m is not None) for k, v in parts.items()}
        counts["total"] = sum(counts.values())
        return counts

    # ---------------------------------------------------------------- update

    def _step(self, name: str, loss: torch.Tensor, params) -> bool:
        """Backward and clipped step of one optimiser; False (and no step) if not finite."""
        opt = self.opts[name]
        opt.zero_grad(set_to_none=True)
        if not torch.isfinite(loss):
            self.nonfinite += 1
            return False
        loss.backward()
        norm = nn.utils.clip_grad_norm_(params, self.clips[name])
        if not torch.isfinite(norm):
            opt.zero_grad(set_to_none=True)
            self.nonfinite += 1
            return False
        opt.step()
        return True

    def train_step(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        """One gradient update of the world model, then of actor and critic.

        Args:
            batch: ``(B, T, ...)`` tensors on the device (see :meth:`WorldModel.loss`).

        Returns:
            Losses and metrics as floats.
        """
        with self.autocast():
            losses, metrics, post, embed = self.wm.loss(batch)
            assert set(losses) <= set(self.loss_scales), (sorted(losses), sorted(self.loss_scales))
            model_loss = sum(self.loss_scales[k] * v for k, v in losses.items())
        ok = self._step("model", model_loss, self.wm.parameters())
        start = {k: v.detach().flatten(0, 1) for k, v in post.items()}  # (N, ...)
        start_cont = 1.0 - batch["is_terminal"].flatten().float()  # (N,)
        with self.autocast():
            if getattr(self.behavior, "uses_replay", False):
                ac_losses, ac_metrics = self.behavior.loss(
                    self.wm, start, start_cont, batch=batch, post=post, embed=embed.detach()
                )
            else:
                ac_losses, ac_metrics = self.behavior.loss(self.wm, start, start_cont)
        if ac_losses["actor"] is not None:  # None: the method does not train an actor now
            ok &= self._step("actor", ac_losses["actor"], self.behavior.actor.parameters())
        ac_losses = {k: v for k, v in ac_losses.items() if v is not None}
        ok &= self._step("critic", ac_losses["critic"], self.behavior.critic.net.parameters())
        if ok:
            self.behavior.critic.update_slow(self.cfg.behavior.slow_fraction)
        out = {f"loss/{k}": v for k, v in losses.items()}
        out["loss/model"] = model_loss
        out.update({f"loss/{k}": v for k, v in ac_losses.items()})
        out.update(metrics)
        out.update(ac_metrics)
        values = torch.stack([v.detach().float() for v in out.values()]).cpu().tolist()
        result = dict(zip(out, values, strict=True))
        result["update_ok"] = float(ok)
        return result

    def set_step(self, step: int) -> None:
        """Tell the behaviour the env step, for its schedules (LVS exploration)."""
        if hasattr(self.behavior, "set_step"):
            self.behavior.set_step(step)

    # ---------------------------------------------------------------- acting

    def initial_carry(self) -> tuple[State, torch.Tensor]:
        """Model state and previous action of a fresh acting stream (batch 1)."""
        state = self.wm.rssm.initial(1)
        return state, torch.zeros(1, self.actions, device=self.device)

    @torch.no_grad()
    def act(
        self,
        obs: dict[str, np.ndarray],
        is_first: bool,
        carry: tuple[State, torch.Tensor],
        greedy: bool = False,
    ):
        """One acting step: observe ``obs`` (the action in ``carry`` led to it), pick an action.

        Returns:
            ``(env_action, model_action (1, A), carry)``.
        """
        state, prev_action = carry
        tensors = {
            k: torch.as_tensor(np.asarray(v)[None], device=self.device) for k, v in obs.items()
        }
        first = torch.tensor([is_first], device=self.device)
        with self.autocast():
            embed = self.wm.encode(tensors)
            state, _ = self.wm.rssm.obs_step(state, prev_action, embed, first, greedy=greedy)
            action = self.behavior.policy(self.wm.rssm.feature(state), greedy=greedy).float()
        state = {k: v.float() for k, v in state.items()}
        return self.env_action(action), action, (state, action)

    @torch.no_grad()
    def encode_batch(self, obs: dict[str, np.ndarray], chunk: int = 256) -> torch.Tensor:
        """Embeddings ``(M, E)`` of M observations ``(M, ...)``, ``chunk`` at a time."""
        m = len(next(iter(obs.values())))
        parts = []
        for i in range(0, m, chunk):
            part = {
                k: torch.as_tensor(v[i : i + chunk], device=self.device) for k, v in obs.items()
            }
            with self.autocast():
                parts.append(self.wm.encode(part).float())
        return torch.cat(parts)

    @torch.no_grad()
    def greedy_actions_along(
        self,
        obs: dict[str, np.ndarray],
        paths: np.ndarray,
        actions: np.ndarray,
        ends: np.ndarray,
    ) -> np.ndarray:
        """Greedy discrete actions at the ends of observed paths, as the acting loop
        would take them there (the model state carries the path's history).

        Args:
            obs: observations ``(M, ...)`` of M distinct states.
            paths: ``(N, T + 1)`` int, indices into ``obs``: the states of each path.
            actions: ``(N, T)`` int, the action taken after each step of each path.
            ends: ``(N,)`` int, the step whose greedy action is returned (0 = the first
                step of an episode, a fresh model state).

        Returns:
            ``(N,)`` int greedy actions.
        """
        return self.greedy_states_along(self.encode_batch(obs), paths, actions, ends)[1]

    @torch.no_grad()
    def greedy_states_along(
        self, embed: torch.Tensor, paths: np.ndarray, actions: np.ndarray, ends: np.ndarray
    ) -> tuple[State, np.ndarray]:
        """As :meth:`greedy_actions_along` from embeddings ``(M, E)``, with the model
        states at the path ends (batch N), from which :meth:`greedy_step` goes on."""
        if not self.discrete:
            raise ValueError("greedy_actions_along needs a discrete action space")
        paths = torch.as_tensor(paths, device=self.device).long()  # (N, T+1)
        actions = torch.as_tensor(actions, device=self.device).long()  # (N, T)
        ends = torch.as_tensor(ends, device=self.device).long()  # (N,)
        n = paths.shape[0]
        state = self.wm.rssm.initial(n)
        kept = {k: v.float().clone() for k, v in state.items()}
        prev = torch.zeros(n, self.actions, device=self.device)
        out = torch.zeros(n, dtype=torch.long, device=self.device)
        for t in range(int(ends.max()) + 1 if n else 0):
            first = torch.full((n,), t == 0, dtype=torch.bool, device=self.device)
            with self.autocast():
                state, _ = self.wm.rssm.obs_step(
                    state, prev, embed[paths[:, t]], first, greedy=True
                )
                here = ends == t
                if here.any():
                    feat = self.wm.rssm.feature(state)[here]
                    out[here] = self.behavior.policy(feat, greedy=True).argmax(-1)
            state = {k: v.float() for k, v in state.items()}
            for k, v in state.items():
                kept[k][here] = v[here]
            if t < actions.shape[1]:
                prev = F.one_hot(actions[:, t].clamp(min=0), self.actions).float()
        return kept, out.cpu().numpy()

    @torch.no_grad()
    def greedy_step(
        self, state: State, actions: np.ndarray, embed: torch.Tensor
    ) -> tuple[State, np.ndarray]:
        """One greedy acting step for a batch of N model states: ``actions`` ``(N,)`` int
        led to the states embedded as ``embed`` ``(N, E)``; returns the new model states
        and the greedy actions there ``(N,)``."""
        prev = F.one_hot(torch.as_tensor(actions, device=self.device).long(), self.actions)
        first = torch.zeros(len(actions), dtype=torch.bool, device=self.device)
        with self.autocast():
            state, _ = self.wm.rssm.obs_step(state, prev.float(), embed, first, greedy=True)
            out = self.behavior.policy(self.wm.rssm.feature(state), greedy=True).argmax(-1)
        return {k: v.float() for k, v in state.items()}, out.cpu().numpy()

    def env_action(self, action: torch.Tensor):
        """Model action ``(1, A)`` -> an action of the environment's space."""
        if self.discrete:
            return int(action[0].argmax())
        unit = action[0].cpu().numpy()
        return self.action_low + (unit + 1) / 2 * (self.action_high - self.action_low)

    def model_action(self, env_action) -> np.ndarray:
        """An environment action -> the model's ``(A,)`` vector (one-hot or in [-1, 1])."""
        if self.discrete:
            return F.one_hot(torch.tensor(int(env_action)), self.actions).numpy().astype(np.float32)
        a = np.asarray(env_action, dtype=np.float32)
        return (2 * (a - self.action_low) / (self.action_high - self.action_low) - 1).astype(
            np.float32
        )


def compile_networks(wm: WorldModel, device: torch.device) -> None:
    """``train.compile``: ``torch.compile`` the CNN encoder and decoder in place (state-dict
    keys unchanged) and the RSSM's one-step transitions, which the observe and imagine
    loops call once per step (launch-bound on a GPU: there with CUDA graphs,
    ``mode="reduce-overhead"``). Measured on a 2-core CPU: the CNN of the xs size gains
    ~9% in bf16 and loses ~10% in fp32 after 30-40 s of compilation; off by default."""
    for module in (getattr(wm, "cnn", None), getattr(wm, "image_decoder", None)):
        if module is not None:
            module.compile()
    mode = "reduce-overhead" if device.type == "cuda" else None
    rssm = wm.rssm
    rssm.img_step = torch.compile(rssm.img_step, mode=mode, dynamic=False)
    rssm.posterior_logits = torch.compile(rssm.posterior_logits, mode=mode, dynamic=False)


def precision_is_bf16(precision: str, device: torch.device) -> bool:
    """``auto`` means bf16 on CUDA and fp32 on CPU."""
    if precision == "auto":
        return device.type == "cuda"
    return precision == "bf16"


def cpu_has_bf16() -> bool:
    """Whether this CPU computes bf16 in hardware (AVX512-BF16 or AMX).

    Without either, oneDNN emulates bf16 autocast; measured on such a CPU (Xeon @ 2.00 GHz,
    AVX-512 only) the ``small`` update took 4.65 s in bf16 against 2.34 s in fp32."""
    checks = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(getattr(torch.cpu, name, lambda: True)() for name in checks)


def bf16_warning(agent: Agent) -> str | None:
    """One line to print when bf16 autocast runs on a CPU that emulates it."""
    if agent.bf16 and agent.device.type == "cpu" and not cpu_has_bf16():
        return (
            "train.precision=bf16 on a CPU without bf16 instructions "
            "(AVX512-BF16, AMX): emulated, about 2x slower than fp32 here"
        )
    return None


def resolve_device(name: str) -> torch.device:
    """``auto`` -> CUDA when available, else CPU; errors name what is missing."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device '{name}' requested but CUDA is not available")
    return torch.device(name)
