"""`make bench-against REV=...`: `make bench`'s fused trials here against the same trials in git revision REV.

A shared 2-core machine drifts by 10-40 % over minutes, more than a change of a few per cent, so one run of
each tree says little. This alternates the two trees, each in its own process (:mod:`trial_walls`; REV checked
out in a temporary worktree, its numba cache compiled on the first pair), and swaps which runs first on each
pair; per law it prints both trees' median over the pairs of each run's fastest and median trial, and the
ratio now / REV per pair (median and range) with the pairs in which this tree was faster. Default REV:
15d5364, the code before the redesign of issue 9, whose `make bench` the redesign must not be slower than.

    python benchmarks/against_revision.py [REV] [--pairs 10] [--trials 15]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WALLS = HERE / "trial_walls.py"


def trial_walls(tree: Path, trials: int) -> dict[str, list[float]]:
    """One process's wall times [ms] per law, with ``tree``'s cogait first on the path."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, str(WALLS), str(trials)], cwd=tree, env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.splitlines()[-1])


def cogait_path(tree: Path) -> str:
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([sys.executable, "-c", "import cogait; print(cogait.__file__)"], cwd=tree, env=env,
                          check=True, capture_output=True, text=True).stdout.strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", nargs="?", default="15d5364")
    parser.add_argument("--pairs", type=int, default=10)
    parser.add_argument("--trials", type=int, default=15)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="cogait-rev-") as tmp:
        old = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--quiet", "--detach", str(old), args.rev],
                       check=True)
        try:
            for tree in (old, ROOT):  # each tree's own package, not the installed one
                if not cogait_path(tree).startswith(str(tree)):
                    raise SystemExit(f"against_revision: {tree} does not import its own cogait")
            runs = {"rev": [], "now": []}
            for pair in range(args.pairs):
                order = ("rev", "now") if pair % 2 == 0 else ("now", "rev")
                for name in order:
                    runs[name].append(trial_walls(old if name == "rev" else ROOT, args.trials))
                print(f"pair {pair + 1}/{args.pairs} done", file=sys.stderr)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
    print(f"make bench's fused 100-stride trials, this tree against {args.rev}: {args.pairs} alternating pairs "
          f"of processes, {args.trials} trials each")
    print(f"{'law':10s} {'statistic':>10s} {args.rev + ' ms':>12s} {'now ms':>9s} {'now/rev':>8s} "
          f"{'range':>13s} {'now faster':>11s}")
    for law in runs["now"][0]:
        for label, statistic in (("fastest", min), ("median", statistics.median)):
            rev = [statistic(run[law]) for run in runs["rev"]]
            now = [statistic(run[law]) for run in runs["now"]]
            ratios = [n / r for n, r in zip(now, rev, strict=True)]
            print(f"{law:10s} {label:>10s} {statistics.median(rev):12.1f} {statistics.median(now):9.1f} "
                  f"{statistics.median(ratios):8.3f} {min(ratios):6.3f}-{max(ratios):.3f} "
                  f"{sum(x < 1.0 for x in ratios):>6d}/{args.pairs}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
