"""The results directory: one suite's records, written atomically, never mixed."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from glider_gym.leaderboard.entries import Entry
from glider_gym.suites import Suite, Track

RESULTS_FORMAT = "glider-gym-leaderboard-1"


def atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


class ResultsDir:
    """One suite's results: refuses another suite's, never mixes them."""

    def __init__(self, root: str | os.PathLike[str], suite: Suite) -> None:
        from glider_gym import __version__

        self.root = Path(root)
        self.suite = suite
        manifest = self.root / "suite.json"
        if manifest.exists():
            try:
                stored = json.loads(manifest.read_text(encoding="utf-8"))
                stored_id = stored["suite_id"]
            except (ValueError, KeyError, TypeError):
                raise ValueError(f"{manifest} is not a glider-gym results manifest") from None
            if stored_id != suite.suite_id:
                raise ValueError(
                    f"{self.root} holds results of another suite ({stored.get('name')!r}, "
                    f"suite_id {stored_id[:12]}…, glider-gym {stored.get('version')}); this run "
                    f"is {suite.name!r} (suite_id {suite.suite_id[:12]}…, glider-gym "
                    f"{__version__}). Results of different suites are never mixed: use another "
                    "--out directory."
                )
        elif self.root.exists() and any(self.root.iterdir()):
            if (self.root / "episodes").exists():
                raise ValueError(f"{self.root} has episodes but no suite.json; refusing to mix")
        self.root.mkdir(parents=True, exist_ok=True)
        if not manifest.exists():
            atomic_write(manifest, json.dumps({
                "format": RESULTS_FORMAT,
                "name": suite.name,
                "suite_id": suite.suite_id,
                "content_sha256": suite.content_sha256,
                "env_id": suite.env_id,
                "version": __version__,
                "suite": suite.raw,
            }, indent=2) + "\n")

    def entry_dir(self, entry: Entry) -> Path:
        return self.root / "episodes" / entry.name

    def claim(self, entry: Entry) -> None:
        """Record the entry's identity, or refuse if the directory has another version of it."""
        d = self.entry_dir(entry)
        path = d / "entry.json"
        if path.exists():
            stored = json.loads(path.read_text(encoding="utf-8"))
            if stored.get("identity") != entry.identity:
                raise ValueError(
                    f"{d} holds results of another entry named {entry.name!r} (spec "
                    f"{stored.get('spec')!r}, identity {stored.get('identity')!r}); this entry "
                    f"is {entry.spec!r} ({entry.identity!r}). Remove {d} or use another --out."
                )
            return
        atomic_write(path, json.dumps(entry.describe(), indent=2) + "\n")

    def is_claimed_by(self, entry: Entry) -> bool:
        """The directory holds results of this very entry (same identity)."""
        path = self.entry_dir(entry) / "entry.json"
        if not path.exists():
            return False
        try:
            return bool(json.loads(path.read_text(encoding="utf-8")).get("identity")
                        == entry.identity)
        except ValueError:
            return False

    def clear(self, entry: Entry) -> None:
        """Delete the stored records (and entry.json) of the entry's name, to recompute."""
        d = self.entry_dir(entry)
        if d.is_dir():
            for f in d.iterdir():
                if f.is_file() and (f.suffix == ".jsonl" or f.name == "entry.json"):
                    f.unlink()

    def track_path(self, entry: Entry | str, track: str) -> Path:
        name = entry if isinstance(entry, str) else entry.name
        return self.root / "episodes" / name / f"{track}.jsonl"

    def load(self, entry: Entry | str, track: Track) -> list[dict[str, Any]] | None:
        """The finished records of (entry, track), or None if missing or incomplete."""
        path = self.track_path(entry, track.name)
        if not path.exists():
            return None
        try:
            recs = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()
                    if line.strip()]
        except ValueError:
            return None
        if [r.get("seed") for r in recs] != list(track.seeds):
            return None
        return recs

    def save(self, entry: Entry, track: Track, lines: list[str]) -> None:
        """Write the (entry, track) records, given as their lines (`run.chunk_lines`: each a
        record's canonical JSON)."""
        text = "".join(line + "\n" for line in lines)
        atomic_write(self.track_path(entry, track.name), text)


