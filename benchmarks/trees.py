"""Old code against new in one run: an old commit checked out in a git worktree under
benchmarks/out/, and one measurement per fresh subprocess against one tree or the other."""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "out"


def old_tree(commit: str) -> Path:
    """A worktree of ``commit`` under benchmarks/out/ (made once)."""
    tree = OUT / f"old-{commit[:10]}"
    if not tree.exists():
        OUT.mkdir(parents=True, exist_ok=True)
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), commit], check=True,
                       capture_output=True)
    return tree


def measure(tree: Path, source: str, job: dict, cache: str, **env_extra: str) -> dict:
    """Run the Python ``source`` with ``job`` as its argument (JSON) against ``tree``; its last
    printed line, a JSON object, is the measurement."""
    env = dict(os.environ, PYTHONPATH=str(tree), SHELLBODY_CACHE=cache, **env_extra)
    out = subprocess.run([sys.executable, "-c", source, json.dumps(job)], env=env, capture_output=True, text=True,
                         cwd=tempfile.gettempdir())
    if out.returncode:
        raise RuntimeError(f"{tree.name}: {job}: {out.stderr.strip().splitlines()[-1]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def interleaved(trees: dict[str, Path], fn, repeat: int) -> dict[str, dict]:
    """Best of ``repeat`` (by seconds) per tree, the trees alternating; ``fn(tree, name)``."""
    best: dict[str, dict] = {}
    for _ in range(repeat):
        for name, tree in trees.items():
            r = fn(tree, name)
            if not isinstance(r, dict):
                r = {"seconds": r}
            if name not in best or r["seconds"] < best[name]["seconds"]:
                best[name] = r
    return best


def old_and_new(doc: str, old: str, repeat: int,
                options: Callable[[argparse.ArgumentParser], None] | None = None,
                ) -> tuple[argparse.Namespace, dict[str, Path]]:
    """The command line of an old-against-new benchmark (``--old COMMIT``, ``--repeat N``,
    ``--out FILE``, with these defaults, and what ``options`` adds) and its two trees,
    {"old": ..., "new": this tree}."""
    ap = argparse.ArgumentParser(description=doc)
    ap.add_argument("--old", default=old)
    ap.add_argument("--repeat", type=int, default=repeat)
    ap.add_argument("--out")
    if options:
        options(ap)
    args = ap.parse_args()
    return args, {"old": old_tree(args.old), "new": ROOT}
