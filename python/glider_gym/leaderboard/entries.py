"""Entries: what a leaderboard entry string names, how it acts, and its identity.

| form                    | what                                                                 |
|-------------------------|----------------------------------------------------------------------|
| a controller name       | a registered controller (`REFERENCE_NAMES`: pid, ladrc, fladrc, ...), run natively (Rust) at its own rate, 0.01 s |
| `NAME`                  | an exported baseline shipped in `glider_gym/models/NAME.json`, run natively |
| `path.json`             | an exported dependency-free policy (`glider_gym.export`), run natively |
| `[algo:]path.zip`       | a stable-baselines3 model (needs torch), e.g. `ppo:model.zip`        |
| `module:function`       | any Python callable from a batch of observations to a batch of actions |
| `NAME=ENTRY`            | any of the above but a controller, ranked as NAME (e.g. `mine=my-models/ppo.json` beside the shipped `ppo`) |

Controller names come from the Rust controller registry (`_core.metadata()["controllers"]`);
the default entries are its leaderboard controllers, the suite's reference and the shipped
baselines. An exported policy (a `glider-gym-policy` JSON) is evaluated inside the Rust core
(`_core.evaluate_mlp`: no Python per control step); SB3 models and callables are called from
Python once per control step on the native vector env.

An entry's identity (recorded in `entry.json`, checked on resume and by verify) is the
controller name and package version for a registered controller, the SHA-256 of the file for
a model, and the spec, the SHA-256 of the module's source file and the env_kwargs for a
callable.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from glider_gym.policies import leaderboard_names, reference_names
from glider_gym.suites import canonical_json

#: The reference of a suite that names none.
REFERENCE_ENTRY = "fladrc"
#: Every registered controller (the Rust registry, in its order): each is a reference entry.
REFERENCE_NAMES: tuple[str, ...] = tuple(reference_names())
#: Seeds per lock-step batch (and per Ray task).
CHUNK_SIZE = 100
#: Env options an entry may set; the suite owns the rest.
ENTRY_ENV_KEYS = {"control_dt", "action_mode", "observe_velocities", "autopilot"}
#: Env options of an entry's `env_kwargs` that are ignored: a model's training scenario and
#: parameters, and its training reward (the score is the suite's J, whatever an entry was
#: trained on, so the suite's pinned reward applies).
_SUITE_ENV_KEYS = {"scenario", "params", "reward"}
def shipped_models() -> list[str]:
    """Names of the exported baselines in glider_gym/models/*.json."""
    try:
        from glider_gym.export import baseline_models
    except ImportError:  # pragma: no cover - export ships with the package
        return []
    return sorted(baseline_models())


def default_entries(reference: str = REFERENCE_ENTRY) -> list[str]:
    """The registry's leaderboard controllers, the suite's `reference` and the shipped
    baselines."""
    refs = list(leaderboard_names())
    if reference not in refs:
        refs.append(reference)
    return [*refs, *shipped_models()]


def valid_entries_text() -> str:
    models = shipped_models()
    return (
        f"registered controllers {', '.join(REFERENCE_NAMES)}"
        + (f"; shipped baselines {', '.join(models)}" if models else "")
        + "; a model file (path.json, [algo:]path.zip); or a Python callable module:function"
        + "; any but a controller renamed as NAME=ENTRY"
    )


def _safe_name(name: str) -> str:
    out = "".join(c if c.isalnum() or c in "-_." else "_" for c in name).strip(".")
    return out or "entry"


def sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclass
class Entry:
    """A resolved entry: what it is, how it acts, and an identity that changes with it."""

    name: str
    spec: str
    kind: str  # "reference" | "model" | "callable"
    env_kwargs: dict[str, Any]
    identity: str
    _policy: Any = field(default=None, repr=False)
    #: The JSON text of an exported policy, evaluated natively (None: called from Python).
    mlp_json: str | None = field(default=None, repr=False)

    @property
    def is_reference(self) -> bool:
        return self.kind == "reference"

    @property
    def is_native(self) -> bool:
        """Evaluated inside the Rust core (a registered controller or an exported policy):
        each episode is independent of the others, so any seed can be re-run alone."""
        return self.is_reference or self.mlp_json is not None

    def batch_policy(self) -> Callable[[np.ndarray], Any]:
        assert self._policy is not None
        return self._policy

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "spec": self.spec,
            "kind": self.kind,
            "env_kwargs": self.env_kwargs,
            "identity": self.identity,
        }


def _model_path(spec: str) -> str:
    head, sep, tail = spec.partition(":")
    if sep and head.isalnum() and len(head) > 1:  # "ppo:path.zip" (not a Windows drive)
        return tail
    return spec


def check_env_kwargs(kwargs: Any, what: str) -> dict[str, Any]:
    if kwargs is None:
        return {}
    if not isinstance(kwargs, dict):
        raise ValueError(f"{what}: env_kwargs must be a dict, got {type(kwargs).__name__}")
    # The world a model was trained in is not where it is evaluated: the suite decides.
    kwargs = {k: v for k, v in kwargs.items() if k not in _SUITE_ENV_KEYS}
    bad = set(kwargs) - ENTRY_ENV_KEYS
    if bad:
        raise ValueError(
            f"{what}: env_kwargs may set only {', '.join(sorted(ENTRY_ENV_KEYS))} (the suite "
            f"fixes the rest); got {', '.join(sorted(bad))}"
        )
    return dict(kwargs)


#: `NAME=ENTRY`: NAME as `_safe_name` keeps it (so a path with `=` in a folder is no rename).
_RENAME = re.compile(r"^([A-Za-z0-9_][A-Za-z0-9_.-]*)=(.+)$")


def resolve_entry(spec: str) -> Entry:
    """An entry from its string form (see the module docstring); ValueError lists the forms."""
    from glider_gym import __version__

    s = spec.strip()
    if not s:
        raise ValueError(f"empty entry; valid entries: {valid_entries_text()}")
    renamed = _RENAME.match(s)
    if renamed and not os.path.exists(s):  # (a file `lr=3/ppo.json` is that file)
        name, inner = renamed.group(1), renamed.group(2).strip()
        entry = resolve_entry(inner)
        if entry.is_reference:
            raise ValueError(f"entry {s!r}: a registered controller keeps its name "
                             f"({entry.name}); NAME=ENTRY renames models and callables")
        entry.name, entry.spec = name, s
        return entry
    if s.lower() in REFERENCE_NAMES:
        name = s.lower()
        return Entry(name, name, "reference", {}, f"reference:{name}:glider-gym-{__version__}")
    if s in shipped_models():
        from glider_gym.export import baseline_models

        path = baseline_models()[s]
        return _model_entry(s, path, path)
    if s.lower().endswith((".zip", ".json")):
        return _model_entry(s, s, _model_path(s))
    if ":" in s:
        module_name, _, attr = s.rpartition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as e:
            raise ValueError(
                f"entry {s!r}: cannot import module {module_name!r} ({e}); valid entries: "
                f"{valid_entries_text()}"
            ) from None
        fn: Any = module
        for part in attr.split("."):
            fn = getattr(fn, part, None)
            if fn is None:
                raise ValueError(f"entry {s!r}: module {module_name!r} has no {attr!r}")
        if not callable(fn):
            raise ValueError(f"entry {s!r}: {attr!r} is not callable")
        kwargs = check_env_kwargs(getattr(fn, "env_kwargs", None), f"entry {s!r}")
        source = getattr(module, "__file__", None)
        code_hash = sha256_file(source) if source and os.path.isfile(source) else "unknown"
        identity = f"callable:{s}:{code_hash}:{canonical_json(kwargs)}"
        return Entry(_safe_name(s.replace(":", ".")), s, "callable", kwargs, identity, fn)
    raise ValueError(f"unknown entry {s!r}; valid entries: {valid_entries_text()}")


def _model_entry(spec: str, load_spec: str, path: str) -> Entry:
    try:
        from glider_gym.export import load_policy
    except ImportError:
        raise ValueError(
            f"entry {spec!r}: model files need glider_gym.export, which is not available"
        ) from None
    if not os.path.isfile(path):
        raise ValueError(f"model file {path} does not exist (entry {spec!r})")
    from glider_gym.export import ExportedPolicy

    policy = load_policy(load_spec)
    kwargs = check_env_kwargs(getattr(policy, "env_kwargs", None), f"model file {path}")
    name = _safe_name(str(getattr(policy, "name", "") or Path(path).stem))
    identity = f"model:{sha256_file(path)}"
    mlp_json = json.dumps(policy.doc) if isinstance(policy, ExportedPolicy) else None
    return Entry(name, spec, "model", kwargs, identity, policy, mlp_json)


def resolve_entries(specs: Sequence[str] | None, reference: str = REFERENCE_ENTRY
                    ) -> list[Entry]:
    """Resolve entry specs (default: `default_entries(reference)`); the reference (a
    registered controller, the suite's) is always included."""
    specs = list(specs) if specs else default_entries(reference)
    entries = [resolve_entry(s) for s in specs]
    if reference not in [e.name for e in entries]:
        entries.insert(0, resolve_entry(reference))
    names = [e.name for e in entries]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"entries with the same name: {', '.join(dup)}; rank one under another "
                         f"name with NAME=ENTRY, e.g. "
                         f"mine={[e.spec for e in entries if e.name == dup[0]][-1]}")
    return entries

