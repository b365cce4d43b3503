"""What each hyperparameter of a run configuration accepts, checked where the configuration is read.

A run configuration (``config.yml``, ``--set key=value``, the ``config.yml`` of a run whose policy is
loaded) names the keyword arguments of a stable-baselines3 algorithm (``hyperparams``) and of its policy
(``hyperparams.policy_kwargs``). SB3 and torch check few of them, and late: ``device: foo`` is a torch
``RuntimeError``, ``net_arch: [-5, 64]`` a negative tensor dimension, ``net_arch: [200000, 200000]`` asks
for 160 GB, ``gamma: nan`` trains on NaN. :func:`check_hyperparams` checks every key against the table
below (:data:`HYPERPARAMS`, :data:`POLICY_KWARGS`) before any of them reaches SB3, and refuses, in one line
naming the key:

- a key the algorithm does not take (each algorithm's keys are SB3's, :data:`ALGO_KEYS`);
- a value of the wrong kind or out of its range (a rate ``> 0``, a discount in ``[0, 1]``, whole numbers,
  booleans, ``lin_<rate>`` schedules, SAC's ``auto`` entropy);
- a class named by a string (``replay_buffer_class``, ``optimizer_class``, ``features_extractor_class``):
  a configuration is data, and vo-gym imports nothing it names (``action_noise`` is a kind of noise and
  its sigma, ``{normal: 0.2}``, from which vo-gym makes SB3's noise);
- a network beyond the caps: a layer wider than :data:`MAX_LAYER_WIDTH`, deeper than
  :data:`MAX_LAYERS`, or more than :data:`MAX_NET_PARAMETERS` weights between its hidden layers.

Once the spaces are known (the env is made, or a policy file's metadata is read),
:func:`check_model_memory` bounds the networks with their input and output layers and the replay or
rollout buffer (:data:`MAX_BUFFER_BYTES`), and :func:`check_space_size` bounds a space read from a file
(:data:`MAX_SPACE_SIZE`, e.g. ``Discrete(10**12)``). docs/limits.md lists every cap.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from vo_gym.core.config import shown

__all__ = [
    "HYPERPARAMS",
    "POLICY_KWARGS",
    "ALGO_KEYS",
    "ACTIVATIONS",
    "DEVICE_PATTERN",
    "MAX_LAYER_WIDTH",
    "MAX_LAYERS",
    "MAX_NET_PARAMETERS",
    "MAX_BUFFER_BYTES",
    "MAX_SPACE_SIZE",
    "check_hyperparams",
    "check_device",
    "check_model_memory",
    "check_space_size",
]

#: The widest hidden layer of ``net_arch``.
MAX_LAYER_WIDTH: int = 4096
#: The most hidden layers of one network of ``net_arch``.
MAX_LAYERS: int = 16
#: The most weights of one network (its hidden layers; with the spaces known, its input and output
#: layers too): 10 million floats are 40 MB, and SB3 keeps a few copies (the optimiser's moments, the
#: target networks, several critics).
MAX_NET_PARAMETERS: int = 10_000_000
#: The largest replay buffer (off-policy algorithms) or rollout buffer (on-policy ones), bytes.
MAX_BUFFER_BYTES: float = 4 * 2**30
#: The most entries of an observation or action space read from a policy file (a Box's size, a
#: Discrete's ``n``).
MAX_SPACE_SIZE: int = 1_000_000

#: The activation names of ``policy_kwargs.activation_fn`` (torch.nn classes).
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "silu", "gelu")
#: A torch device vo-gym accepts: ``cpu``, ``cuda``, ``cuda:N``, ``mps`` or ``auto`` (SB3's choice).
DEVICE_PATTERN = re.compile(r"(cpu|auto|mps|cuda(:\d{1,3})?)")


class _Bad(ValueError):
    """A value refused by a rule: its message says what the key accepts."""


def _number(v: Any) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise _Bad
    try:
        x = float(v)
    except OverflowError:
        raise _Bad from None
    if not math.isfinite(x):
        raise _Bad
    return x


def real(
    low: float | None = None, high: float | None = None, *, above: bool = False
) -> Callable[[Any], None]:
    """A finite real number in ``[low, high]`` (``(low, high]`` with ``above``)."""

    def check(v: Any) -> None:
        x = _number(v)
        if low is not None and (x < low or (above and x == low)):
            raise _Bad
        if high is not None and x > high:
            raise _Bad

    parts = []
    if low is not None:
        parts.append(f"> {low:g}" if above else f">= {low:g}")
    if high is not None:
        parts.append(f"<= {high:g}")
    check.__doc__ = "a finite number" + (" " + " and ".join(parts) if parts else "")
    return check


def whole(low: int, high: int | None = None) -> Callable[[Any], None]:
    """A whole number in ``[low, high]``."""

    def check(v: Any) -> None:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise _Bad
        if v < low or (high is not None and v > high):
            raise _Bad

    check.__doc__ = f"a whole number >= {low}" + (f" and <= {high}" if high is not None else "")
    return check


def flag(v: Any) -> None:
    """true or false"""
    if not isinstance(v, bool):
        raise _Bad


def one_of(*rules: Callable[[Any], None]) -> Callable[[Any], None]:
    def check(v: Any) -> None:
        for rule in rules:
            try:
                rule(v)
                return
            except _Bad:
                continue
        raise _Bad

    check.__doc__ = " or ".join(r.__doc__ or "" for r in rules)
    return check


def literal(*values: Any) -> Callable[[Any], None]:
    def check(v: Any) -> None:
        if not any(type(v) is type(x) and v == x for x in values):
            raise _Bad

    check.__doc__ = " or ".join(repr(x) for x in values)
    return check


def _positive_after(v: str, prefix: str) -> None:
    """``v`` is ``prefix`` followed by a finite number > 0 (``_Bad`` otherwise)."""
    try:
        x = float(v[len(prefix) :])
    except ValueError:
        raise _Bad from None
    if not (math.isfinite(x) and x > 0):
        raise _Bad


def schedule(v: Any) -> None:
    """a finite number > 0, or a linear schedule lin_<number > 0> such as lin_3e-4"""
    if isinstance(v, str) and v.startswith("lin_"):
        _positive_after(v, "lin_")
    elif not _number(v) > 0:
        raise _Bad


def sac_entropy(v: Any) -> None:
    """a finite number >= 0, 'auto' or 'auto_<number > 0>' (SAC's learned entropy and its start)"""
    if isinstance(v, str) and v.startswith("auto_"):
        _positive_after(v, "auto_")
    elif v != "auto" and not _number(v) >= 0:
        raise _Bad


def train_freq(v: Any) -> None:
    """a whole number >= 1, or [n, 'step'] / [n, 'episode']"""
    if isinstance(v, (list, tuple)):
        if len(v) != 2 or v[1] not in ("step", "episode"):
            raise _Bad
        v = v[0]
    whole(1, 10**9)(v)


def gradient_steps(v: Any) -> None:
    """a whole number >= 1, or -1 (as many as environment steps)"""
    if v != -1 or isinstance(v, bool):
        whole(1, 10**6)(v)


def no_class(v: Any) -> None:
    """null: it takes a Python class or object, which a configuration cannot name (vo-gym imports nothing a
    file names); leave it out"""
    if v is not None:
        raise _Bad


def action_noise(v: Any) -> None:
    """null, or {normal: SIGMA} or {ornstein_uhlenbeck: SIGMA} with SIGMA a finite number > 0 (SB3's
    exploration noise of that sigma, made by vo-gym from the name)"""
    if v is None:
        return
    if not isinstance(v, Mapping) or len(v) != 1:
        raise _Bad
    ((kind, sigma),) = v.items()
    if kind not in ("normal", "ornstein_uhlenbeck") or isinstance(sigma, bool):
        raise _Bad
    if not isinstance(sigma, (int, float)) or not math.isfinite(sigma) or sigma <= 0:
        raise _Bad


def optimizer_kwargs(v: Any) -> None:
    """a mapping of an optimiser's keyword arguments to finite numbers, booleans or short lists of numbers
    (e.g. {eps: 1.0e-5, weight_decay: 0.0})"""
    if not isinstance(v, Mapping) or len(v) > 16:
        raise _Bad
    for k, x in v.items():
        if not isinstance(k, str) or not k.isidentifier():
            raise _Bad
        if isinstance(x, bool):
            continue
        if isinstance(x, (list, tuple)):
            if len(x) > 4:
                raise _Bad
            for y in x:
                _number(y)
        else:
            _number(x)


_RATE = real(0.0, above=True)
_UNIT = real(0.0, 1.0)
_SIZE = whole(1, 10**9)

#: The rules of the algorithms' keyword arguments (``hyperparams.<key>``); ``policy_kwargs`` has its own
#: (:data:`POLICY_KWARGS`). Each key's rule is a function whose docstring says what it accepts; the keys
#: that share a rule are grouped by it.
HYPERPARAMS: dict[str, Callable[[Any], None]] = {
    **dict.fromkeys(("learning_rate", "clip_range"), schedule),
    **dict.fromkeys(("gamma", "gae_lambda", "tau"), _UNIT),
    **dict.fromkeys(("ent_coef", "vf_coef", "target_policy_noise", "target_noise_clip"), real(0.0)),
    **dict.fromkeys(("max_grad_norm", "rms_prop_eps"), _RATE),
    **dict.fromkeys(("batch_size", "buffer_size"), _SIZE),
    **dict.fromkeys(
        ("normalize_advantage", "use_sde", "optimize_memory_usage", "use_sde_at_warmup", "use_rms_prop"), flag
    ),
    # a Python class or object, which a configuration cannot name
    **dict.fromkeys(
        ("replay_buffer_class", "replay_buffer_kwargs", "rollout_buffer_class", "rollout_buffer_kwargs"),
        no_class,
    ),
    "n_steps": whole(1, 10**7),
    "n_epochs": whole(1, 10**4),
    "clip_range_vf": one_of(literal(None), schedule),
    "sde_sample_freq": whole(-1, 10**9),
    "target_kl": one_of(literal(None), _RATE),
    "stats_window_size": whole(1, 10**6),
    "learning_starts": whole(0, 10**12),
    "train_freq": train_freq,
    "gradient_steps": gradient_steps,
    "target_update_interval": whole(1, 10**9),
    "target_entropy": one_of(literal("auto"), real()),
    "policy_delay": whole(1, 10**6),
    "action_noise": action_noise,
}

#: Rules that differ for one algorithm: SAC's entropy coefficient may be learned (``auto``).
ALGO_RULES: dict[str, dict[str, Callable[[Any], None]]] = {"sac": {"ent_coef": sac_entropy}}

_ON = ("learning_rate", "n_steps", "gamma", "gae_lambda", "ent_coef", "vf_coef", "max_grad_norm", "use_sde",
       "sde_sample_freq", "rollout_buffer_class", "rollout_buffer_kwargs", "normalize_advantage",
       "stats_window_size", "policy_kwargs")  # fmt: skip
_OFF = ("learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
        "gradient_steps", "action_noise", "replay_buffer_class", "replay_buffer_kwargs",
        "optimize_memory_usage", "n_steps", "stats_window_size", "policy_kwargs")  # fmt: skip
#: The keys of each algorithm (stable-baselines3 2.x's keyword arguments, less ``seed``, ``device``,
#: ``verbose`` and ``tensorboard_log``, which are the configuration's own).
ALGO_KEYS: dict[str, frozenset[str]] = {
    "ppo": frozenset(_ON + ("batch_size", "n_epochs", "clip_range", "clip_range_vf", "target_kl")),
    "a2c": frozenset(_ON + ("rms_prop_eps", "use_rms_prop")),
    "sac": frozenset(
        _OFF
        + (
            "ent_coef",
            "target_update_interval",
            "target_entropy",
            "use_sde",
            "sde_sample_freq",
            "use_sde_at_warmup",
        )
    ),  # fmt: skip
    "td3": frozenset(_OFF + ("policy_delay", "target_policy_noise", "target_noise_clip")),
    "ddpg": frozenset(_OFF),
}


def _net_arch(v: Any) -> None:
    """a list of layer widths (whole numbers >= 1), or a mapping {pi: [...], vf: [...]} (ppo, a2c) or
    {pi: [...], qf: [...]} (sac, td3, ddpg) of such lists"""
    nets = list(v.values()) if isinstance(v, Mapping) else [v]
    if isinstance(v, Mapping) and (not v or not set(v) <= {"pi", "vf", "qf"}):
        raise _Bad
    for net in nets:
        if not isinstance(net, (list, tuple)):
            raise _Bad
        for w in net:
            if isinstance(w, (bool, np.bool_)) or not isinstance(w, (int, np.integer)) or w < 1:
                raise _Bad


#: The rules of ``hyperparams.policy_kwargs.<key>`` (the policy's keyword arguments); the keys a policy
#: of each kind takes are :data:`POLICY_KEYS`.
POLICY_KWARGS: dict[str, Callable[[Any], None]] = {
    "net_arch": _net_arch,
    "activation_fn": literal(*ACTIVATIONS),
    "ortho_init": flag,
    "log_std_init": real(-20.0, 20.0),
    "full_std": flag,
    "use_expln": flag,
    "squash_output": flag,
    "share_features_extractor": flag,
    "normalize_images": flag,
    "clip_mean": real(0.0, above=True),
    "n_critics": whole(1, 16),
    "optimizer_kwargs": optimizer_kwargs,
    "optimizer_class": no_class,
    "features_extractor_class": no_class,
    "features_extractor_kwargs": no_class,
}
_COMMON = ("net_arch", "activation_fn", "normalize_images", "optimizer_kwargs", "optimizer_class",
           "features_extractor_class", "features_extractor_kwargs", "share_features_extractor")  # fmt: skip
#: The policy keyword arguments of each algorithm's policy (SB3's ActorCriticPolicy, SACPolicy, TD3Policy).
POLICY_KEYS: dict[str, frozenset[str]] = {
    "ppo": frozenset(_COMMON + ("ortho_init", "log_std_init", "full_std", "use_expln", "squash_output")),
    "a2c": frozenset(_COMMON + ("ortho_init", "log_std_init", "full_std", "use_expln", "squash_output")),
    "sac": frozenset(_COMMON + ("log_std_init", "use_expln", "clip_mean", "n_critics")),
    "td3": frozenset(_COMMON + ("n_critics",)),
    "ddpg": frozenset(_COMMON + ("n_critics",)),
}


def _refuse(source: str, key: str, value: Any, rule: Callable[[Any], None]) -> ValueError:
    return ValueError(f"{source}: {key} must be {rule.__doc__}, got {shown(value)}")


def _networks(algo: str, net_arch: Any) -> list[list[int]]:
    """The hidden layers of each network of ``net_arch`` (SB3's defaults when it is not given)."""
    if net_arch is None:
        net_arch = [64, 64] if algo in ("ppo", "a2c") else [256, 256] if algo == "sac" else [400, 300]
    if isinstance(net_arch, Mapping):
        return [list(v) for v in net_arch.values()]
    return [list(net_arch)]


def _hidden_weights(net: list[int]) -> int:
    return sum(a * b + b for a, b in zip(net, net[1:]))


def check_hyperparams(algo: str, hyperparams: Mapping[str, Any], source: str = "config") -> None:
    """Check ``hyperparams`` of ``algo`` (see the module's docstring); raises a one-line ``ValueError``
    naming ``hyperparams.<key>`` (and ``source``)."""
    keys = ALGO_KEYS[algo]
    for key, value in hyperparams.items():
        name = f"hyperparams.{key}"
        if key in ("seed", "device", "verbose", "tensorboard_log"):
            raise ValueError(
                f"{source}: {name}: set it as the top-level key of the config, not a hyperparameter"
            )
        if not isinstance(key, str) or key not in keys:
            raise ValueError(
                f"{source}: {shown(name)} is not a parameter of {algo}; expected some of {sorted(keys)}"
            )
        if key == "policy_kwargs":
            _check_policy_kwargs(algo, value, source)
            continue
        rule = ALGO_RULES.get(algo, {}).get(key, HYPERPARAMS[key])
        try:
            rule(value)
        except _Bad:
            raise _refuse(source, name, value, rule) from None


def _check_policy_kwargs(algo: str, value: Any, source: str) -> None:
    if value is None:
        return
    if not isinstance(value, Mapping):
        raise ValueError(
            f"{source}: hyperparams.policy_kwargs must be a mapping of the policy's keyword arguments, got "
            f"{shown(value)}"
        )
    keys = POLICY_KEYS[algo]
    for key, v in value.items():
        name = f"hyperparams.policy_kwargs.{key}"
        if not isinstance(key, str) or key not in keys:
            raise ValueError(
                f"{source}: {shown(name)} is not a keyword argument of {algo}'s policy; expected some of "
                f"{sorted(keys)}"
            )
        rule = POLICY_KWARGS[key]
        try:
            rule(v)
        except _Bad:
            raise _refuse(source, name, v, rule) from None
    nets = _networks(algo, value.get("net_arch"))
    for net in nets:
        if len(net) > MAX_LAYERS or any(w > MAX_LAYER_WIDTH for w in net):
            raise ValueError(
                f"{source}: hyperparams.policy_kwargs.net_arch {shown(value.get('net_arch'))}: at most "
                f"{MAX_LAYERS} layers of at most {MAX_LAYER_WIDTH} units (vo_gym.agents.rl.schema.MAX_LAYERS "
                "and MAX_LAYER_WIDTH); to go beyond, raise them"
            )
        weights = _hidden_weights(net)
        if weights > MAX_NET_PARAMETERS:
            raise ValueError(
                f"{source}: hyperparams.policy_kwargs.net_arch {shown(value.get('net_arch'))} has {weights} "
                f"weights between its hidden layers, more than the cap of {MAX_NET_PARAMETERS} "
                "(vo_gym.agents.rl.schema.MAX_NET_PARAMETERS); to go beyond, raise it"
            )


def check_device(device: Any, source: str = "config") -> None:
    """``device``: ``cpu``, ``cuda``, ``cuda:N``, ``mps`` or ``auto`` (:data:`DEVICE_PATTERN`)."""
    if not isinstance(device, str) or not DEVICE_PATTERN.fullmatch(device):
        raise ValueError(
            f"{source}: device must be a torch device: 'cpu', 'cuda', 'cuda:N', 'mps' or 'auto', got "
            f"{shown(device)}"
        )


def _size(space: Any) -> int:
    """The entries of a Box, the ``n`` of a Discrete (the output units of a policy acting in it)."""
    n = getattr(space, "n", None)
    if n is not None:
        return int(n)
    return int(np.prod(getattr(space, "shape", ()) or (1,), dtype=object))


def check_space_size(space: Any, what: str = "space") -> None:
    """Refuse a space of more than :data:`MAX_SPACE_SIZE` entries (a Box's size, a Discrete's ``n``)."""
    size = _size(space)
    if size > MAX_SPACE_SIZE:
        raise ValueError(
            f"{what}: {shown(space)} has {size} entries, more than the cap of {MAX_SPACE_SIZE} "
            "(vo_gym.agents.rl.schema.MAX_SPACE_SIZE); to go beyond, raise it"
        )


def check_model_memory(
    cfg: Mapping[str, Any], observation_space: Any, action_space: Any, n_envs: int, *, buffers: bool = True,
    source: str = "config",
) -> None:  # fmt: skip
    """Refuse, before SB3 allocates them, the networks of ``cfg`` beyond :data:`MAX_NET_PARAMETERS` weights
    (each network with its input and output layers, for these spaces) and, with ``buffers``, a replay buffer
    (``buffer_size`` transitions) or a rollout buffer (``n_steps x n_envs`` steps) beyond
    :data:`MAX_BUFFER_BYTES`."""
    algo = cfg["algo"]
    hp = cfg.get("hyperparams") or {}
    obs, act = _size(observation_space), _size(action_space)
    for what, space in (("observation space", observation_space), ("action space", action_space)):
        check_space_size(space, f"{source}: the {what}")
    pk = hp.get("policy_kwargs") or {}
    for net in _networks(algo, pk.get("net_arch")):
        layers = [obs, *net, act + (1 if algo in ("ppo", "a2c") else 0)]
        weights = _hidden_weights(layers)
        if weights > MAX_NET_PARAMETERS:
            raise ValueError(
                f"{source}: a network of hyperparams.policy_kwargs.net_arch {shown(pk.get('net_arch'))} on "
                f"{obs} observations and {act} actions has {weights} weights, more than the cap of "
                f"{MAX_NET_PARAMETERS} (vo_gym.agents.rl.schema.MAX_NET_PARAMETERS); to go beyond, raise it"
            )
    if not buffers:
        return
    if algo in ("sac", "td3", "ddpg"):
        size = int(hp.get("buffer_size", 1_000_000))
        per = (obs * (1 if hp.get("optimize_memory_usage") else 2) + act + 2) * 4.0
        need, what = size * per, f"a replay buffer of {size} transitions (hyperparams.buffer_size)"
    else:
        steps = int(hp.get("n_steps", 2048 if algo == "ppo" else 5)) * int(n_envs)
        need, what = steps * (obs + act + 6) * 4.0, f"a rollout buffer of {steps} steps (n_steps x n_envs)"
    if need > MAX_BUFFER_BYTES:
        raise ValueError(
            f"{source}: {what} of {obs} observations and {act} actions needs {need / 2**30:.3g} GiB, "
            f"beyond the cap of {MAX_BUFFER_BYTES / 2**30:.3g} GiB "
            "(vo_gym.agents.rl.schema.MAX_BUFFER_BYTES); to go beyond, raise it"
        )
