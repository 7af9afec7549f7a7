"""Exported policies: an SB3 model's deterministic policy as a small dependency-free file.

```python
from glider_gym.export import export_model, load_policy

export_model("baselines/models/ppo.zip", "ppo.json")    # needs stable-baselines3 + torch
policy = load_policy("ppo.json")                        # needs only numpy
actions = policy(obs)                                   # (N, obs_dim) -> (N, act_dim)
```

or `glider-gym export baselines/models/ppo.zip --out ppo.json`.

`load_policy` also loads SB3 models (`.zip`, imports stable-baselines3 and torch then), with
the algorithm from an `"ppo:path.zip"` prefix, the `algo` argument, the model's sidecar record
(`ppo.record.json` beside `ppo.zip`) or, failing those, inferred from the model file. Both
kinds return a `BatchPolicy` with the same interface: deterministic actions, the env options
the model was trained with (`env_kwargs`), its spaces, and `check_env`.

## The exported file (`format: "glider-gym-policy"`, version 1)

JSON with: `algo`, `name`; `observation_space` / `action_space` (`shape`, `low`, `high`; the
observation names); `env_kwargs` (the env the policy must run in: `scenario`, `control_dt`,
`action_mode`, `observe_velocities`, ...); `network`:

- `obs_scale`: per-feature factors applied to the raw observation first (or null);
- `obs_normalization`: `{"mean", "var", "epsilon", "clip"}` of a `VecNormalize`, applied as
  `clip((obs - mean) / sqrt(var + epsilon), -clip, clip)` (or null);
- `layers`: `[{"weight": [[out x in]], "bias": [out], "activation": ...}]`, activations
  `identity`, `tanh`, `relu`, `elu`, `leaky_relu` (slope 0.01);
- `output`: `"clip"` (PPO: the Gaussian mean clipped to the action box) or `"rescale"`
  (SAC: tanh applied in the last layer's activation; TD3: likewise): the [-1, 1] output mapped
  linearly onto the action box;

and `weights_sha256` (sha256 of the canonical JSON of `network`, checked on load), the
versions of glider-gym, stable-baselines3 and torch that made it, and the source model's
record (seed, budget, wall time) when there is one.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "glider-gym-policy"
FORMAT_VERSION = 1
ALGOS = ("ppo", "sac", "td3")
ACTIVATIONS = ("identity", "tanh", "relu", "elu", "leaky_relu")
#: The committed baselines (package data), exported policies: name -> path.
MODELS_DIR = Path(__file__).resolve().parent / "models"


def baseline_models() -> dict[str, str]:
    """The committed RL baselines shipped with the package: {"ppo": path, ...}."""
    return {p.stem: str(p) for p in sorted(MODELS_DIR.glob("*.json"))
            if not p.name.endswith(".record.json")}


# --------------------------------------------------------------------------- policies


def policy_dims(space: Any) -> int:
    """The flat dimension of a Box space."""
    return int(np.prod(space.shape or (1,)))


def _space_text(obs_dim: int, act_dim: int) -> str:
    return f"observations of shape ({obs_dim},) and actions of shape ({act_dim},)"


class BatchPolicy:
    """A deterministic policy over a batch: `policy(obs)` maps (N, obs_dim) -> (N, act_dim)
    (a single (obs_dim,) observation gives (act_dim,))."""

    name: str
    algo: str
    path: str
    obs_dim: int
    act_dim: int
    #: the env options the policy was trained with (build the env with these)
    env_kwargs: dict[str, Any]
    action_low: np.ndarray
    action_high: np.ndarray
    #: the training record (command, seed, budget, wall time, ...) if known, else None
    record: dict[str, Any] | None

    def _act(self, obs: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, obs: Any) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float64)
        single = x.ndim == 1
        if single:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(
                f"{self.path}: policy takes observations of shape (N, {self.obs_dim}), "
                f"got {np.shape(obs)}"
            )
        out = np.asarray(self._act(x), dtype=np.float64).reshape(x.shape[0], self.act_dim)
        return out[0] if single else out

    def check_env(self, obs_dim: int, act_dim: int) -> None:
        """Raise ValueError (naming the file and both spaces) unless the env's observation
        and action dimensions are the policy's."""
        if int(obs_dim) != self.obs_dim or int(act_dim) != self.act_dim:
            raise ValueError(
                f"{self.path}: incompatible policy: it expects {_space_text(self.obs_dim, self.act_dim)}"
                f" (trained with {_env_text(self.env_kwargs)}), but the environment has "
                f"{_space_text(int(obs_dim), int(act_dim))}"
            )

    def __repr__(self) -> str:
        return (f"<{type(self).__name__} {self.name!r} ({self.algo}) obs_dim={self.obs_dim} "
                f"act_dim={self.act_dim} from {self.path}>")


def _env_text(env_kwargs: dict[str, Any]) -> str:
    keys = ("scenario", "control_dt", "action_mode", "observe_velocities")
    return ", ".join(f"{k}={env_kwargs[k]!r}" for k in keys if k in env_kwargs) or "default env"


def _activation(name: str, x: np.ndarray) -> np.ndarray:
    if name == "identity":
        return x
    if name == "tanh":
        return np.tanh(x)
    if name == "relu":
        return np.maximum(x, 0.0)
    if name == "elu":
        return np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))
    if name == "leaky_relu":
        return np.where(x > 0, x, 0.01 * x)
    raise ValueError(f"unknown activation {name!r}")  # validated on load


class ExportedPolicy(BatchPolicy):
    """An exported policy file (`.json`), run with numpy only."""

    def __init__(self, path: str, doc: dict[str, Any]) -> None:
        self.path = path
        self.doc = doc
        self.algo = doc["algo"]
        self.name = doc.get("name") or Path(path).stem
        self.env_kwargs = dict(doc.get("env_kwargs") or {})
        self.record = doc.get("record")
        net = doc["network"]
        self.obs_dim = int(doc["observation_space"]["shape"][0])
        self.act_dim = int(doc["action_space"]["shape"][0])
        self.action_low = np.asarray(doc["action_space"]["low"], dtype=np.float64)
        self.action_high = np.asarray(doc["action_space"]["high"], dtype=np.float64)
        self._scale = None if net.get("obs_scale") is None else np.asarray(net["obs_scale"], np.float64)
        norm = net.get("obs_normalization")
        self._norm = None
        if norm is not None:
            self._norm = (np.asarray(norm["mean"], np.float64),
                          np.sqrt(np.asarray(norm["var"], np.float64) + float(norm["epsilon"])),
                          float(norm["clip"]))
        self._layers = [(np.asarray(layer["weight"], np.float64).T,
                         np.asarray(layer["bias"], np.float64), layer["activation"])
                        for layer in net["layers"]]
        self._output = net["output"]

    def _act(self, obs: np.ndarray) -> np.ndarray:
        x = obs
        if self._norm is not None:
            mean, std, clip = self._norm
            x = np.clip((x - mean) / std, -clip, clip)
        if self._scale is not None:
            x = x * self._scale
        for w, b, act in self._layers:
            x = _activation(act, x @ w + b)
        if self._output == "clip":
            return np.clip(x, self.action_low, self.action_high)
        # "rescale": [-1, 1] onto [low, high], as SB3's unscale_action
        return self.action_low + 0.5 * (x + 1.0) * (self.action_high - self.action_low)


class SB3Policy(BatchPolicy):
    """A stable-baselines3 model (`.zip`): `model.predict(obs, deterministic=True)`."""

    def __init__(self, path: str, model: Any, algo: str, env_kwargs: dict[str, Any],
                 record: dict[str, Any] | None) -> None:
        self.path = path
        self.model = model
        self.algo = algo
        self.name = Path(path).stem
        self.env_kwargs = env_kwargs
        self.record = record
        self.obs_dim = int(np.prod(model.observation_space.shape))
        self.act_dim = int(np.prod(model.action_space.shape))
        self.action_low = np.asarray(model.action_space.low, dtype=np.float64)
        self.action_high = np.asarray(model.action_space.high, dtype=np.float64)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        actions, _ = self.model.predict(obs, deterministic=True)
        return actions


# --------------------------------------------------------------------------- loading


def _split_algo(path: str | os.PathLike[str], algo: str | None) -> tuple[str, str | None]:
    p = os.fspath(path)
    head, sep, tail = p.partition(":")
    if sep and head.lower() in ALGOS:
        if algo is not None and algo.lower() != head.lower():
            raise ValueError(f"{tail}: algorithm given twice ({head!r} and {algo!r})")
        return tail, head.lower()
    if algo is not None:
        if algo.lower() not in ALGOS:
            raise ValueError(f"{p}: unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")
        algo = algo.lower()
    return p, algo


_EXPECTED = ("a stable-baselines3 model (.zip, PPO/SAC/TD3) or an exported glider-gym "
             "policy (.json)")


def load_policy(path: str | os.PathLike[str], algo: str | None = None) -> BatchPolicy:
    """Load a policy file: an SB3 `.zip` (optionally `"ppo:path.zip"`) or an exported `.json`.

    Missing, corrupt or unsupported files raise ValueError naming the file and what was
    expected. Check the env with `policy.check_env(obs_dim, act_dim)`.
    """
    p, algo = _split_algo(path, algo)
    file = Path(p)
    if not file.is_file():
        raise ValueError(f"{p}: no such model file (expected {_EXPECTED})")
    if file.suffix.lower() == ".json":
        return _load_exported(p, algo)
    if file.suffix.lower() == ".zip":
        return _load_sb3(p, algo)
    raise ValueError(f"{p}: unknown model file type {file.suffix or '(none)'!r} "
                     f"(expected {_EXPECTED})")


def read_exported(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The validated JSON document of an exported policy file."""
    p = os.fspath(path)
    try:
        doc = json.loads(Path(p).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{p}: no such model file (expected an exported glider-gym policy "
                         "(.json))") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{p}: corrupt policy file, not valid JSON ({e}); expected an "
                         f"exported glider-gym policy ({FORMAT} v{FORMAT_VERSION})") from None
    try:
        _validate(doc)
    except (KeyError, TypeError, IndexError, AttributeError) as e:
        raise ValueError(f"{p}: corrupt policy file (missing or malformed {e}); expected an "
                         f"exported glider-gym policy ({FORMAT} v{FORMAT_VERSION})") from None
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from None
    return doc


def _validate(doc: Any) -> None:
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"not an exported glider-gym policy (expected \"format\": {FORMAT!r})")
    if doc.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"unsupported format_version {doc.get('format_version')!r} "
                         f"(this glider-gym reads {FORMAT_VERSION})")
    if doc["algo"] not in ALGOS:
        raise ValueError(f"unknown algo {doc['algo']!r}; valid: {', '.join(ALGOS)}")
    obs_dim = int(doc["observation_space"]["shape"][0])
    act_dim = int(doc["action_space"]["shape"][0])
    for key, dim in (("observation_space", obs_dim), ("action_space", act_dim)):
        for bound in ("low", "high"):
            if len(doc[key][bound]) != dim:
                raise ValueError(f"{key}.{bound} has {len(doc[key][bound])} values for "
                                 f"shape ({dim},)")
    net = doc["network"]
    if weights_sha256(net) != doc.get("weights_sha256"):
        raise ValueError("corrupt policy file: weights_sha256 does not match the network")
    if net["output"] not in ("clip", "rescale"):
        raise ValueError(f"unknown network output {net['output']!r} (expected clip or rescale)")
    for key in ("obs_scale",):
        if net.get(key) is not None and len(net[key]) != obs_dim:
            raise ValueError(f"network.{key} has {len(net[key])} values for {obs_dim} features")
    norm = net.get("obs_normalization")
    if norm is not None:
        if len(norm["mean"]) != obs_dim or len(norm["var"]) != obs_dim:
            raise ValueError(f"network.obs_normalization does not have {obs_dim} features")
        float(norm["epsilon"])
        float(norm["clip"])
    width = obs_dim
    if not net["layers"]:
        raise ValueError("network has no layers")
    for i, layer in enumerate(net["layers"]):
        w = np.asarray(layer["weight"], dtype=np.float64)
        b = np.asarray(layer["bias"], dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
            raise ValueError(f"network layer {i}: weight {w.shape} / bias {b.shape} do not "
                             f"take {width} inputs")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
            raise ValueError(f"network layer {i} has non-finite weights")
        if layer["activation"] not in ACTIVATIONS:
            raise ValueError(f"network layer {i}: unknown activation {layer['activation']!r}; "
                             f"valid: {', '.join(ACTIVATIONS)}")
        width = w.shape[0]
    if width != act_dim:
        raise ValueError(f"network outputs {width} values for actions of shape ({act_dim},)")


def _load_exported(path: str, algo: str | None) -> ExportedPolicy:
    doc = read_exported(path)
    if algo is not None and doc["algo"] != algo:
        raise ValueError(f"{path}: this policy was exported from {doc['algo'].upper()}, "
                         f"not {algo.upper()}")
    return ExportedPolicy(path, doc)


def _sidecar_record(path: str) -> dict[str, Any] | None:
    file = Path(path)
    side = file.with_name(file.stem + ".record.json")
    if not side.is_file():
        return None
    try:
        rec = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{side}: corrupt training record ({e}); expected the JSON record "
                         f"written beside {file.name} by glider-gym train") from None
    return rec if isinstance(rec, dict) else None


def _zip_data(path: str) -> dict[str, Any]:
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path}: corrupt model file, not a zip archive (expected "
                         f"{_EXPECTED})")
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
    except (KeyError, zipfile.BadZipFile, OSError, UnicodeDecodeError,
            json.JSONDecodeError) as e:
        raise ValueError(f"{path}: corrupt model file, not a stable-baselines3 model ({e}); "
                         f"expected {_EXPECTED}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: corrupt model file (expected {_EXPECTED})")
    return data


def infer_algo(path: str) -> str | None:
    """PPO, SAC or TD3 from an SB3 model file's saved attributes (None: cannot tell)."""
    data = _zip_data(path)
    module = str((data.get("policy_class") or {}).get("__module__", ""))
    if "policy_delay" in data or "target_policy_noise" in data or module.endswith("td3.policies"):
        return "td3"
    if "target_entropy" in data or module.endswith("sac.policies"):
        return "sac"
    if "clip_range" in data and "n_epochs" in data:
        return "ppo"
    return None


def _default_env_kwargs(obs_dim: int, act_dim: int) -> dict[str, Any]:
    from glider_gym.hparams import DEFAULT_ENV_KWARGS

    env = dict(DEFAULT_ENV_KWARGS)
    env["action_mode"] = "direct" if act_dim == 2 else "buoyancy"
    env["observe_velocities"] = obs_dim == 10
    return env


def _load_sb3(path: str, algo: str | None) -> SB3Policy:
    data = _zip_data(path)
    record = _sidecar_record(path)
    if algo is None and record is not None and str(record.get("algo", "")).lower() in ALGOS:
        algo = str(record["algo"]).lower()
    if algo is None:
        algo = infer_algo(path)
    if algo is None:
        raise ValueError(f"{path}: cannot tell the algorithm of this model; pass it as "
                         f"'ppo:{path}' or algo= (one of {', '.join(ALGOS)})")
    try:
        import stable_baselines3 as sb3
    except ImportError as e:
        raise ValueError(f"{path}: loading a stable-baselines3 model needs stable-baselines3 "
                         "and torch (pip install '.[sb3]' in a clone of glider-gym); without them "
                         "use the model's exported .json (written by 'glider-gym export' where "
                         f"they are installed) ({e})") from None
    cls: Any = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    found = infer_algo(path)
    if found is not None and found != algo:
        raise ValueError(f"{path}: this is a {found.upper()} model, not {algo.upper()}")
    try:
        model = cls.load(path, device="cpu")
    except Exception as e:  # SB3/torch raise many kinds on a bad archive
        raise ValueError(f"{path}: cannot load as a stable-baselines3 {algo.upper()} model "
                         f"({type(e).__name__}: {e}); expected {_EXPECTED}") from None
    from gymnasium import spaces

    if not isinstance(model.observation_space, spaces.Box) or not isinstance(
            model.action_space, spaces.Box):
        raise ValueError(f"{path}: the model's spaces are {model.observation_space} and "
                         f"{model.action_space}; expected Box observations and Box actions")
    if record is not None and isinstance(record.get("env_kwargs"), dict):
        env_kwargs = dict(record["env_kwargs"])
    else:
        env_kwargs = _default_env_kwargs(int(np.prod(model.observation_space.shape)),
                                         int(np.prod(model.action_space.shape)))
    del data
    return SB3Policy(path, model, algo, env_kwargs, record)


# --------------------------------------------------------------------------- export


def weights_sha256(network: dict[str, Any]) -> str:
    """sha256 of the canonical JSON of an exported `network`."""
    text = json.dumps(network, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _floats(x: Any) -> Any:
    return np.asarray(x, dtype=np.float64).tolist()


def _sequential_layers(modules: list[Any], where: str) -> list[dict[str, Any]]:
    from torch import nn

    names = {nn.Tanh: "tanh", nn.ReLU: "relu", nn.ELU: "elu", nn.Identity: "identity"}
    layers: list[dict[str, Any]] = []
    for m in modules:
        if isinstance(m, nn.Sequential):
            layers.extend(_sequential_layers(list(m), where))
        elif isinstance(m, nn.Linear):
            bias = m.bias.detach().cpu().numpy() if m.bias is not None else np.zeros(m.out_features)
            layers.append({"weight": _floats(m.weight.detach().cpu().numpy()),
                           "bias": _floats(bias), "activation": "identity"})
        elif type(m) in names or isinstance(m, nn.LeakyReLU):
            if isinstance(m, nn.LeakyReLU) and m.negative_slope != 0.01:
                raise ValueError(f"{where}: LeakyReLU slope {m.negative_slope} is not supported")
            if isinstance(m, nn.ELU) and m.alpha != 1.0:
                raise ValueError(f"{where}: ELU alpha {m.alpha} is not supported")
            name = "leaky_relu" if isinstance(m, nn.LeakyReLU) else names[type(m)]
            if name == "identity":
                continue
            if not layers or layers[-1]["activation"] != "identity":
                raise ValueError(f"{where}: activation {type(m).__name__} not after a Linear")
            layers[-1]["activation"] = name
        else:
            raise ValueError(f"{where}: cannot export a {type(m).__name__} layer (exported "
                             f"networks are Linear layers with {', '.join(ACTIVATIONS)})")
    return layers


def _extractor(fe: Any, where: str) -> list[float] | None:
    from stable_baselines3.common.torch_layers import FlattenExtractor

    if isinstance(fe, FlattenExtractor):
        return None
    if type(fe).__name__ == "ObsScaler" and hasattr(fe, "scale"):
        return _floats(fe.scale.detach().cpu().numpy())
    raise ValueError(f"{where}: cannot export the features extractor {type(fe).__name__} "
                     "(supported: FlattenExtractor, glider_gym.train.ObsScaler)")


def _network(model: Any, algo: str, where: str) -> dict[str, Any]:
    policy = model.policy
    if getattr(model, "use_sde", False):
        raise ValueError(f"{where}: models trained with gSDE (use_sde=True) cannot be exported")
    if algo == "ppo":
        if getattr(policy, "squash_output", False):
            raise ValueError(f"{where}: PPO with squash_output cannot be exported")
        fe = getattr(policy, "pi_features_extractor", policy.features_extractor)
        layers = _sequential_layers([policy.mlp_extractor.policy_net, policy.action_net], where)
        output = "clip"
    elif algo == "sac":
        actor = policy.actor
        fe = actor.features_extractor
        layers = _sequential_layers([actor.latent_pi, actor.mu], where)
        if layers[-1]["activation"] != "identity":
            raise ValueError(f"{where}: unexpected SAC actor head")
        layers[-1]["activation"] = "tanh"  # the squashing of the deterministic action
        output = "rescale"
    else:
        actor = policy.actor
        fe = actor.features_extractor
        layers = _sequential_layers([actor.mu], where)
        if layers[-1]["activation"] != "tanh":
            raise ValueError(f"{where}: unexpected TD3 actor head (expected a final Tanh)")
        output = "rescale"
    return {"obs_scale": _extractor(fe, where), "obs_normalization": None, "layers": layers,
            "output": output}


def _vecnormalize_stats(path: str) -> dict[str, Any]:
    import pickle

    try:
        with open(path, "rb") as f:
            vn = pickle.load(f)
        rms = vn.obs_rms
        return {"mean": _floats(rms.mean), "var": _floats(rms.var),
                "epsilon": float(vn.epsilon), "clip": float(vn.clip_obs)}
    except Exception as e:
        raise ValueError(f"{path}: not a VecNormalize statistics file ({e})") from None


def export_model(
    zip_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str] | None = None,
    algo: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    *,
    record: dict[str, Any] | None = None,
    vecnormalize: str | os.PathLike[str] | None = None,
) -> str:
    """Export an SB3 PPO/SAC/TD3 model's deterministic policy as a dependency-free JSON file
    (default: beside the model, `.json` instead of `.zip`). Returns the path written.

    `env_kwargs` and `record` default to the model's sidecar record (`<stem>.record.json`);
    `vecnormalize` is the `VecNormalize.save` file if one was used in training.
    """
    policy = load_policy(zip_path, algo)
    if not isinstance(policy, SB3Policy):
        raise ValueError(f"{policy.path}: export takes a stable-baselines3 model (.zip)")
    where = policy.path
    model = policy.model
    network = _network(model, policy.algo, where)
    if vecnormalize is not None:
        network["obs_normalization"] = _vecnormalize_stats(os.fspath(vecnormalize))
    rec = record if record is not None else policy.record
    env = dict(env_kwargs) if env_kwargs is not None else dict(policy.env_kwargs)
    obs_space, act_space = model.observation_space, model.action_space
    names = None
    try:
        from glider_gym.envs import GliderDepthEnv

        probe = GliderDepthEnv(**env)
        names = list(probe.obs_names)
        if probe.observation_space.shape != obs_space.shape or \
                probe.action_space.shape != act_space.shape:
            raise ValueError(
                f"{where}: the model has {_space_text(policy.obs_dim, policy.act_dim)}, but "
                f"env_kwargs ({_env_text(env)}) give "
                f"{_space_text(policy_dims(probe.observation_space), policy_dims(probe.action_space))}"
            )
    except TypeError as e:
        raise ValueError(f"{where}: invalid env_kwargs {env} ({e})") from None
    import stable_baselines3
    import torch

    import glider_gym

    with open(where, "rb") as f:
        source_sha = hashlib.sha256(f.read()).hexdigest()
    doc: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": policy.name,
        "algo": policy.algo,
        "observation_space": {"shape": list(obs_space.shape), "low": _floats(obs_space.low),
                              "high": _floats(obs_space.high), "names": names},
        "action_space": {"shape": list(act_space.shape), "low": _floats(act_space.low),
                         "high": _floats(act_space.high)},
        "env_kwargs": env,
        "network": network,
        "weights_sha256": weights_sha256(network),
        "source": {"file": Path(where).name, "sha256": source_sha,
                   "num_timesteps": int(model.num_timesteps)},
        "versions": {"glider_gym": glider_gym.__version__,
                     "stable_baselines3": stable_baselines3.__version__,
                     "torch": str(torch.__version__), "numpy": np.__version__},
        "record": _record_summary(rec),
    }
    out = Path(out_path) if out_path is not None else Path(where).with_suffix(".json")
    if out.suffix.lower() != ".json":
        raise ValueError(f"{out}: the exported policy is written as .json")
    if out.resolve() == Path(where).resolve():
        raise ValueError(f"{out}: would overwrite the model")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(doc, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, out)
    return str(out)


def _record_summary(rec: dict[str, Any] | None) -> dict[str, Any] | None:
    if rec is None:
        return None
    keys = ("algo", "command", "seed", "timesteps", "budget_timesteps", "wall_time_s",
            "training_seeds", "evaluation", "created_utc")
    return {k: rec[k] for k in keys if k in rec}


# --------------------------------------------------------------------------- CLI


def _cmd_export(args: argparse.Namespace) -> int:
    out = export_model(args.model, args.out, algo=args.algo)
    policy = load_policy(out)
    print(f"exported {policy.algo.upper()} policy ({_space_text(policy.obs_dim, policy.act_dim)}; "
          f"{_env_text(policy.env_kwargs)}) to {out} ({os.path.getsize(out) / 1024:.0f} KB)")
    return 0


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "export",
        help="write an SB3 model's policy as a small dependency-free .json (runs without torch)",
        description="Export the deterministic policy of a stable-baselines3 PPO, SAC or TD3 "
        "model (.zip) as a small JSON file: the actor network's weights and activations, the "
        "observation scaling, the observation and action spaces, the env options it was "
        "trained with (from the model's .record.json, if any), versions and a sha256 of the "
        "weights. The file runs with numpy only (glider_gym.export.load_policy, and the "
        "leaderboard) and gives the SB3 model's actions to float tolerance.",
    )
    p.add_argument("model", metavar="MODEL.zip",
                   help="the SB3 model (optionally prefixed 'ppo:', 'sac:' or 'td3:')")
    p.add_argument("--algo", choices=ALGOS, default=None,
                   help="the algorithm (default: from the prefix, the record or the file)")
    p.add_argument("--out", default=None, metavar="FILE.json",
                   help="output file (default: MODEL with .json instead of .zip)")
    p.set_defaults(func=_cmd_export)
    return p


__all__ = ["BatchPolicy", "ExportedPolicy", "SB3Policy", "add_parser", "baseline_models",
           "export_model", "infer_algo", "load_policy", "read_exported", "weights_sha256"]
