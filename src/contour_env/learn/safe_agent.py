"""The safe agent format: an agent the leaderboard can score without running code from its files.

An SB3 ``model.zip`` unpickles (cloudpickle) some of the fields of its ``data`` member, and a
``vecnormalize.pkl`` is a pickle: reading either can run any code its author put there. A safe
agent folder holds data only:

* ``agent.yaml``: ``format`` (:data:`FORMAT`), ``name``, ``algo``, ``base`` (optional: the
  method its do-no-harm check compares against), ``env_kwargs`` (the env it acts in), ``policy``
  (``class``: one of :data:`POLICY_CLASSES`; ``kwargs``: the policy's constructor arguments as
  plain data: ``net_arch``, ``activation_fn`` named from :data:`ACTIVATIONS`,
  ``features_extractor_class`` from :data:`FEATURES_EXTRACTORS`, flags and numbers, and for
  sb3-contrib's RecurrentPPO the LSTM's ``lstm_hidden_size``, ``n_lstm_layers``,
  ``shared_lstm`` and ``enable_critic_lstm``),
  ``observation_space`` and ``action_space`` (``Box``: ``shape``, ``dtype``, ``low``, ``high``),
  ``weights`` (file name and sha256) and ``normalize`` (``null``, or the VecNormalize
  observation statistics' file and sha256, with ``clip_obs``, ``epsilon`` and ``count``);
* ``policy.safetensors``: the policy's ``state_dict`` (safetensors holds raw tensors and a JSON
  header, nothing executable);
* ``obs_norm.safetensors`` (when observations were normalised): ``mean`` and ``var``.

:func:`load_safe_agent` reads ``agent.yaml`` with ``yaml.safe_load``, checks every field
against the allowlists and bounds (so a hostile file cannot name a class to construct or ask
for a huge network), checks the files' hashes, builds the SB3 policy class with the spaces and
keyword arguments, loads the weights (names, shapes and dtypes checked first) and acts through
:class:`RowwisePredictor` (:class:`RecurrentRowwisePredictor` for an LSTM policy), exactly as
the leaderboard runs an SB3 model: the actions are bitwise those of the ``model.zip`` it was
converted from (a test checks it).

:func:`convert` reads a trusted SB3 model file once (it unpickles: run it on files you trust)
and writes the safe files beside it, then checks the rebuilt policy's actions and normalised
observations against the original's, bitwise. ``python train/train.py --convert PATH`` and
``python train/train.py --export RUN_DIR AGENT_DIR`` (a run folder exported as an agent, safe
files included) call :func:`main`.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import inspect
import math
import os
import re
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from contour_env.learn.atomic import (
    atomic_folder,
    file_in_the_way,
    replace_problem,
    unwritable,
    write_atomic,
)

__all__ = [
    "ACTIVATIONS",
    "AGENT_FILE",
    "FORMAT",
    "POLICY_CLASSES",
    "ObsNormalizer",
    "RecurrentRowwisePredictor",
    "RowwisePredictor",
    "SafeAgent",
    "convert",
    "export_policy",
    "eval_env_kwargs",
    "check_safe_agent",
    "load_safe_agent",
    "main",
    "rowwise",
    "sha256_file",
]

FORMAT = "contour-env-agent/1"
AGENT_FILE = "agent.yaml"
WEIGHTS_FILE = "policy.safetensors"
NORM_FILE = "obs_norm.safetensors"

#: Policy classes the loader builds: name -> (module, the algorithms that use it).
POLICY_CLASSES = {
    "ActorCriticPolicy": ("stable_baselines3.common.policies", ("ppo", "a2c")),
    "SACPolicy": ("stable_baselines3.sac.policies", ("sac",)),
    "TD3Policy": ("stable_baselines3.td3.policies", ("td3", "ddpg")),
    "RecurrentActorCriticPolicy": ("sb3_contrib.common.recurrent.policies", ("recurrentppo",)),
}
#: The algorithms' classes, for reading a trusted model file: (module, class name).
ALGO_CLASSES = {
    "ppo": ("stable_baselines3", "PPO"),
    "a2c": ("stable_baselines3", "A2C"),
    "sac": ("stable_baselines3", "SAC"),
    "td3": ("stable_baselines3", "TD3"),
    "ddpg": ("stable_baselines3", "DDPG"),
    "recurrentppo": ("sb3_contrib", "RecurrentPPO"),
}
#: ``torch.nn`` activation classes a policy may name.
ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")
#: SB3 feature extractors a policy may name (``stable_baselines3.common.torch_layers``).
FEATURES_EXTRACTORS = ("FlattenExtractor",)
#: Bounds that keep a hostile description from allocating much before it is checked.
MAX_LAYERS, MAX_WIDTH, MAX_SPACE_SIZE = 16, 4096, 100_000
MAX_YAML_BYTES, MAX_WEIGHTS_BYTES = 1_000_000, 256_000_000
#: A YAML document's size once its aliases are expanded (nodes plus characters of its strings)
#: and nesting depth: an alias bomb (a few hundred bytes naming a list of lists ten times
#: over) would otherwise make a ``repr`` or a walk of it take all the memory there is.
MAX_YAML_ITEMS, MAX_YAML_DEPTH = 2 * MAX_YAML_BYTES, 32
#: A safetensors header's largest size (its JSON; a policy's is a few kB): safetensors itself
#: accepts 100 MB, which takes minutes and gigabytes to parse.
MAX_HEADER_BYTES = 1_000_000
#: What ``name`` and ``base`` may be: they are printed in the board's tables (Markdown).
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9 _.+=@-]{0,99}")
SPACE_DTYPES = ("float32", "float64")

#: Constructor keywords written as plain data, with their checks (``_check_kwargs``).
_BOOL_KEYS = (
    "ortho_init",
    "use_sde",
    "full_std",
    "use_expln",
    "squash_output",
    "share_features_extractor",
    "normalize_images",
    "shared_lstm",
    "enable_critic_lstm",
)
_FLOAT_KEYS = ("log_std_init", "clip_mean")
#: Integer keywords and their largest value (the smallest is 1).
_INT_KEYS = {"n_critics": 10, "lstm_hidden_size": MAX_WIDTH, "n_lstm_layers": MAX_LAYERS}
#: Constructor arguments not written: rebuilt (spaces, a constant learning-rate schedule) or
#: irrelevant to acting (the optimizer, trained or not, does not change an action).
_NOT_WRITTEN = (
    "observation_space",
    "action_space",
    "lr_schedule",
    "optimizer_class",
    "optimizer_kwargs",
    "features_extractor",
    "features_dim",
)


def sha256_file(path: str | Path) -> str:
    """The file's sha256 as hex (what ``sha256sum`` prints)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# ---------------------------------------------------------------- acting row by row
class _Plan:
    """The modules a recognised SB3 policy's deterministic action goes through, in order.

    ``trunk``: ``nn.Linear`` and activation modules applied in turn; ``head``: the ``nn.Linear``
    after them giving the Gaussian mean (None: the trunk's output is the action); ``side``:
    SAC's ``log_std`` layer, evaluated only to see whether SB3's distribution would refuse a
    NaN; ``squash``: ``tanh`` of the mean (SAC); ``log_std``: PPO's parameter, whose ``exp``
    must be positive for SB3's ``Normal`` to accept it.
    """

    __slots__ = ("trunk", "head", "side", "squash", "log_std", "_std_checked", "blas_layers")

    def __init__(self, trunk, head=None, side=None, squash=False, log_std=None) -> None:
        self.trunk, self.head, self.side = trunk, head, side
        self.squash, self.log_std = squash, log_std
        self._std_checked: tuple[int, bool] | None = None  # (log_std's version, exp > 0)
        self.blas_layers: dict[int, _BlasLayer] = {}  # by id of the module (_blas_rows)

    def std_ok(self) -> bool:
        """Whether ``exp(log_std)`` is positive (True without a ``log_std``), computed again
        only when the tensor changed (its in-place version counter: training's updates)."""
        if self.log_std is None:
            return True
        version = self.log_std._version
        if self._std_checked is None or self._std_checked[0] != version:
            self._std_checked = (version, bool((self.log_std.exp() > 0).all()))
        return self._std_checked[1]


def _plain_mlp(seq) -> list | None:
    """The modules of an ``nn.Sequential`` of ``nn.Linear`` and allowlisted activations (SB3's
    ``create_mlp``; possibly empty), else None."""
    import torch as th

    if type(seq) is not th.nn.Sequential:
        return None
    acts = tuple(getattr(th.nn, a) for a in ACTIVATIONS)
    mods = list(seq)
    return mods if all(type(m) is th.nn.Linear or type(m) in acts for m in mods) else None


def _linear(m):
    """``m`` if it is an ``nn.Linear`` (exactly), else None."""
    import torch as th

    return m if type(m) is th.nn.Linear else None


def _flat_features(pol, extractor) -> bool:
    """Whether ``extract_features`` is ``obs.float()`` and nothing else: SB3's
    ``FlattenExtractor`` on a 1-D Box observation (no image scaling, a flatten that is a
    no-op on a ``(1, d)`` row)."""
    from gymnasium import spaces
    from stable_baselines3.common.torch_layers import FlattenExtractor

    space = pol.observation_space
    return (
        type(extractor) is FlattenExtractor
        and isinstance(space, spaces.Box)
        and len(space.shape) == 1
    )


def _plan_of(pol) -> _Plan | None:
    """The :class:`_Plan` of SB3's MlpPolicy for PPO/A2C (a diagonal Gaussian's mean), SAC
    (``tanh`` of the squashed Gaussian's mean) and TD3/DDPG (the actor's ``mu``), checked
    against the exact classes SB3 computes them with; None for any other policy."""
    from stable_baselines3.common.distributions import (
        DiagGaussianDistribution,
        SquashedDiagGaussianDistribution,
    )
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import MlpExtractor
    from stable_baselines3.sac.policies import Actor as SACActor
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import Actor as TD3Actor
    from stable_baselines3.td3.policies import TD3Policy

    if type(pol) is ActorCriticPolicy:
        if (
            type(pol.action_dist) is not DiagGaussianDistribution
            or pol.use_sde
            or pol.squash_output
            or type(pol.mlp_extractor) is not MlpExtractor
            or not _flat_features(pol, pol.pi_features_extractor)
        ):
            return None
        trunk, head = _plain_mlp(pol.mlp_extractor.policy_net), _linear(pol.action_net)
        if trunk is None or head is None:
            return None
        return _Plan(trunk, head=head, log_std=pol.log_std)
    if type(pol) is SACPolicy:
        actor = pol.actor
        if (
            type(actor) is not SACActor
            or actor.use_sde
            or type(actor.action_dist) is not SquashedDiagGaussianDistribution
            or not _flat_features(pol, actor.features_extractor)
        ):
            return None
        trunk, head, side = _plain_mlp(actor.latent_pi), _linear(actor.mu), _linear(actor.log_std)
        if trunk is None or head is None or side is None:
            return None
        return _Plan(trunk, head=head, side=side, squash=True)
    if type(pol) is TD3Policy:
        actor = pol.actor
        if type(actor) is not TD3Actor or not _flat_features(pol, actor.features_extractor):
            return None
        trunk = _plain_mlp(actor.mu)
        return None if not trunk else _Plan(trunk)
    return None


def _biased(plan: _Plan) -> bool:
    """Whether every ``nn.Linear`` of the plan has a bias (both direct paths need one)."""
    import torch as th

    mods = (*plan.trunk, plan.head, plan.side)
    return all(m.bias is not None for m in mods if type(m) is th.nn.Linear)


def _direct_rows(plan: _Plan, obs_t):
    """The deterministic actions of ``obs_t`` (``(n, d)``), each row computed alone with the
    same torch kernels on the same ``(1, d)`` shapes as SB3's modules use, hence the same bits;
    None where SB3's distribution would refuse its parameters (a NaN mean or log-std, a
    non-positive standard deviation): the caller then runs SB3's own path, which raises as it
    always did (or, with torch's distribution checks off, gives what it gives).

    ``nn.Linear.forward`` is ``F.linear(x, weight, bias)``, which for a 2-D input with a bias is
    ``addmm(bias, x, weight.t())``; here that ``addmm`` writes into one buffer per layer (no
    allocation per row: about a third faster). ``nn.Tanh.forward`` is ``tanh(x)``; any other
    activation module is called as it is. A layer without a bias takes SB3's path (None)."""
    import torch as th

    if not _biased(plan):
        return None  # F.linear without a bias is not that addmm: SB3's own path

    def lin(m):  # the layer's addmm arguments and its output buffer (1, out)
        return (m.bias[None], m.weight.t(), th.empty((1, m.weight.shape[0])))

    trunk = [
        (0, lin(m)) if type(m) is th.nn.Linear else (1, None) if type(m) is th.nn.Tanh else (2, m)
        for m in plan.trunk
    ]
    head = None if plan.head is None else lin(plan.head)
    side = None if plan.side is None else lin(plan.side)
    addmm, tanh = th.addmm, th.tanh
    x_all = obs_t.float()  # preprocess_obs of a Box observation; the flatten is a no-op
    n = len(x_all)
    with th.inference_mode():
        if not plan.std_ok():
            return None
        actions = sides = None
        for i, x in enumerate(x_all.split(1)):
            for kind, arg in trunk:
                if kind == 0:
                    x = addmm(arg[0], x, arg[1], out=arg[2])
                else:
                    x = tanh(x) if kind == 1 else arg(x)
            if side is not None:
                y = addmm(side[0], x, side[1], out=side[2])
                if sides is None:
                    sides = np.empty((n, y.shape[1]), np.float32)
                sides[i] = y.numpy()[0]
            if head is not None:
                x = addmm(head[0], x, head[1], out=head[2])
            if plan.squash:
                x = tanh(x)
            if actions is None:
                actions = np.empty((n, x.shape[1]), np.float32)
            actions[i] = x.numpy()[0]
        if actions is None:  # no rows: SB3's path, as before
            return None
        if np.isnan(actions).any() or (sides is not None and np.isnan(sides).any()):
            return None
    return actions


#: A row width that is a multiple of this is activated for a whole batch in one torch call:
#: torch's elementwise kernels run whole vectors (16 floats twice, AVX-512) and leave any rest
#: of the tensor to a scalar loop, whose last bit can differ. Other widths go a row at a time.
_ACT_BLOCK = 32
#: torch's GRAIN_SIZE: an elementwise op on more elements may split across threads, at places
#: that are not whole vectors; the batch is activated in parts no larger.
_ACT_GRAIN = 32768
#: Rows of the first call that the BLAS path checks against torch's own path, bit for bit.
_BLAS_CHECK_ROWS = 64
_ONES = np.ones(2, dtype=np.float32)  # sgemm_'s alpha and beta


class _NoBlas(Exception):
    """A layer the BLAS path does not take (not float32, not contiguous, not on the CPU)."""


class _BlasLayer:
    """An ``nn.Linear``'s operands for :func:`contour_env.learn.blas_rows.linear_rows`: numpy
    views of its weight and bias (the parameters' own memory: training's in-place updates
    show), the call's dimensions and its aligned scratch vectors; :meth:`current` tells
    whether the module still holds those tensors."""

    __slots__ = ("tensors", "W", "b", "dims", "xs", "ys")

    def __init__(self, m) -> None:
        import torch as th

        from contour_env.learn import blas_rows

        W, b = m.weight.detach(), m.bias.detach()
        for p in (W, b):
            if p.dtype != th.float32 or p.device.type != "cpu" or not p.is_contiguous():
                raise _NoBlas
        self.tensors = (m.weight, m.bias, W.data_ptr(), b.data_ptr(), tuple(W.shape))
        self.W, self.b = W.numpy(), b.numpy()
        o, d = W.shape
        # 8 bytes each: an LP64 routine reads the low 4 (little-endian), an ILP64 one all 8.
        self.dims = np.array([o, 1, d, d, d, o], dtype=np.int64)
        self.xs, self.ys = blas_rows.aligned(d), blas_rows.aligned(o)

    def current(self, m) -> bool:
        w, b, wp, bp, shape = self.tensors
        return (
            m.weight is w
            and m.bias is b
            and w.data_ptr() == wp
            and b.data_ptr() == bp
            and tuple(w.shape) == shape
        )


def _act_rows(fn, x: np.ndarray) -> np.ndarray:
    """``fn`` (an elementwise torch activation) of every row of ``x`` (n, w) float32, each row
    given what ``fn`` of it alone gives: the batch in parts of whole rows where ``w`` is a
    multiple of :data:`_ACT_BLOCK`, else one row at a time."""
    import torch as th

    n, w = x.shape
    t = th.from_numpy(x)
    step = max(1, _ACT_GRAIN // max(w, 1)) if w % _ACT_BLOCK == 0 else 1
    parts = [fn(t[i : i + step]) for i in range(0, n, step)]
    out = parts[0] if len(parts) == 1 else th.cat(parts)
    return np.ascontiguousarray(out.numpy())


def _blas_rows(plan: _Plan, obs_t):
    """:func:`_direct_rows`' actions, each linear layer of every row one call of the BLAS
    routine torch's ``addmm`` calls (:mod:`contour_env.learn.blas_rows`), in one compiled loop
    per layer, and the activations per batch where that gives each row its own bits (see
    :func:`_act_rows`); None where :func:`_direct_rows` gives None, where the routine is not
    found, or where a layer is not float32 and contiguous on the CPU. The caller checks the
    first rows against :func:`_direct_rows` (:class:`RowwisePredictor`)."""
    import torch as th

    from contour_env.learn import blas_rows

    f = blas_rows.sgemm()
    x = obs_t.float()
    if f is None or x.dim() != 2 or x.device.type != "cpu" or not x.is_contiguous() or not len(x):
        return None
    if not _biased(plan):
        return None  # as _direct_rows: SB3's path

    def lin(m, X, copy_in):
        layer = plan.blas_layers.get(id(m))
        if layer is None or not layer.current(m):
            layer = plan.blas_layers[id(m)] = _BlasLayer(m)
        if X.shape[1] != layer.W.shape[1]:
            raise _NoBlas  # torch's path raises its shape error
        out = np.empty((len(X), layer.W.shape[0]), np.float32)
        blas_rows.linear_rows(
            f, X, layer.W, layer.b, out, layer.xs, layer.ys, copy_in, blas_rows.TRANS,
            layer.dims, _ONES,
        )  # fmt: skip
        return out

    X = x.numpy()
    fresh = False  # whether X is a module's output (in torch's path: a new aligned tensor)
    try:
        with th.inference_mode():
            if not plan.std_ok():
                return None
            for m in plan.trunk:
                if type(m) is th.nn.Linear:
                    X = lin(m, X, fresh)
                else:
                    X = _act_rows(th.tanh if type(m) is th.nn.Tanh else m, X)
                fresh = True
            sides = None if plan.side is None else lin(plan.side, X, fresh)
            if plan.head is not None:
                X = lin(plan.head, X, fresh)
            if plan.squash:
                X = _act_rows(th.tanh, X)
    except _NoBlas:
        return None
    if np.isnan(X).any() or (sides is not None and np.isnan(sides).any()):
        return None
    return X


class RowwisePredictor:
    """An SB3 model's (or policy's) ``predict``, evaluated one observation at a time.

    A batched float32 matrix product rounds a row differently with the size of the batch
    (last-bit differences, ~1e-7 in the action), and chaotic faulted episodes amplify that:
    with the batched ``predict`` one ``tri_stuck`` episode of a residual agent scored 131.8 mm
    in a batch of 10 seeds and 159.0 mm in a batch of 50. Row by row, an episode is the same
    whatever episodes run beside it, as the classical controllers' episodes are. The actions
    are post-processed as SB3's ``BasePolicy.predict`` does (unscaled when the policy squashes,
    else clipped to the action space). Recurrent policies have their own
    :class:`RecurrentRowwisePredictor`: use :func:`rowwise` to choose.

    Deterministic actions of SB3's MlpPolicy for PPO/A2C, SAC and TD3/DDPG (``direct=True``,
    the default) skip SB3's per-row machinery (distribution objects, module hooks, the
    recursive ``set_training_mode``): each row goes through the same torch calls on the same
    shapes as the modules make, so the actions are bitwise those of SB3's ``_predict`` row by
    row (a test checks every shipped agent and SAC and TD3 models), about five times faster.
    Any other policy, stochastic actions, or parameters SB3's distribution would refuse run
    SB3's ``_predict`` one row at a time, as does ``direct=False``. Which modules to call is
    read from the policy at the first ``predict``; their weights at every call (training
    updates them in place).

    With ``blas=True`` (the default) the direct path calls the BLAS routine torch's ``addmm``
    calls for each row's linear layers itself, in one compiled loop per layer
    (:mod:`contour_env.learn.blas_rows`), and activates whole batches where that gives each
    row its own bits: about 3x faster again in batches of 50 rows, 5x in large ones. Its
    first rows are checked against the torch calls, bit for bit; if any bit differs, or
    torch's library exports no such routine, the predictor keeps to the torch calls.
    """

    def __init__(self, model, direct: bool = True, blas: bool = True) -> None:
        self.model = model
        self.policy = getattr(model, "policy", model)
        self.observation_space = self.policy.observation_space
        self.action_space = self.policy.action_space
        self.direct = direct
        self.blas = blas
        self._plan: _Plan | None | bool = False  # False: not looked at yet
        self._blas_ok: bool | None = None  # None: the BLAS path not checked yet

    def _blas(self, plan: _Plan, obs_t):
        """The BLAS path's actions (:func:`_blas_rows`), or None: where it gives None, and
        for good once its first rows differ from :func:`_direct_rows`' in any bit."""
        if not self.blas or self._blas_ok is False:
            return None
        actions = _blas_rows(plan, obs_t)
        if actions is None or self._blas_ok:
            return actions
        k = min(len(actions), _BLAS_CHECK_ROWS)
        ref = _direct_rows(plan, obs_t[:k])
        if ref is None:  # torch's path gives no actions for these rows: check another call
            return None
        self._blas_ok = bool(np.array_equal(actions[:k], ref))
        return actions if self._blas_ok else None

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        import torch as th
        from gymnasium import spaces

        pol = self.policy
        obs = np.asarray(observation)
        single = obs.ndim == len(self.observation_space.shape)
        obs_t, _ = pol.obs_to_tensor(obs[None] if single else obs)
        if self._plan is False:
            self._plan = _plan_of(pol) if self.direct else None
        plan = self._plan if deterministic else None
        actions = None
        if plan is not None:
            if pol.training:  # as SB3's predict leaves it; these modules act alike in both
                pol.set_training_mode(False)
            actions = self._blas(plan, obs_t)
            if actions is None:
                actions = _direct_rows(plan, obs_t)
        if actions is None:
            pol.set_training_mode(False)
            with th.no_grad():
                rows = [
                    pol._predict(obs_t[i : i + 1], deterministic=deterministic)
                    for i in range(len(obs_t))
                ]
            actions = th.cat(rows).cpu().numpy()
        actions = actions.reshape((-1, *self.action_space.shape))
        if isinstance(self.action_space, spaces.Box):
            if pol.squash_output:
                actions = pol.unscale_action(actions)
            else:
                actions = np.clip(actions, self.action_space.low, self.action_space.high)
        return (actions[0] if single else actions), state


def _recurrent(policy) -> bool:
    """Whether ``policy`` is an LSTM policy (sb3-contrib's RecurrentPPO)."""
    return hasattr(policy, "lstm_actor") and hasattr(policy, "lstm_hidden_state_shape")


class RecurrentRowwisePredictor:
    """A recurrent SB3 policy's (sb3-contrib's ``RecurrentActorCriticPolicy``) ``predict``, one
    episode (row) at a time, each row with its own LSTM state.

    As :class:`RowwisePredictor` does for the feed-forward policies: a batched LSTM step rounds
    a row differently with the size of the batch, so each row goes through the policy's own
    ``predict`` alone, with its slice of the state ``(h, c)`` (each ``(n_lstm_layers, rows,
    lstm_hidden_size)``, float32; zeros when ``state`` is None) and its ``episode_start`` flag
    (True: the state is reset first, as in training). Returns the actions and the new state.
    """

    def __init__(self, model) -> None:
        self.model = model
        self.policy = getattr(model, "policy", model)
        self.observation_space = self.policy.observation_space
        self.action_space = self.policy.action_space

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        pol = self.policy
        obs = np.asarray(observation)
        single = obs.ndim == len(self.observation_space.shape)
        if single:
            obs = obs[None]
        n = obs.shape[0]
        layers, _, width = pol.lstm_hidden_state_shape
        if state is None:
            state = (np.zeros((layers, n, width), np.float32),) * 2
        h, c = (np.asarray(x) for x in state)
        if h.shape != (layers, n, width) or c.shape != h.shape:
            raise ValueError(
                f"state must be two arrays of shape {(layers, n, width)}, got "
                f"{h.shape} and {c.shape}"
            )
        start = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool)
        start = np.broadcast_to(start.reshape(-1), (n,))
        actions, hs, cs = [], [], []
        for i in range(n):
            a, (hi, ci) = pol.predict(
                obs[i : i + 1],
                state=(h[:, i : i + 1], c[:, i : i + 1]),
                episode_start=start[i : i + 1],
                deterministic=deterministic,
            )
            actions.append(a)
            hs.append(hi)
            cs.append(ci)
        out = np.concatenate(actions).reshape((n, *self.action_space.shape))
        new = (np.concatenate(hs, axis=1), np.concatenate(cs, axis=1))
        return (out[0] if single else out), new


def rowwise(model):
    """``model`` as a :class:`RowwisePredictor` (a :class:`RecurrentRowwisePredictor` for an
    LSTM policy) where that applies (an SB3 model with a Box observation space, as this
    env's), else ``model`` itself."""
    from gymnasium import spaces
    from stable_baselines3.common.policies import BasePolicy

    pol = getattr(model, "policy", None)
    if not isinstance(pol, BasePolicy) or not isinstance(
        getattr(model, "observation_space", None), spaces.Box
    ):
        return model
    return _rows(model)


def _rows(model):
    """The row-by-row predictor of an SB3 model or policy: recurrent or feed-forward."""
    pol = getattr(model, "policy", model)
    return RecurrentRowwisePredictor(model) if _recurrent(pol) else RowwisePredictor(model)


class ObsNormalizer:
    """VecNormalize's observation normalisation from plain arrays (``normalize_obs`` as SB3's:
    ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` as float32)."""

    def __init__(self, mean, var, clip_obs: float, epsilon: float, count: float = 0.0) -> None:
        self.mean = np.asarray(mean)
        self.var = np.asarray(var)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.count = float(count)

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        return np.clip(
            (obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs
        ).astype(np.float32)


class SafeAgent:
    """A policy loaded from the safe format: ``predict`` (row by row), ``env_kwargs``,
    ``normalizer`` (an :class:`ObsNormalizer` or None) and ``files`` (every file it read)."""

    def __init__(self, spec: dict, policy, normalizer, files: list[Path]) -> None:
        self.spec = spec
        self.name = str(spec["name"])
        self.algo = spec["algo"]
        self.base = spec.get("base")
        self.env_kwargs = dict(spec["env_kwargs"])
        self.policy = policy
        self.predictor = _rows(policy)
        self.observation_space = policy.observation_space
        self.action_space = policy.action_space
        self.normalizer = normalizer
        self.files = files

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.predictor.predict(observation, state, episode_start, deterministic)


# ---------------------------------------------------------------- plain data <-> objects
def _space_to_dict(space) -> dict:
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise ValueError(f"cannot export a {type(space).__name__} space: only Box is supported")

    def bound(a: np.ndarray):
        flat = a.ravel()
        return float(flat[0]) if np.all(flat == flat[0]) else a.tolist()

    return {
        "type": "Box",
        "shape": [int(n) for n in space.shape],
        "dtype": str(space.dtype),
        "low": bound(space.low),
        "high": bound(space.high),
    }


def _space_from_dict(d: Any, what: str):
    from gymnasium import spaces

    if not isinstance(d, Mapping) or d.get("type") != "Box":
        raise ValueError(f"{what}: expected a mapping with type: Box, got {d!r:.80}")
    shape = d.get("shape")
    if (
        not isinstance(shape, list)
        or not shape
        or not all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in shape)
        or math.prod(shape) > MAX_SPACE_SIZE
    ):
        raise ValueError(
            f"{what}.shape: expected a list of positive integers of at most {MAX_SPACE_SIZE} "
            f"elements, got {shape!r:.80}"
        )
    if d.get("dtype") not in SPACE_DTYPES:
        raise ValueError(f"{what}.dtype: expected one of {SPACE_DTYPES}, got {d.get('dtype')!r}")
    dtype = np.dtype(d["dtype"])
    bounds = []
    for key in ("low", "high"):
        try:
            b = np.asarray(d.get(key), dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{what}.{key}: expected a number or nested list of numbers") from None
        if b.shape not in ((), tuple(shape)):
            raise ValueError(
                f"{what}.{key}: shape {b.shape} does not match the space's {tuple(shape)}"
            )
        if np.isnan(b).any():
            raise ValueError(f"{what}.{key}: expected numbers (or .inf, -.inf), got a NaN")
        bounds.append(np.broadcast_to(b, shape).astype(dtype))
    if (bounds[0] > bounds[1]).any():
        raise ValueError(f"{what}: low exceeds high (expected low <= high everywhere)")
    try:
        return spaces.Box(low=bounds[0], high=bounds[1], shape=tuple(shape), dtype=dtype)
    except ValueError as exc:  # gymnasium's own checks of the bounds
        raise ValueError(f"{what}: {' '.join(str(exc).split())[:200]}") from None


def _net_arch_ok(arch: Any) -> bool:
    def layers(x):
        return (
            isinstance(x, list)
            and len(x) <= MAX_LAYERS
            and all(
                isinstance(n, int) and not isinstance(n, bool) and 0 < n <= MAX_WIDTH for n in x
            )
        )

    if isinstance(arch, Mapping):
        return set(arch) <= {"pi", "vf", "qf"} and all(layers(v) for v in arch.values())
    return arch is None or layers(arch)


def _plain_kwargs(policy) -> dict:
    """The policy's constructor arguments as plain data (for ``agent.yaml``)."""
    import torch as th

    params = dict(policy._get_constructor_parameters())
    if hasattr(policy, "share_features_extractor"):
        # Not among SB3's constructor parameters, though the constructor takes it.
        params["share_features_extractor"] = bool(policy.share_features_extractor)
    if _recurrent(policy):  # RecurrentPPO's LSTM: not among its constructor parameters either
        params.update(_lstm_kwargs(policy))
    out: dict[str, Any] = {}
    for key, value in params.items():
        if key in _NOT_WRITTEN or value is None:
            continue
        if key == "activation_fn":
            name = getattr(value, "__name__", repr(value))
            if name not in ACTIVATIONS or getattr(th.nn, name) is not value:
                raise ValueError(f"cannot export activation_fn {name!r}: not one of {ACTIVATIONS}")
            out[key] = name
        elif key == "features_extractor_class":
            if value.__name__ not in FEATURES_EXTRACTORS:
                raise ValueError(
                    f"cannot export features_extractor_class {value.__name__!r}: not one of "
                    f"{FEATURES_EXTRACTORS}"
                )
            out[key] = value.__name__
        elif key == "features_extractor_kwargs":
            if value:
                raise ValueError(f"cannot export features_extractor_kwargs {value!r}")
        elif key == "net_arch":
            out[key] = yaml.safe_load(yaml.safe_dump(value))  # lists/dicts of ints
        elif key in _BOOL_KEYS:
            out[key] = bool(value)
        elif key in _FLOAT_KEYS:
            out[key] = float(value)
        elif key in _INT_KEYS:
            out[key] = int(value)
        else:
            raise ValueError(f"cannot export policy argument {key}={value!r}: not known here")
    return out


def _lstm_kwargs(policy) -> dict:
    """A recurrent policy's LSTM arguments, read off its modules; ``lstm_kwargs`` other than
    torch's defaults (which the format does not write) cannot be exported."""
    lstm = policy.lstm_actor
    if (
        not lstm.bias
        or lstm.batch_first
        or lstm.dropout != 0
        or lstm.bidirectional
        or getattr(lstm, "proj_size", 0) != 0
    ):
        raise ValueError(f"cannot export the LSTM {lstm!r}: only torch's default lstm_kwargs")
    return {
        "lstm_hidden_size": int(lstm.hidden_size),
        "n_lstm_layers": int(lstm.num_layers),
        "shared_lstm": bool(policy.shared_lstm),
        "enable_critic_lstm": policy.lstm_critic is not None,
    }


def _check_kwargs(cls, kwargs: Any, what: str) -> dict:
    """``agent.yaml``'s policy kwargs, checked, with classes named from the allowlists."""
    import torch as th
    from stable_baselines3.common.torch_layers import FlattenExtractor

    if not isinstance(kwargs, Mapping):
        raise ValueError(f"{what}: expected a mapping, got {kwargs!r:.80}")
    accepted = set(inspect.signature(cls.__init__).parameters) - set(_NOT_WRITTEN) - {"self"}
    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if key not in accepted:
            raise ValueError(
                f"{what}: {key!r} is not an argument of {cls.__name__}; expected one of "
                f"{sorted(accepted)}"
            )
        if key == "activation_fn":
            if value not in ACTIVATIONS:
                raise ValueError(f"{what}.activation_fn: {value!r} is not one of {ACTIVATIONS}")
            out[key] = getattr(th.nn, value)
        elif key == "features_extractor_class":
            if value not in FEATURES_EXTRACTORS:
                raise ValueError(
                    f"{what}.features_extractor_class: {value!r} is not one of "
                    f"{FEATURES_EXTRACTORS}"
                )
            out[key] = FlattenExtractor
        elif key == "net_arch":
            if not _net_arch_ok(value):
                raise ValueError(
                    f"{what}.net_arch: expected a list of at most {MAX_LAYERS} layer widths "
                    f"in 1..{MAX_WIDTH} (or a mapping of pi/vf/qf to such lists), got {value!r:.80}"
                )
            out[key] = value
        elif key in _BOOL_KEYS:
            if not isinstance(value, bool):
                raise ValueError(f"{what}.{key}: expected true or false, got {value!r:.40}")
            out[key] = value
        elif key in _FLOAT_KEYS:
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise ValueError(f"{what}.{key}: expected a finite number, got {value!r:.40}")
            out[key] = float(value)
        elif key in _INT_KEYS:
            top = _INT_KEYS[key]
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= top:
                raise ValueError(
                    f"{what}.{key}: expected an integer in 1..{top}, got {value!r:.40}"
                )
            out[key] = value
        else:
            raise ValueError(f"{what}: {key!r} cannot be read from a safe agent file")
    return out


def _policy_class(name: Any, algo: str, what: str):
    import importlib

    if not isinstance(name, str) or name not in POLICY_CLASSES:
        raise ValueError(f"{what}: policy class {name!r} is not one of {sorted(POLICY_CLASSES)}")
    module, algos = POLICY_CLASSES[name]
    if algo not in algos:
        raise ValueError(f"{what}: policy class {name} is not used by algo {algo!r} ({algos})")
    return getattr(importlib.import_module(module), name)


def _read_yaml(path: Path, what: str) -> Any:
    """``yaml.safe_load`` of a small file; a tag that would construct an object, nesting
    deeper than :data:`MAX_YAML_DEPTH` and aliases expanding to more than
    :data:`MAX_YAML_ITEMS` are one line."""
    size = path.stat().st_size
    if size > MAX_YAML_BYTES:
        raise ValueError(f"{what} {str(path)!r}: {size} bytes, more than {MAX_YAML_BYTES}")
    try:
        with open(path, "rb") as f:  # no more than the limit, whatever the file does meanwhile
            data = f.read(MAX_YAML_BYTES + 1)
        if len(data) > MAX_YAML_BYTES:
            raise ValueError(f"{what} {str(path)!r}: more than {MAX_YAML_BYTES} bytes")
        doc = yaml.safe_load(data.decode("utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{what} {str(path)!r} is not plain YAML: {_yaml_problem(exc)}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{what} {str(path)!r} is not UTF-8 text") from None
    except RecursionError:
        raise ValueError(
            f"{what} {str(path)!r}: nested more than {MAX_YAML_DEPTH} levels deep"
        ) from None
    problem = _yaml_too_big(doc)
    if problem is not None:
        raise ValueError(f"{what} {str(path)!r}: {problem}")
    return doc


def _yaml_too_big(doc: Any) -> str | None:
    """Why ``doc`` (loaded YAML) is too big once its aliases are expanded, or too deep; None
    if it is neither. Walks it with a budget, so an alias bomb stops the walk early."""
    items, stack = 0, [(doc, 1)]
    while stack:
        x, depth = stack.pop()
        if depth > MAX_YAML_DEPTH:
            return f"nested more than {MAX_YAML_DEPTH} levels deep"
        items += 1 + (len(x) if isinstance(x, (str, bytes)) else 0)
        if items > MAX_YAML_ITEMS:
            return (
                f"more than {MAX_YAML_ITEMS} values and characters once its aliases (&, *) "
                "are expanded"
            )
        if isinstance(x, Mapping):
            stack.extend((v, depth + 1) for kv in x.items() for v in kv)
        elif isinstance(x, (list, tuple, set)):
            stack.extend((v, depth + 1) for v in x)
    return None


def _yaml_problem(exc: Exception) -> str:
    """A YAML error in one line: the problem and where (PyYAML's message spans lines)."""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
    return " ".join(str(problem).split()) + where


# ---------------------------------------------------------------- writing
def export_policy(
    policy,
    dest: str | Path,
    *,
    name: str,
    algo: str,
    env_kwargs: Mapping[str, Any],
    base: str | None = None,
    vecnormalize=None,
    source: Mapping[str, Any] | None = None,
    suite: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``policy`` (an SB3 policy) and its VecNormalize statistics in the safe format.

    Writes ``dest/policy.safetensors``, ``dest/obs_norm.safetensors`` (if ``vecnormalize``
    normalises observations) and last ``dest/agent.yaml``, each atomically; returns
    ``dest/agent.yaml``. ``source`` (e.g. the converted file and its sha256) and ``suite`` (the
    suite trained on, as a run's config.yaml records it) are recorded.
    """
    from safetensors.numpy import save_file as save_numpy
    from safetensors.torch import save_file

    cls = type(policy).__name__
    algo = str(algo).lower()
    _check_name("name", name, "cannot export the agent")  # as the loader checks it
    if base is not None:
        _check_name("base", base, f"cannot export {name!r}")
    _policy_class(cls, algo, f"cannot export {name!r}")
    spec: dict[str, Any] = {
        "format": FORMAT,
        "name": str(name),
        "algo": algo,
    }
    if base is not None:
        spec["base"] = str(base)
    spec["env_kwargs"] = yaml.safe_load(yaml.safe_dump(dict(env_kwargs), sort_keys=False))
    spec["policy"] = {"class": cls, "kwargs": _plain_kwargs(policy)}
    spec["observation_space"] = _space_to_dict(policy.observation_space)
    spec["action_space"] = _space_to_dict(policy.action_space)
    out = Path(dest)
    out.mkdir(parents=True, exist_ok=True)
    # Cloned tensors: a state_dict may share storage between names, which safetensors refuses.
    state = {k: v.detach().cpu().clone().contiguous() for k, v in policy.state_dict().items()}
    write_atomic(out / WEIGHTS_FILE, lambda p: save_file(state, p, metadata={"format": FORMAT}))
    spec["weights"] = {"file": WEIGHTS_FILE, "sha256": sha256_file(out / WEIGHTS_FILE)}
    spec["normalize"] = None
    if vecnormalize is not None and getattr(vecnormalize, "norm_obs", False):
        rms = vecnormalize.obs_rms
        if isinstance(rms, Mapping):
            raise ValueError(f"cannot export {name!r}: dict observations are not supported")
        arrays = {"mean": np.ascontiguousarray(rms.mean), "var": np.ascontiguousarray(rms.var)}
        write_atomic(out / NORM_FILE, lambda p: save_numpy(arrays, p))
        spec["normalize"] = {
            "file": NORM_FILE,
            "sha256": sha256_file(out / NORM_FILE),
            "clip_obs": float(vecnormalize.clip_obs),
            "epsilon": float(vecnormalize.epsilon),
            "count": float(rms.count),
        }
    if source:
        spec["converted_from"] = dict(source)
    if suite:  # the suite trained on: version, hash, scenario hashes (learn.settings)
        spec["suite"] = yaml.safe_load(yaml.safe_dump(dict(suite), sort_keys=False))
    text = yaml.safe_dump(spec, sort_keys=False, width=100)
    write_atomic(out / AGENT_FILE, text)
    return out / AGENT_FILE


# ---------------------------------------------------------------- reading
def _data_file(folder: Path, entry: Any, what: str) -> tuple[Path, bytes]:
    """The file an ``agent.yaml`` entry names (beside it) and its bytes, read once: their size
    and sha256 checked, and the safetensors header's length. What is loaded is these bytes,
    so the file cannot change between the check and the load."""
    if not isinstance(entry, Mapping) or not isinstance(entry.get("file"), str):
        raise ValueError(f"{what}: expected a mapping with file and sha256")
    fname = entry["file"]
    if Path(fname).name != fname or not fname.endswith(".safetensors"):
        raise ValueError(
            f"{what}.file: {fname!r:.80}: expected a .safetensors file name beside agent.yaml"
        )
    path = folder / fname
    _check_in_folder(path, folder, what)
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size <= MAX_WEIGHTS_BYTES:
            data = f.read(MAX_WEIGHTS_BYTES + 1)
            size = len(data)  # a file that grew since the fstat
    if size > MAX_WEIGHTS_BYTES:
        raise ValueError(f"{what}: {str(path)!r} has {size} bytes, more than {MAX_WEIGHTS_BYTES}")
    digest = hashlib.sha256(data).hexdigest()
    if entry.get("sha256") != digest:
        raise ValueError(
            f"{what}: {str(path)!r} has sha256 {digest}, agent.yaml says "
            f"{entry.get('sha256')!r:.80} (a changed or truncated file)"
        )
    _header_size(data, path, what)
    return path, data


def _check_in_folder(path: Path, folder: Path, what: str) -> None:
    """``path`` is a regular file in ``folder``: not a folder, FIFO or device, and not a
    symbolic link to a file elsewhere (the agent folder may itself be reached through one)."""
    if not path.exists() and not path.is_symlink():
        raise ValueError(f"{what}: {str(path)!r} does not exist")
    real = path.resolve()
    if real.parent != folder.resolve():
        raise ValueError(
            f"{what}: {str(path)!r} is a link to {str(real)!r}, outside the agent folder "
            "(expected a file in the folder)"
        )
    if not real.is_file():
        kind = "a folder" if real.is_dir() else "not a regular file"
        raise ValueError(f"{what}: {str(path)!r} is {kind} (expected a file)")


def _header_size(data: bytes, path: Path, what: str) -> None:
    """The safetensors header's length (the file's first 8 bytes) is at most
    :data:`MAX_HEADER_BYTES`, before safetensors parses it (a file too short for its header
    is left to safetensors, which says it is not readable)."""
    n = int.from_bytes(data[:8], "little") if len(data) >= 8 else 0
    if n > MAX_HEADER_BYTES:
        raise ValueError(
            f"{what}: {str(path)!r} has a header of {n} bytes, expected a safetensors header "
            f"of at most {MAX_HEADER_BYTES}"
        )


def _read_tensors(data: bytes, path: Path, module: str, what: str) -> dict:
    """The tensors of a safetensors file's ``data`` (as :func:`_data_file` read and checked
    them), with ``safetensors.<module>``; an unreadable file is one line."""
    import importlib

    from safetensors import SafetensorError

    try:
        return importlib.import_module(f"safetensors.{module}").load(data)
    except (KeyError, TypeError) as exc:  # numpy has no type for e.g. BF16, torch for F8_E8M0
        msg = " ".join(str(exc).split())[:80]
        expected = (
            "floating-point numbers (F16, F32 or F64)"
            if module == "numpy"
            else "the architecture's float32 weights"
        )
        raise ValueError(
            f"{what}: {str(path)!r} holds a tensor of a dtype {module} has no type for ({msg}), "
            f"expected {expected}"
        ) from None
    except (SafetensorError, OSError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        raise ValueError(
            f"{what}: {str(path)!r} is not a readable safetensors file ({msg})"
        ) from None


def _tensor_shapes(data: bytes, path: Path, what: str) -> list[list[int]]:
    """The shape of every tensor in the weights' ``data``, parsed and checked by safetensors
    without building any array (so without torch; its copy of the data lives only while this
    runs)."""
    from safetensors import SafetensorError, deserialize

    try:
        return [t["shape"] for _, t in deserialize(data)]
    except (SafetensorError, OSError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        raise ValueError(
            f"{what}: weights: {str(path)!r} is not a readable safetensors file ({msg})"
        ) from None


def read_spec(path: str | Path) -> dict:
    """``agent.yaml`` read and checked (fields, allowlists, bounds), without building anything."""
    p = Path(path)
    what = str(p)
    spec = _read_yaml(p, "agent file")
    if not isinstance(spec, Mapping):
        raise ValueError(f"agent file {what!r}: expected a mapping at the top level")
    if spec.get("format") != FORMAT:
        raise ValueError(f"agent file {what!r}: format {spec.get('format')!r}, expected {FORMAT!r}")
    for key in ("name", "algo", "env_kwargs", "policy", "observation_space", "action_space"):
        if key not in spec:
            raise ValueError(f"agent file {what!r}: missing key {key!r}")
    if not isinstance(spec["env_kwargs"], Mapping):
        raise ValueError(f"agent file {what!r}: env_kwargs must be a mapping")
    if not isinstance(spec["policy"], Mapping):
        raise ValueError(f"agent file {what!r}: policy must be a mapping with class and kwargs")
    for key in ("name", "base"):
        if key == "name" or spec.get(key) is not None:
            _check_name(key, spec.get(key), f"agent file {what!r}")
    if not isinstance(spec["algo"], str):
        raise ValueError(f"agent file {what!r}: algo {spec['algo']!r:.80}: expected a string")
    return dict(spec)


def _check_name(key: str, value: Any, what: str) -> None:
    """``value`` (an agent's ``name`` or ``base``) is a plain name: the board prints it in
    Markdown tables, so no ``|``, newline or markup; one line naming it otherwise."""
    if not (isinstance(value, str) and NAME_PATTERN.fullmatch(value)):
        raise ValueError(
            f"{what}: {key} {value!r:.80}: expected a name of at most 100 letters, digits, "
            "spaces and _.+=@- (starting with a letter or digit)"
        )


def _least_parameters(cls, kwargs: Mapping[str, Any], obs_space, act_space) -> int:
    """A lower bound on the number of parameters the policy class ``cls`` has with ``kwargs``
    (checked): the weight matrices of its hidden layers and LSTMs, whose sizes agent.yaml
    gives (biases and output layers not counted). A weights file holding fewer cannot match,
    and the policy is not built: it would allocate them all first."""
    defaults = {
        k: v.default
        for k, v in inspect.signature(cls).parameters.items()
        if v.default is not inspect.Parameter.empty
    }
    kw = {**defaults, **kwargs}
    obs, act = math.prod(obs_space.shape), math.prod(act_space.shape)
    arch = kw.get("net_arch")
    critic_key = (
        "vf" if cls.__name__ in ("ActorCriticPolicy", "RecurrentActorCriticPolicy") else "qf"
    )
    if isinstance(arch, Mapping):
        pi, critic = arch.get("pi") or [], arch.get(critic_key) or []
    else:
        pi = critic = arch or []

    def chain(first: int, widths: list) -> int:  # the weights of first -> widths[0] -> ...
        dims = [first, *widths]
        return sum(a * b for a, b in zip(dims[:-1], dims[1:], strict=True))

    if cls.__name__ in ("SACPolicy", "TD3Policy"):
        return chain(obs, pi) + int(kw.get("n_critics") or 1) * chain(obs + act, critic)
    if cls.__name__ == "RecurrentActorCriticPolicy":
        h, layers = int(kw["lstm_hidden_size"]), int(kw["n_lstm_layers"])
        lstm = 4 * h * (obs + h) + (layers - 1) * 4 * h * 2 * h  # weight_ih and weight_hh
        critic_lstm = bool(kw.get("enable_critic_lstm")) and not kw.get("shared_lstm")
        return lstm * (2 if critic_lstm else 1) + chain(h, pi) + chain(h, critic)
    return chain(obs, pi) + chain(obs, critic)


def _check_env_kwargs(p: Path, env_kwargs: Mapping, obs_space, act_space, what: str) -> None:
    """``env_kwargs`` describe a valid env (as the leaderboard builds it, on the paper
    scenario: :func:`contour_env.envs.config.make_config`) whose observation and action
    shapes are the agent's spaces'; one line naming the file otherwise."""
    from contour_env.envs.config import make_config, make_spaces

    kwargs = eval_env_kwargs(str(p), {"env_kwargs": dict(env_kwargs)}, "numpy")
    try:
        env_spaces = make_spaces(make_config(**kwargs))
    except (ValueError, TypeError) as exc:
        msg = " ".join(str(exc).split())[:600]
        raise ValueError(f"{what}: env_kwargs: {msg}") from None
    for key, own, env in zip(
        ("observation_space", "action_space"), (obs_space, act_space), env_spaces, strict=True
    ):
        if tuple(own.shape) != tuple(env.shape):
            raise ValueError(
                f"{what}: {key} has shape {tuple(own.shape)}, its env_kwargs give "
                f"{tuple(env.shape)}: check env_kwargs (obs_features, obs_history, action_mode)"
            )


def check_safe_agent(path: str | Path) -> dict:
    """Every check of :func:`load_safe_agent` that needs no policy built: ``agent.yaml``'s
    fields, allowlists and bounds (its size with aliases expanded, ``name`` and ``base`` as
    plain names, ``env_kwargs`` a valid env with the agent's spaces), the files (regular files
    in the folder, not links out of it) and their hashes, the safetensors headers (at most
    :data:`MAX_HEADER_BYTES`; the weights at least as many as the architecture's hidden
    layers need) and the normalisation arrays (finite, ``var >= 0``). Returns the checked
    parts (``spec``, ``cls``, ``kwargs``, the spaces, ``weights_file`` and ``weights``, its
    bytes as checked, which :func:`load_safe_agent` loads, ``normalizer``, ``files``).

    It builds no torch module and runs no torch computation, so a process that forks workers
    afterwards (the leaderboard's pool) has started no thread pool they would inherit.
    """

    p = Path(path)
    if p.is_dir():
        p = p / AGENT_FILE
    if not p.exists() and not p.is_symlink():
        raise ValueError(f"agent file {str(p)!r} does not exist")
    _check_in_folder(p, p.parent, f"agent file {str(p)!r}")
    spec = read_spec(p)
    what = f"agent file {str(p)!r}"
    algo = str(spec["algo"]).lower()
    spec["algo"] = algo
    cls = _policy_class(spec["policy"].get("class"), algo, what)
    kwargs = _check_kwargs(cls, spec["policy"].get("kwargs") or {}, f"{what}: policy.kwargs")
    obs_space = _space_from_dict(spec["observation_space"], f"{what}: observation_space")
    act_space = _space_from_dict(spec["action_space"], f"{what}: action_space")
    _check_env_kwargs(p, spec["env_kwargs"], obs_space, act_space, what)
    weights_file, weights = _data_file(p.parent, spec.get("weights"), f"{what}: weights")
    held = sum(math.prod(shape) for shape in _tensor_shapes(weights, weights_file, what))
    least = _least_parameters(cls, kwargs, obs_space, act_space)
    if least > held:  # checked before the policy is built: it would allocate them all
        raise ValueError(
            f"{what}: the architecture it describes has at least {least} parameters, the "
            f"weights file {str(weights_file)!r} holds {held}"
        )
    files = [p, weights_file]
    normalizer = None
    norm = spec.get("normalize")
    if norm is not None:
        norm_file, norm_data = _data_file(p.parent, norm, f"{what}: normalize")
        arrays = _read_tensors(norm_data, norm_file, "numpy", f"{what}: normalize")
        shape = obs_space.shape
        for key in ("mean", "var"):
            a = arrays.get(key)
            if a is None or a.shape != shape or a.dtype.kind != "f":
                got = None if a is None else (a.shape, str(a.dtype))
                raise ValueError(
                    f"{what}: normalize {key!r} must be a float array of shape {shape}, got {got}"
                )
            bad = ~np.isfinite(a) | ((a < 0) if key == "var" else False)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                expected = "a finite number >= 0" if key == "var" else "a finite number"
                raise ValueError(
                    f"{what}: normalize {key!r}[{i}] is {float(a.flat[i])}, expected {expected}"
                )
        nums = {}
        for key in ("clip_obs", "epsilon", "count"):
            v = norm.get(key, 0.0 if key == "count" else None)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not (v >= 0 if key == "count" else v > 0)
                or (key != "clip_obs" and not math.isfinite(v))
            ):
                expected = {"clip_obs": "> 0", "epsilon": "> 0, finite", "count": ">= 0, finite"}
                raise ValueError(
                    f"{what}: normalize.{key} must be a number {expected[key]}, got {v!r:.40}"
                )
            nums[key] = float(v)
        normalizer = ObsNormalizer(arrays["mean"], arrays["var"], **nums)
        files.append(norm_file)
    return {
        "path": p,
        "spec": spec,
        "cls": cls,
        "kwargs": kwargs,
        "observation_space": obs_space,
        "action_space": act_space,
        "weights_file": weights_file,
        "weights": weights,
        "normalizer": normalizer,
        "files": files,
    }


def load_safe_agent(path: str | Path) -> SafeAgent:
    """Load a safe agent (``agent.yaml`` or its folder); every bad field is one ``ValueError``
    line naming the file and the field (:func:`check_safe_agent`, then the weights' names,
    shapes and dtypes against the policy built). Nothing is unpickled and no named class
    outside the allowlists is constructed."""
    import torch as th

    c = check_safe_agent(path)
    what = f"agent file {str(c['path'])!r}"
    tensors = _read_tensors(c.pop("weights"), c["weights_file"], "torch", f"{what}: weights")
    kwargs = dict(c["kwargs"])
    # The weights loaded below replace every initial one, so the orthogonal initialisation
    # (QR factorisations: tens of ms with two busy threads, for every job the leaderboard
    # runs) is skipped; the attribute is set back, so the policy describes itself as before.
    ortho = "ortho_init" in inspect.signature(c["cls"]).parameters
    ortho_init = bool(kwargs.pop("ortho_init", True)) if ortho else None
    with th.random.fork_rng():  # the constructor's random initialisation leaves no trace
        policy = c["cls"](
            c["observation_space"],
            c["action_space"],
            lambda _: 0.0,
            **kwargs,
            **({"ortho_init": False} if ortho else {}),
        )
    if ortho:
        policy.ortho_init = ortho_init
    expected = policy.state_dict()
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing or extra:
        which = f"lacks {missing[0]!r}" if missing else f"has an unexpected {extra[0]!r}"
        raise ValueError(f"{what}: the weights file {which} for the architecture it describes")
    for k, v in expected.items():
        t = tensors[k]
        if tuple(t.shape) != tuple(v.shape) or t.dtype != v.dtype:
            raise ValueError(
                f"{what}: weight {k!r} has shape {tuple(t.shape)} ({t.dtype}), the "
                f"architecture expects {tuple(v.shape)} ({v.dtype})"
            )
        if t.is_floating_point() and not bool(th.isfinite(t).all()):
            raise ValueError(
                f"{what}: weight {k!r} holds {'NaN' if t.isnan().any() else 'inf'} values, "
                "expected finite numbers"
            )
    policy.load_state_dict(tensors, strict=True)
    policy.set_training_mode(False)
    return SafeAgent(c["spec"], policy, c["normalizer"], c["files"])


# ---------------------------------------------------------------- converting a trusted file
def _load_trusted_sb3(path: Path, algo: str):
    """``cls.load`` of a trusted SB3 file; unreadable files are one line."""
    import importlib

    if algo not in ALGO_CLASSES:
        raise ValueError(f"{str(path)!r}: algo {algo!r} has no safe format here")
    module, name = ALGO_CLASSES[algo]
    try:
        cls = getattr(importlib.import_module(module), name)
    except ImportError:
        raise ValueError(
            f"{str(path)!r}: algo {algo!r} needs {module}, which does not import"
        ) from None
    try:
        return cls.load(str(path), device="cpu")
    except Exception as exc:  # noqa: BLE001 - any unreadable file is one line
        msg = " ".join(str(exc).split())[:200]
        raise ValueError(
            f"{str(path)!r} is not a readable SB3 model file ({type(exc).__name__}: {msg})"
        ) from None


def eval_env_kwargs(path_or_policy, cfg: dict, engine: str) -> dict:
    """The env kwargs an evaluation runs the agent with: its own, every episode run to its
    end, and ``engine`` ("auto": the compiled simulator where it supports the scenario and
    the base controller, else numpy). The leaderboard's (:mod:`contour_env.learn.agents`), and
    what ``--convert`` checks the model's spaces against."""
    kwargs = dict(cfg["env_kwargs"])
    if isinstance(path_or_policy, (str, Path)) and "object" not in cfg:
        from contour_env.envs.config import LEGACY_AGENT_OBSERVE

        kwargs.setdefault("observe", LEGACY_AGENT_OBSERVE)  # files from before the option
    kwargs.pop("scenario", None)
    kwargs.pop("render_mode", None)
    # Evaluation runs every episode to its end, like the classical controllers' runs.
    kwargs.update(
        max_contour_error_m=np.inf, max_joint_error_rad=np.inf, max_joint_speed_rad_s=np.inf
    )
    kwargs["engine"] = engine  # the env resolves "auto" (and "v0.1") itself: envs.config
    return kwargs


def _policy_module(path: Path) -> str | None:
    """The module of the policy class a model file names, read from the plain JSON of its
    ``data`` member (nothing unpickled); None if it cannot be read."""
    import json
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
        module = data["policy_class"]["__module__"]
    except Exception:  # noqa: BLE001 - unreadable here: the loader says why
        return None
    return module if isinstance(module, str) else None


def _check_algo(path: Path, algo: str, what: str) -> None:
    """The config's ``algo`` uses the policy class the model file holds (one line if not)."""
    module = _policy_module(path)
    known = {m: (name, algos) for name, (m, algos) in POLICY_CLASSES.items()}
    if module in known and algo in ALGO_CLASSES and algo not in known[module][1]:
        name, algos = known[module]
        raise ValueError(
            f"--convert: {what}: its algo {algo!r} does not match the model: {str(path)!r} "
            f"holds the policy class {name} (of {' / '.join(algos)})"
        )


def _env_spaces(path: Path, env_kwargs: Any, what: str):
    """(observation_space, action_space) of the env ``env_kwargs`` describes, as the
    leaderboard builds it (:func:`contour_env.learn.agents.run_agent`'s env kwargs, validated
    by :func:`contour_env.envs.config.make_config`); nothing is run."""
    from contour_env.envs.config import make_config, make_spaces

    if not isinstance(env_kwargs, Mapping):
        raise ValueError(f"--convert: {what}: env_kwargs must be a mapping of the env's settings")
    kwargs = eval_env_kwargs(str(path), {"env_kwargs": dict(env_kwargs)}, "numpy")
    try:
        return make_spaces(make_config(**kwargs))
    except (ValueError, TypeError) as exc:
        msg = " ".join(str(exc).split())
        raise ValueError(f"--convert: {what}: env_kwargs: {msg}") from None


def _check_out(out: Path) -> None:
    """``out`` is a folder or can be made one: no file in its place or above it."""
    folder = file_in_the_way(out)
    if folder is not None:
        which = "" if folder == out else f": {str(folder)!r} is a file"
        raise ValueError(f"--convert: --out {str(out)!r} is not a folder{which}")
    denied = unwritable(out)
    if denied is not None:
        where, why = denied
        raise ValueError(f"--convert: --out {str(out)!r}: {str(where)!r} cannot be written ({why})")


def _zoo_run(p: Path):
    """The rl-baselines3-zoo run at ``p`` when it has no ``model.zip`` / ``config.yaml`` of
    ours (:func:`contour_env.learn.zoo.find_zoo_run`), else None."""
    from contour_env.learn.zoo import find_zoo_run

    ours = p / "model.zip" if p.is_dir() else p.parent / "config.yaml"
    return None if ours.is_file() else find_zoo_run(p)


def convert(path: str | Path, dest: str | Path | None = None, force: bool = False) -> Path:
    """Convert a TRUSTED SB3 agent (``model.zip`` with ``config.yaml`` and, if any,
    ``vecnormalize.pkl`` beside it, or an rl-baselines3-zoo run folder or its ``<env>.zip``,
    :mod:`contour_env.learn.zoo`; this unpickles them) into the safe format in ``dest``
    (default: the model's folder). Before anything is written, ``dest`` is checked to be a
    folder (or makeable), the config's ``env_kwargs`` to describe a valid env whose observation
    and action shapes are the model's, and its ``algo`` to use the model's policy class. The
    rebuilt policy's actions on 256 observations (and the normalised observations) are checked
    bitwise against the original's. Returns ``dest/agent.yaml``."""
    import pickle

    p = Path(path)
    zoo = _zoo_run(p)  # an rl-baselines3-zoo run: its <env>.zip, args.yml, vecnormalize.pkl
    if zoo is not None:
        p, cfg = zoo.model, zoo.config()
    if p.is_dir():
        p = p / "model.zip"
    if not p.is_file():
        raise ValueError(f"--convert: {str(p)!r} does not exist")
    cfg_file = p.parent / "config.yaml"
    if zoo is None and not cfg_file.is_file():
        raise ValueError(f"--convert: no config.yaml beside {str(p)!r} (algo and env_kwargs)")
    if zoo is None:
        cfg = _read_yaml(cfg_file, "config file")
    if not isinstance(cfg, Mapping):
        raise ValueError(f"--convert: {str(cfg_file)!r} is not a mapping")
    what = repr(str(cfg_file)) if zoo is None else f"the zoo run {str(zoo.params_dir)!r}"
    algo = str(cfg.get("algo", "")).lower()
    out = Path(dest) if dest is not None else p.parent
    _check_out(out)
    if (out / AGENT_FILE).exists() and not force:
        raise ValueError(f"--convert: {str(out / AGENT_FILE)!r} exists; pass --force to replace it")
    # Everything is checked before a file is written: the env the config describes (its
    # spaces, against the model's below) and the algo against the model's policy class.
    obs_space, act_space = _env_spaces(p, cfg.get("env_kwargs") or {}, what)
    _check_algo(p, algo, what)
    model = _load_trusted_sb3(p, algo)
    for kind, env_space, own in (
        ("observations", obs_space, model.policy.observation_space),
        ("actions", act_space, model.policy.action_space),
    ):
        if tuple(own.shape) != tuple(env_space.shape):
            raise ValueError(
                f"--convert: {what}: its env_kwargs give {kind} of shape "
                f"{tuple(env_space.shape)}, the model's policy has {tuple(own.shape)}: check "
                "env_kwargs (obs_features, obs_history, action_mode, gains)"
            )
    vecnorm = None
    stats = p.parent / "vecnormalize.pkl" if zoo is None else zoo.params_dir / "vecnormalize.pkl"
    if stats.is_file():
        with open(stats, "rb") as f:
            vecnorm = pickle.load(f)  # trusted: the caller vouches for this file
    # Written and checked in a folder of its own inside ``out``, then moved in (agent.yaml
    # last): a failed check leaves ``out`` as it was, and no folder it did not have.
    made = [d for d in (out, *out.parents) if not d.exists()]
    out.mkdir(parents=True, exist_ok=True)
    try:
        with tempfile.TemporaryDirectory(dir=out, prefix=".convert-") as tmp:
            written = export_policy(
                model.policy,
                tmp,
                name=str(cfg.get("name") or p.parent.name),
                algo=algo,
                env_kwargs=cfg.get("env_kwargs") or {},
                base=cfg.get("base"),
                vecnormalize=vecnorm,
                source={"file": p.name, "sha256": sha256_file(p)},
                suite=cfg.get("suite") if isinstance(cfg.get("suite"), Mapping) else None,
            )
            _check_same_actions(model, vecnorm, load_safe_agent(written))
            for f in sorted(Path(tmp).iterdir(), key=lambda f: f.name == AGENT_FILE):
                os.replace(f, out / f.name)
    except BaseException:
        for d in made:  # the innermost first; only folders this call made, left empty
            with contextlib.suppress(OSError):
                d.rmdir()
        raise
    return out / AGENT_FILE


def _check_same_actions(model, vecnorm, agent: SafeAgent, n: int = 256) -> None:
    """The safe agent acts bitwise as the SB3 model (and normalises as its VecNormalize)."""
    shape = model.observation_space.shape
    obs = np.random.default_rng(0).normal(scale=3.0, size=(n, *shape))
    if vecnorm is not None:
        a, b = vecnorm.normalize_obs(obs), agent.normalizer.normalize_obs(obs)
        if not np.array_equal(a, b):
            raise ValueError("conversion check failed: normalised observations differ")
        obs = a
    obs = obs.astype(np.float32)
    if _recurrent(model.policy):  # three steps of the same rows: the LSTM state carried
        ref = RecurrentRowwisePredictor(model)
        ours, theirs, s_ours, s_theirs = [], [], None, None
        for t in range(3):
            start = np.full(n, t == 0)
            a, s_ours = agent.predict(obs, s_ours, start)
            b, s_theirs = ref.predict(obs, s_theirs, start)
            ours.append(a)
            theirs.append(b)
        ours, theirs = np.stack(ours), np.stack(theirs)
    else:
        ours = agent.predict(obs)[0]
        theirs = RowwisePredictor(model, direct=False).predict(obs)[0]  # SB3's own, row by row
    if ours.dtype != theirs.dtype or not np.array_equal(ours, theirs):
        raise ValueError("conversion check failed: the rebuilt policy's actions differ")


# ---------------------------------------------------------------- command line
def handles(argv: Sequence[str]) -> bool:
    """Whether ``train/train.py``'s arguments ask for --convert or --export (this module)."""
    return any(a in ("--convert", "--export") or a.startswith("--convert=") for a in argv)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python train/train.py",
        description="Write an agent in the safe format the leaderboard loads by default.",
    )
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--convert",
        metavar="PATH",
        help="a TRUSTED SB3 model.zip (or its folder, with config.yaml), or an "
        "rl-baselines3-zoo run folder (logs/ppo/ContourTracking-v0_1): read it once "
        "(this unpickles it) and write agent.yaml and policy.safetensors",
    )
    g.add_argument(
        "--export",
        nargs=2,
        metavar=("RUN_DIR", "AGENT_DIR"),
        help="copy a finished run's model as an agent folder, in the safe format too",
    )
    ap.add_argument("--out", help="--convert: folder to write into (default: the model's)")
    ap.add_argument("--export-model", help="--export: best (default), final or revalidated")
    ap.add_argument("--force", action="store_true", help="replace existing files")
    return ap


def export_safe_agent(
    run_dir: str | Path, dest: str | Path, which: str = "best", force: bool = False
) -> Path:
    """A finished run's ``which`` model (best, final or revalidated) as a safe agent folder
    ``dest`` (``train.py --export``, ``sweep.py --export-best``): exported
    (:func:`contour_env.learn.runs.export_run`) and converted beside ``dest``, renamed into
    place when both succeed, so a failed conversion leaves no half agent folder behind. An
    existing ``dest`` is replaced only with ``force``, and only an agent folder. Returns its
    ``agent.yaml``; ValueError (one line) otherwise."""
    from contour_env.learn.errors import UsageError
    from contour_env.learn.runs import export_run  # not .training: an import cycle

    if Path(dest).exists() and not force:
        raise ValueError(f"agent folder {str(dest)!r} exists; pass --force to replace it")
    problem = replace_problem(dest, ("config.yaml", "agent.yaml"), "an agent folder")
    if problem is not None:
        raise ValueError(f"agent folder {str(dest)!r}: {problem}")
    # The folder's name is the agent's (export_run), checked before anything is written.
    _check_name("name", Path(dest).resolve().name, f"agent folder {str(dest)!r}")
    with atomic_folder(dest, replace=force) as work:
        try:
            folder = export_run(run_dir, work / Path(dest).name, which=which)
        except UsageError as exc:
            raise ValueError(str(exc)) from None
        convert(folder / "model.zip", folder, force=True)
        for f in folder.iterdir():
            f.replace(work / f.name)
        folder.rmdir()
    return Path(dest) / AGENT_FILE


def main(argv: Sequence[str] | None = None) -> int:
    """``--convert PATH [--out DIR]`` or ``--export RUN_DIR AGENT_DIR``; returns the status."""
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    args = build_parser().parse_args(argv)
    try:
        if args.convert and args.export_model is not None:
            raise ValueError(
                f"--export-model {args.export_model!r} is for --export; --convert converts "
                "the model file it is given"
            )
        if args.export and args.out is not None:
            raise ValueError("--out is for --convert; --export writes to its AGENT_DIR")
        if args.convert:
            written = convert(args.convert, args.out, force=args.force)
        else:
            run, dest = args.export
            written = export_safe_agent(run, dest, args.export_model or "best", args.force)
    except ValueError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    digest = sha256_file(written.parent / WEIGHTS_FILE)
    print(f"wrote {written} and {WEIGHTS_FILE} (sha256 {digest}); actions checked bitwise")
    return 0
